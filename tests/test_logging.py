"""The binary MCAP log: protobuf channels any decoder reads, units, time bases, 0.1 logs, incomplete logs, live view."""

import asyncio
import base64
import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import websockets
from conftest import REPO, SCENARIOS, assert_one_line_error, run_cli
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory
from test_orchestrator import short_scenario

from fuzzyslip.cosim.log_reader import element_columns, incompleteness, read_log, typed_values
from fuzzyslip.cosim.mcap_log import FRAME_PERIOD_S, POSE_PERIOD_S
from fuzzyslip.cosim.signal_codec import ChannelDecoder, Signal, SignalCodec
from fuzzyslip.paper.log_indices import indices_from_log
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario

DATA = REPO / "tests" / "data"


def message_class(schema_name, schema_data):
    pool = descriptor_pool.DescriptorPool()
    for proto in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(proto)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


@pytest.fixture(scope="module")
def short_log(tmp_path_factory, fmu_dir):
    tmp = tmp_path_factory.mktemp("log")
    scenario = short_scenario(tmp, 1, stop=0.5, event_time=0.1)
    return run_fmi(scenario, tmp / "run.mcap", fmu_dir, argv=["fuzzyslip", "run", "x"]).log_path


def test_every_channel_is_protobuf_that_a_generic_decoder_reads_as_we_do(short_log):
    data = read_log(short_log)
    decoders = DecoderFactory()
    with open(short_log, "rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        assert {
            "/trajectory",
            "/kinematic",
            "/fuzzy",
            "/plant",
            "/plant/pose",
            "/trajectory/pose",
            "/plant/tf",
            "/plant/scene",
        } == set(topics)
        for channel in topics.values():
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
        assert summary.statistics.channel_message_counts[topics["/plant"].id] == 501
        poses_expected = 1 + 500 // round(POSE_PERIOD_S / 0.001)
        assert summary.statistics.channel_message_counts[topics["/plant/pose"].id] == poses_expected
        frames_expected = 1 + 500 // round(FRAME_PERIOD_S / 0.001)
        assert summary.statistics.channel_message_counts[topics["/plant/tf"].id] == frames_expected
        assert summary.statistics.channel_message_counts[topics["/plant/scene"].id] == 1
        decoded = {}
        for schema, channel, message in reader.iter_messages():
            decoded.setdefault(channel.topic, []).append(decoders.decoder_for("protobuf", schema)(message.data))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    for topic in ("/trajectory", "/kinematic", "/fuzzy", "/plant"):
        name = topic[1:]
        rows = json.loads(topics[topic].metadata["fuzzyslip.signals"])
        np.testing.assert_array_equal([m.t for m in decoded[topic]], data.times[name])
        for row in rows[1:]:
            np.testing.assert_array_equal(
                [getattr(m, row["field"]) for m in decoded[topic]], data.signals[f"{name}.{row['variable']}"]
            )
    # the robot's frames: the planar plant's body at axle height, its wheels turned by their side's angle
    every = round(FRAME_PERIOD_S / 0.001)
    for k, message in enumerate(decoded["/plant/tf"]):
        body, *wheels = message.transforms
        i = k * every
        assert (body.translation.x, body.translation.y) == (data.signals["plant.x"][i], data.signals["plant.y"][i])
        assert 2 * math.atan2(body.rotation.z, body.rotation.w) == pytest.approx(
            data.signals["plant.phi"][i], abs=1e-12
        )
        for wheel, side in zip(wheels, ("left", "right", "left", "right")):
            turned = 2 * math.atan2(wheel.rotation.y, wheel.rotation.w)
            assert turned == pytest.approx(data.signals[f"plant.theta_{side}"][i], abs=1e-12)
    # the 3D view's poses: foxglove.PoseInFrame in frame "world", the plant's x, y and heading
    poses = decoded["/plant/pose"]
    every = round(POSE_PERIOD_S / 0.001)
    for k, pose in enumerate(poses):
        i = k * every
        assert pose.frame_id == "world" and pose.pose.position.x == data.signals["plant.x"][i]
        assert pose.pose.position.y == data.signals["plant.y"][i]
        assert 2 * math.atan2(pose.pose.orientation.z, pose.pose.orientation.w) == pytest.approx(
            data.signals["plant.phi"][i], abs=1e-12
        )
    assert type(poses[0]).DESCRIPTOR.full_name == "foxglove.PoseInFrame"
    assert meta["fuzzyslip.result"]["status"] == "completed"
    assert json.loads(meta["fuzzyslip.command"]["argv"]) == ["fuzzyslip", "run", "x"]
    assert meta["fuzzyslip.log"]["time_base"] == "wall" and meta["fuzzyslip.log"]["encoding"] == "protobuf"
    assert "foxglove-sdk" in meta["fuzzyslip.versions"] and "[run]" in meta["fuzzyslip.scenario"]["text"]


def test_every_signal_carries_the_unit_and_description_of_its_fmu_variable(short_log, fmu_dir):
    from fuzzyslip.cosim.fmu_info import load_model_description

    data = read_log(short_log)
    md = load_model_description(fmu_dir / "RobotPlant.fmu")
    outputs = {v.name: v for v in md.modelVariables if v.causality == "output" and v.type == "Real"}
    for name, variable in outputs.items():
        declared = variable.unit or (variable.declaredType.unit if variable.declaredType else "")
        assert data.units[f"plant.{name}"] == declared and declared
        assert data.descriptions[f"plant.{name}"] == variable.description and variable.description
    assert data.units["plant.x"] == "m" and data.units["fuzzy.tau_left"] == "N.m"
    assert set(data.units) == set(data.signals) == set(data.descriptions)


def test_log_time_base_wall_or_sim(tmp_path, fmu_dir):
    scenario = short_scenario(tmp_path, 1, stop=0.05, event_time=0.01)
    before = time.time_ns()
    wall = run_fmi(scenario, tmp_path / "wall.mcap", fmu_dir, log_time="wall").log_path
    sim = run_fmi(scenario, tmp_path / "sim.mcap", fmu_dir, log_time="sim").log_path
    stamps = {}
    for path in (wall, sim):
        with open(path, "rb") as handle:
            stamps[path] = [(m.log_time, m.data) for _, c, m in make_reader(handle).iter_messages(topics=["/plant"])]
    wall_times = np.array([s for s, _ in stamps[wall]])
    assert before <= wall_times[0] <= time.time_ns()
    np.testing.assert_array_equal(wall_times - wall_times[0], np.arange(51) * 1_000_000)
    assert [s for s, _ in stamps[sim]] == [k * 1_000_000 for k in range(51)]
    # the messages carry simulated time either way, and the readers use it
    np.testing.assert_array_equal(read_log(wall).times["plant"], read_log(sim).times["plant"])
    assert read_log(wall).signals.keys() == read_log(sim).signals.keys()


def test_single_precision_logs_round_the_diagnostics_and_keep_what_the_indices_use_exact(tmp_path, fmu_dir):
    double = short_scenario(tmp_path, 1, stop=0.5, event_time=0.1)
    text = double.source.read_text() + '\n[logging]\nprecision = "single"\nexact = ["kinematic.e_*"]\n'
    single_path = tmp_path / "single.toml"
    single_path.write_text(text)
    single = load_scenario(single_path)
    exact_run = run_fmi(double, tmp_path / "double.mcap", fmu_dir)
    small_run = run_fmi(single, tmp_path / "single.mcap", fmu_dir)
    exact, small = read_log(exact_run.log_path), read_log(small_run.log_path)
    assert exact.signals.keys() == small.signals.keys()
    kept = {
        "plant.x",
        "plant.y",
        "plant.phi",
        "trajectory.x_d",
        "trajectory.y_d",
        "trajectory.phi_d",
        "kinematic.e_x",
        "kinematic.e_y",
        "kinematic.e_phi",
        "kinematic.e_F",
        "kinematic.e_L",
        "kinematic.e_O",
    }
    rounded = 0
    for name, values in exact.signals.items():
        if name in kept:  # the roles' poses (the indices) and the [logging].exact patterns
            np.testing.assert_array_equal(small.signals[name], values, err_msg=name)
        else:
            np.testing.assert_array_equal(small.signals[name], values.astype(np.float32), err_msg=name)
            rounded += not np.array_equal(small.signals[name], values)
    assert rounded > 40
    assert small_run.indices == exact_run.indices
    with open(small_run.log_path, "rb") as handle:
        channels = make_reader(handle).get_summary().channels.values()
        rows = {
            c.topic: json.loads(c.metadata["fuzzyslip.signals"])
            for c in channels
            if c.metadata.get("fuzzyslip.signals")
        }
    precision = {f"{topic[1:]}.{row['variable']}": row["precision"] for topic, table in rows.items() for row in table}
    assert precision["plant.x"] == precision["kinematic.e_y"] == precision["plant.t"] == "double"
    assert precision["plant.slip_long_1"] == precision["fuzzy.tau_left"] == "single"
    assert small_run.log_path.stat().st_size < 0.8 * exact_run.log_path.stat().st_size


def test_run_log_precision_option(tmp_path, fmu_dir):
    runs = {}
    for precision in ("double", "single"):
        proc = run_cli(
            "run",
            SCENARIOS / "paper_case1.toml",
            "--stop-time",
            "0.2",
            "--fmu-dir",
            fmu_dir,
            "--log-precision",
            precision,
            "--log",
            tmp_path / f"{precision}.mcap",
            "--json",
        )
        assert proc.returncode == 0, proc.stderr
        runs[precision] = json.loads(proc.stdout)
        with open(tmp_path / f"{precision}.mcap", "rb") as handle:
            channel = next(c for c in make_reader(handle).get_summary().channels.values() if c.topic == "/plant")
        rows = {row["variable"]: row["precision"] for row in json.loads(channel.metadata["fuzzyslip.signals"])}
        assert rows["x"] == "double" and rows["slip_long_1"] == precision
    assert runs["single"] == {**runs["double"], "log": runs["single"]["log"]}  # same indices, no override
    assert runs["single"]["overrides"] == {"stop_time": 0.2}
    refused = run_cli("run", SCENARIOS / "paper_case1.toml", "--in-process", "--log-precision", "single")
    assert_one_line_error(refused, "--log-precision")


def test_the_log_compression_is_chosen_per_run_and_every_kind_reads_back_alike(tmp_path, fmu_dir):
    logs = {}
    for compression in ("zstd", "lz4", "none"):
        logs[compression] = tmp_path / f"{compression}.mcap"
        proc = run_cli(
            "run",
            SCENARIOS / "paper_case1.toml",
            "--native",
            "--stop-time",
            "0.5",
            "--fmu-dir",
            fmu_dir,
            "--log-compression",
            compression,
            "--log",
            logs[compression],
        )
        assert proc.returncode == 0, proc.stderr
        with open(logs[compression], "rb") as handle:
            chunks = make_reader(handle).get_summary().chunk_indexes
        assert {chunk.compression for chunk in chunks} == {"" if compression == "none" else compression}
    reference = read_log(logs["zstd"]).signals
    for compression in ("lz4", "none"):
        signals = read_log(logs[compression]).signals
        assert signals.keys() == reference.keys()
        for name, values in reference.items():
            np.testing.assert_array_equal(signals[name], values, err_msg=name)
    sizes = {compression: path.stat().st_size for compression, path in logs.items()}
    assert sizes["zstd"] < sizes["lz4"] < sizes["none"]
    bad = tmp_path / "bad.toml"
    bad.write_text((SCENARIOS / "paper_case1.toml").read_text() + '\n[logging]\ncompression = "gzip"\n')
    refused = run_cli("run", bad, "--native", "--fmu-dir", fmu_dir, "--log", tmp_path / "bad.mcap")
    assert_one_line_error(refused, "[logging].compression must be one of zstd, lz4, none, got 'gzip'")
    assert not (tmp_path / "bad.mcap").exists()


@pytest.mark.parametrize("single", [(), (1, 4, 7, 20, 25)], ids=["double", "mixed"])
def test_fixed_layout_and_canonical_protobuf_decode_alike(single):
    names = ["x", "der(x)", "t", "a.b[1]", "class", "x"] + [f"s{i}" for i in range(20)]  # tags of 1 and 2 bytes
    codec = SignalCodec(
        "my plant", [Signal(n, "m", "d", "single" if i in single else "double") for i, n in enumerate(names)]
    )
    assert codec.fields[:7] == ["t", "x", "der_x_", "t_2", "a_b_1_", "v_class", "x_2"]
    assert codec.schema_name == "fuzzyslip.my_plant"
    rng = np.random.default_rng(3)
    rows = rng.normal(size=(5, len(names)))
    rows[2, :] = 0.0  # proto3 leaves zeros out of canonical messages
    ours = [codec.encode(0.1 * k, row) for k, row in enumerate(rows)]
    Message = message_class(codec.schema_name, codec.schema_data)
    canonical = [
        Message(**{f: v for f, v in zip(codec.fields, [0.1 * k, *row])}).SerializeToString()
        for k, row in enumerate(rows)
    ]
    assert [Message.FromString(m) for m in ours] == [Message.FromString(m) for m in canonical]
    assert len(canonical[2]) < len(ours[2])
    assert len(ours[0]) == len(codec.layout.template) == 9 * (1 + len(names)) + 12 - 4 * len(single)
    payloads = np.frombuffer(b"".join(ours), np.uint8)
    offsets, lengths = np.arange(len(ours)) * len(ours[0]), np.full(len(ours), len(ours[0]))
    schema = Schema(id=1, name=codec.schema_name, encoding="protobuf", data=codec.schema_data)
    columns = ChannelDecoder("protobuf", schema).decode(payloads, offsets, lengths)
    expected = rows.copy()
    expected[:, list(single)] = rows[:, list(single)].astype(np.float32)  # float fields hold the rounded value
    np.testing.assert_array_equal(np.column_stack([columns[f] for f in codec.fields[1:]]), expected)
    assert np.array_equal(expected, rows) == (not single)  # the mixed case really rounds
    np.testing.assert_array_equal(columns["t"], [0.1 * k for k in range(5)])
    assert codec.layout.decode(payloads, offsets) is not None  # read through the fixed layout
    # a payload of another layout is not misread
    other = np.frombuffer(canonical[0][: len(ours[0])].ljust(len(ours[0]), b"\0"), np.uint8)
    assert codec.layout.decode(other, np.zeros(1, dtype=np.int64)) is None


def test_messages_of_another_protobuf_writer_are_read_through_the_generic_decoder(tmp_path, short_log):
    """A log whose signal messages omit zero fields (any protobuf library's default) reads the same."""
    import foxglove
    from foxglove.mcap import MCAPWriteOptions

    ours = read_log(short_log)
    copy = tmp_path / "canonical.mcap"
    context = foxglove.Context()
    writer = foxglove.open_mcap(copy, context=context, writer_options=MCAPWriteOptions())
    with open(short_log, "rb") as handle:
        reader = make_reader(handle)
        for record in reader.iter_metadata():
            writer.write_metadata(record.name, dict(record.metadata))
        channels = {}
        for schema, channel, message in reader.iter_messages():
            if channel.topic not in channels:
                channels[channel.topic] = (
                    foxglove.Channel(
                        channel.topic,
                        message_encoding="protobuf",
                        context=context,
                        metadata=dict(channel.metadata),
                        schema=foxglove.Schema(name=schema.name, encoding="protobuf", data=schema.data),
                    ),
                    message_class(schema.name, schema.data),
                )
            target, Message = channels[channel.topic]
            target.log(Message.FromString(message.data).SerializeToString(), log_time=message.log_time)
    writer.close()
    theirs = read_log(copy)
    assert theirs.signals.keys() == ours.signals.keys()
    for key in ours.signals:
        np.testing.assert_array_equal(theirs.signals[key], ours.signals[key])
    assert any(np.any(v == 0.0) for v in ours.signals.values())  # some messages did leave fields out


def test_logs_of_version_0_1_still_read():
    """A JSON-channel log written by 0.1's code path: the same indices as 0.1 read from it."""
    log = DATA / "log_0_1.mcap"
    data = read_log(log)
    assert data.metadata["fuzzyslip.versions"]["fuzzyslip"] == "0.1.0"
    np.testing.assert_allclose(data.times["plant"], np.arange(201) * 0.001, atol=1e-15)
    assert len(data.signals) == 67 and data.incomplete is None
    assert indices_from_log(log) == json.loads((DATA / "log_0_1.json").read_text())
    metrics = run_cli("metrics", log, "--json")
    assert metrics.returncode == 0 and metrics.stderr == ""


@pytest.fixture(scope="module")
def truncated_log(tmp_path_factory, fmu_dir):
    tmp = tmp_path_factory.mktemp("truncated")
    scenario = short_scenario(tmp, 1, stop=6.0, event_time=1.0)
    log = run_fmi(scenario, tmp / "full.mcap", fmu_dir).log_path
    cut = tmp / "cut.mcap"
    cut.write_bytes(log.read_bytes()[: log.stat().st_size // 3])
    return log, cut


def test_a_truncated_log_is_read_as_far_as_it_goes_and_flagged(truncated_log, tmp_path):
    full, cut = truncated_log
    data, whole = read_log(cut), read_log(full)
    n = len(data.times["plant"])
    assert 0 < n < len(whole.times["plant"]) and data.complete is False
    for key, values in data.signals.items():
        np.testing.assert_array_equal(values, whole.signals[key][: len(values)])
    # the cut may fall inside a step, between two instances' messages: the log covers
    # up to the latest message of any instance
    covered = max(times[-1] for times in data.times.values())
    assert data.incomplete == (f"the file ends before the run's end record; messages up to t = {covered:g} s of 6 s")
    metrics = run_cli("metrics", cut)
    assert metrics.returncode == 0
    samples = json.loads(run_cli("metrics", cut, "--json").stdout)["samples"]
    assert metrics.stderr == f"warning: {cut} is incomplete ({data.incomplete}); indices over {samples} samples\n"
    for command in (
        ("metrics", cut),
        ("export-csv", cut, "--out", tmp_path / "x.csv"),
        ("report", cut, "--out", tmp_path / "r"),
    ):
        strict = run_cli(*command, "--strict")
        assert strict.returncode == 3, strict.stderr
        assert strict.stderr == f"error: {cut} is incomplete ({data.incomplete}) and --strict is given\n"
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "r").exists()
    exported = run_cli("export-csv", cut, "--out", tmp_path / "x.csv")
    assert exported.returncode == 0 and "is incomplete" in exported.stderr
    # a row per time any instance logged (the step the cut fell into: the instances it reached)
    rows = len(np.unique(np.concatenate(list(data.times.values()))))
    assert len((tmp_path / "x.csv").read_text().splitlines()) == 1 + rows
    report = run_cli("report", full, cut, "--out", tmp_path / "r")
    assert report.returncode == 0, report.stderr
    warnings = [line for line in report.stderr.splitlines() if line.startswith("warning: ")]
    assert warnings == [f"warning: {cut} is incomplete ({data.incomplete}); marked in the report"]
    text = (tmp_path / "r" / "report.md").read_text()
    assert "| cut (incomplete) |" in text and f"- `cut`: {data.incomplete}" in text
    assert "`full` is better" not in text and "`cut` is better" not in text


def test_an_interrupted_run_is_flagged_with_the_time_it_reached(tmp_path, fmu_dir):
    """Ctrl-C: the log is finished properly, and readers say where the run stopped."""
    log = tmp_path / "interrupted.mcap"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fuzzyslip",
            "run",
            str(SCENARIOS / "paper_case1.toml"),
            "--log",
            str(log),
            "--fmu-dir",
            str(fmu_dir),
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log.exists() or log.stat().st_size < 100_000):
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    data = read_log(log)
    reached = data.times["plant"][-1]
    assert data.complete and data.incomplete == f"interrupted at t = {reached:g} s of 23 s"
    metrics = run_cli("metrics", log)
    assert metrics.returncode == 0 and metrics.stderr.startswith(f"warning: {log} is incomplete (interrupted at t = ")
    assert run_cli("metrics", log, "--strict").returncode == 3


def test_live_view_serves_the_channels_while_the_run_goes(tmp_path, fmu_dir):
    """A Foxglove WebSocket client gets the advertisement and the run's messages; the log is still written."""
    log = tmp_path / "live.mcap"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fuzzyslip",
            "run",
            str(SCENARIOS / "paper_case1.toml"),
            "--log",
            str(log),
            "--fmu-dir",
            str(fmu_dir),
            "--live",
            "0",
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stderr.readline()
        assert line.startswith("live view: ws://127.0.0.1:"), line
        url = line.split()[2]

        async def client():
            async with websockets.connect(url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"]) as ws:
                advertised = {}
                while not {"/plant", "/plant/pose"} <= set(advertised):
                    message = json.loads(await asyncio.wait_for(ws.recv(), 30))
                    if message["op"] == "advertise":
                        advertised.update({c["topic"]: c for c in message["channels"]})
                plant = advertised["/plant"]
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": plant["id"]}]}))
                payloads = []
                while len(payloads) < 5:
                    frame = await asyncio.wait_for(ws.recv(), 30)
                    if isinstance(frame, bytes) and frame[0] == 1:  # opcode 1: message data
                        payloads.append(frame[1 + 4 + 8 :])
                return plant, payloads

        plant, payloads = asyncio.run(client())
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    assert plant["encoding"] == "protobuf" and plant["schemaName"] == "fuzzyslip.plant"
    Message = message_class("fuzzyslip.plant", base64.b64decode(plant["schema"]))
    times = [Message.FromString(p).t for p in payloads]
    assert times == sorted(times) and times[-1] > times[0] >= 0.0
    assert read_log(log).times["plant"][-1] >= times[-1]
    assert proc.returncode == 130


def test_the_shipped_foxglove_layout_is_generated_and_plots_logged_signals(short_log, tmp_path):
    out = tmp_path / "layout.json"
    made = run_cli("foxglove-layout", SCENARIOS / "paper_case1.toml", "--out", out)
    assert made.returncode == 0, made.stderr
    assert out.read_text() == (REPO / "docs" / "foxglove-layout.json").read_text()
    layout = json.loads(out.read_text())
    panels, stack = [], [layout["content"]]
    while stack:
        node = stack.pop()
        if node["type"] == "panel":
            panels.append(node)
        stack += [item["content"] for item in node.get("items", [])]
    data = read_log(short_log)
    fields = {}
    with open(short_log, "rb") as handle:
        for channel in make_reader(handle).get_summary().channels.values():
            rows = json.loads(channel.metadata.get("fuzzyslip.signals", "[]"))
            fields[channel.topic] = {row["field"] for row in rows}
    plotted = [series["value"] for p in panels if p["panelType"] == "Plot" for series in p["config"]["paths"]]
    assert len(plotted) == 3 + 8 + 8
    for path in plotted:
        topic, field = path.rsplit(".", 1)
        assert field in fields[topic], path
        assert f"{topic[1:]}.{field}" in data.signals
    three_d = next(p for p in panels if p["panelType"] == "ThreeDee")
    shown = {"/plant/pose", "/trajectory/pose", "/plant/scene"}
    assert set(three_d["config"]["topics"]) == shown <= set(fields)  # every topic it shows is logged


def test_a_damaged_first_chunk_is_skipped_with_a_one_line_warning(short_log, tmp_path):
    """Bytes overwritten in a log whose summary is intact: the chunk is named with the time it
    held and skipped, the rest read (tests/test_streaming.py: logs of many chunks)."""
    data = bytearray(short_log.read_bytes())
    with open(short_log, "rb") as handle:  # inside the first chunk's compressed records, wherever the file puts it
        chunk = make_reader(handle).get_summary().chunk_indexes[0]
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle : middle + 64] = bytes(64)
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    proc = run_cli("metrics", damaged)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.startswith(
        f"warning: {damaged} is incomplete (skipped: a damaged chunk at byte {chunk.chunk_start_offset} ("
    )
    assert "t = 0..0 s lost); indices over 500 samples\n" in proc.stderr and proc.stderr.count("\n") == 1
    assert run_cli("metrics", damaged, "--strict").returncode == 3


SIX_SECONDS = {"fuzzyslip.scenario": {"stop_time": "6"}}
TIMES = {"a": np.array([0.0, 1.0, 2.5]), "b": np.array([0.0, 2.0]), "empty": np.array([])}


def ended(status=None, message=None, stop="6"):
    result = {"status": status} if status else {}
    return {
        "fuzzyslip.scenario": {"stop_time": stop},
        "fuzzyslip.result": result | ({"message": message} if message else {}),
    }


@pytest.mark.parametrize(
    "metadata, complete, losses, times, expected",
    [
        (ended("completed"), True, [], TIMES, None),
        (ended("completed"), True, ["x", "y"], TIMES, "skipped: x; y"),
        (SIX_SECONDS, False, [], TIMES, "the file ends before the run's end record; messages up to t = 2.5 s of 6 s"),
        (SIX_SECONDS, True, [], {}, "the file ends before the run's end record; no messages of 6 s"),
        # an end record, but the file did not end cleanly after it
        (
            ended("completed"),
            False,
            ["x"],
            TIMES,
            "the file ends before the run's end record; messages up to t = 2.5 s of 6 s; skipped: x",
        ),
        (ended("failed", "boom"), True, ["x"], TIMES, "the run failed at t = 2.5 s of 6 s: boom; skipped: x"),
        (ended("failed"), True, [], TIMES, "the run failed at t = 2.5 s of 6 s"),
        (ended(message="boom"), True, [], {}, "the run ended, no messages of 6 s: boom"),
        (ended("interrupted", "ctrl-c"), True, ["x"], TIMES, "interrupted at t = 2.5 s of 6 s; skipped: x"),
        (ended("interrupted", stop="soon"), True, [], TIMES, "interrupted at t = 2.5 s"),
        (ended("interrupted", stop=None), True, [], {}, "interrupted, no messages"),
    ],
)
def test_why_a_log_does_not_cover_its_run_in_every_case(metadata, complete, losses, times, expected):
    """The reader's one sentence for each way a log can end, written out by hand."""
    assert incompleteness(metadata, complete, losses, times) == expected


def test_a_chosen_part_of_a_log_is_read_as_the_same_part_of_the_whole(short_log):
    """Instances by name or by a callable on the metadata, variables by name: those and only those,
    with the same values as in the whole log."""
    whole = read_log(short_log)
    by_name = read_log(short_log, instances=["plant", "fuzzy"])
    by_callable = read_log(
        short_log, instances=lambda meta: [n for n in ("plant", "fuzzy") if n in meta["fuzzyslip.fmus"]]
    )
    for part in (by_name, by_callable):
        assert set(part.times) == {"plant", "fuzzy"}
        expected = {key for key in whole.signals if key.split(".")[0] in ("plant", "fuzzy")}
        assert set(part.signals) == expected and set(part.units) == expected
        for key in expected:
            np.testing.assert_array_equal(part.signals[key], whole.signals[key])
    fields = read_log(short_log, instances=["plant"], fields={"plant": ["x", "phi"]})
    assert set(fields.signals) == {"plant.x", "plant.phi"}
    np.testing.assert_array_equal(fields.signals["plant.phi"], whole.signals["plant.phi"])


def test_a_matrix_is_read_in_its_shape_and_its_columns_named_from_one():
    """An FMI 3.0 2 x 3 Int16 matrix logged row after row: (n, 2, 3) in its type, its columns
    named with FMI's 1-based indices, row first."""
    logged = np.arange(12, dtype=np.int32).reshape(2, 6)  # two samples, as decoded from sfixed32
    values = typed_values({"type": "Int16", "shape": [2, 3]}, logged)
    assert values.dtype == np.int16 and values.shape == (2, 2, 3)
    columns = element_columns("m.A", values)
    assert [name for name, _ in columns] == ["m.A[1,1]", "m.A[1,2]", "m.A[1,3]", "m.A[2,1]", "m.A[2,2]", "m.A[2,3]"]
    np.testing.assert_array_equal(columns[5][1], [5, 11])  # A[2,3]: the last of each sample's six
    vector = typed_values({"type": "Float64", "shape": [3]}, np.ones((4, 3)))
    assert vector.shape == (4, 3) and [n for n, _ in element_columns("v", vector)] == ["v[1]", "v[2]", "v[3]"]
    assert element_columns("s", np.zeros(4))[0][0] == "s"
