"""Read-back that streams: logs of many chunks (a small chunk size forced) read batch by batch
give what an independent whole-file reader gives; incomplete and damaged logs; time windows
across chunk boundaries; the streaming reductions against numpy's whole-array ones."""

import json

import numpy as np
import pytest
from conftest import SCENARIOS, run_cli
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import fuzzyslip
from fuzzyslip.cosim import log_file, mcap_log
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.streaming import CommonTimes, Envelope, PairwiseSum
from fuzzyslip.paper.indices import indices_from_signals, on_common_times
from fuzzyslip.paper.log_indices import indices_from_log, log_indices
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario

SMALL_CHUNK = 16 * 1024


def small_chunk_log(path, fmu_dir, monkeypatch, stop=3.0, compression="zstd"):
    """A native paper case-1 run (its f_r event inside) logged in chunks of 16 KB."""
    monkeypatch.setattr(mcap_log, "CHUNK_SIZE", SMALL_CHUNK)
    text = (SCENARIOS / "paper_case1.toml").read_text().replace("time = 12.0", "time = 1.0")
    scenario_file = path.parent / f"{path.stem}.toml"
    scenario_file.write_text(text)
    scenario = load_scenario(scenario_file).with_overrides(stop_time=stop).with_logging(compression=compression)
    scenario = fuzzyslip.Scenario._of(scenario).with_native()
    return run_fmi(scenario, path, fmu_dir).log_path


@pytest.fixture(scope="module")
def chunked(tmp_path_factory, fmu_dir):
    with pytest.MonkeyPatch.context() as monkeypatch:
        return small_chunk_log(tmp_path_factory.mktemp("chunked") / "run.mcap", fmu_dir, monkeypatch)


def whole_file(path):
    """Every fuzzyslip channel of a log through the mcap library's own reader and protobuf
    decoder, message by message: instance -> field -> array (the oracle of the batch reader)."""
    columns: dict = {}
    with open(path, "rb") as handle:
        for _, channel, _, decoded in make_reader(handle, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if not channel.topic.count("/") == 1 or channel.topic.endswith("pose"):
                continue
            row = columns.setdefault(channel.topic[1:], {})
            for descriptor in decoded.DESCRIPTOR.fields:
                row.setdefault(descriptor.name, []).append(getattr(decoded, descriptor.name))
    return {inst: {k: np.asarray(v) for k, v in fields.items()} for inst, fields in columns.items()}


def chunk_offsets(path):
    with open(path, "rb") as handle:
        return sorted(make_reader(handle).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)


def test_many_chunks_read_in_batches_equal_the_whole_file_reader(chunked, monkeypatch):
    assert len(chunk_offsets(chunked)) > 40
    oracle = whole_file(chunked)
    for batch_bytes in (1, 100_000, log_file.BATCH_BYTES):  # a batch per chunk, a few, all
        monkeypatch.setattr(log_file, "BATCH_BYTES", batch_bytes)
        data = read_log(chunked)
        assert data.losses == [] and data.incomplete is None
        assert set(data.times) == set(oracle)
        for instance, fields in oracle.items():
            np.testing.assert_array_equal(data.times[instance], fields["t"])
            described = {r["field"]: r["variable"] for r in json.loads(_channel_metadata(chunked, instance))}
            for field, values in fields.items():
                if field != "t":
                    np.testing.assert_array_equal(data.signals[f"{instance}.{described[field]}"], values)


def _channel_metadata(path, instance):
    with open(path, "rb") as handle:
        for channel in make_reader(handle).get_summary().channels.values():
            if channel.topic == f"/{instance}":
                return channel.metadata["fuzzyslip.signals"]
    raise AssertionError(instance)


def test_streamed_indices_have_the_bits_of_the_whole_array_indices(chunked, monkeypatch):
    oracle = whole_file(chunked)
    times, pose, reference = on_common_times(
        oracle["plant"]["t"],
        {k: oracle["plant"][k] for k in ("x", "y", "phi")},
        oracle["trajectory"]["t"],
        {k: oracle["trajectory"][k] for k in ("x_d", "y_d", "phi_d")},
    )
    expected = indices_from_signals(times, reference, pose, 0.0)
    for batch_bytes in (1, 50_000, log_file.BATCH_BYTES):
        monkeypatch.setattr(log_file, "BATCH_BYTES", batch_bytes)
        assert indices_from_log(chunked) == expected  # to the last bit, not approximately
    assert fuzzyslip.read_log(chunked).indices == expected


def test_a_time_window_across_chunk_boundaries_and_every_kth_point(chunked):
    result = fuzzyslip.read_log(chunked)
    full = whole_file(chunked)["plant"]
    frame = result.to_pandas(columns=["plant.x", "plant.phi"], start=0.4155, stop=2.2, every=7)
    inside = (full["t"] >= 0.4155) & (full["t"] <= 2.2)
    np.testing.assert_array_equal(frame.index.to_numpy(), full["t"][inside][::7])
    np.testing.assert_array_equal(frame["plant.x"].to_numpy(), full["x"][inside][::7])
    np.testing.assert_array_equal(frame["plant.phi"].to_numpy(), full["phi"][inside][::7])
    assert list(frame.columns) == ["plant.x", "plant.phi"] and frame.attrs["units"] == {
        "plant.x": "m",
        "plant.phi": "rad",
    }
    # the window's chunks only: a window at the end reads a small part of the file
    late = result.to_pandas(columns=["plant.x"], start=2.9)
    np.testing.assert_array_equal(late["plant.x"].to_numpy(), full["x"][full["t"] >= 2.9])
    with pytest.raises(fuzzyslip.FuzzyslipError, match="every = 0: must be a whole number >= 1"):
        result.to_pandas(every=0)
    with pytest.raises(fuzzyslip.FuzzyslipError, match="plant.nope: no such signal"):
        result.to_pandas(columns=["plant.nope"])


def test_a_log_cut_anywhere_reads_to_its_last_whole_chunk(chunked, tmp_path):
    whole = read_log(chunked)
    data = chunked.read_bytes()
    for fraction in (0.17, 0.5, 0.83):
        cut = tmp_path / f"cut{fraction}.mcap"
        cut.write_bytes(data[: int(len(data) * fraction)])
        part = read_log(cut)
        assert part.complete is False and part.losses == []
        n = len(part.times["plant"])
        assert 0 < n < len(whole.times["plant"])
        for key, values in part.signals.items():
            np.testing.assert_array_equal(values, whole.signals[key][: len(values)])
        read = log_indices(cut)
        assert read.incomplete == part.incomplete and read.indices["samples"] > 0


def test_a_damaged_chunk_is_skipped_named_and_refused_under_strict(chunked, tmp_path):
    chunks = chunk_offsets(chunked)
    victim = chunks[len(chunks) // 2]
    data = bytearray(chunked.read_bytes())
    middle = victim.chunk_start_offset + victim.chunk_length // 2
    data[middle : middle + 32] = bytes(b ^ 0xFF for b in data[middle : middle + 32])
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    whole, part = read_log(chunked), read_log(damaged)
    assert len(part.losses) == 1 and f"a damaged chunk at byte {victim.chunk_start_offset}" in part.losses[0]
    # the time span lost is named, and nothing of it is reported: the rest equals the intact log
    t = whole.times["plant"]
    lost = (t >= (victim.message_start_time - chunks[0].message_start_time) / 1e9 - 1e-9) & (
        t <= (victim.message_end_time - chunks[0].message_start_time) / 1e9 + 1e-9
    )
    assert 0 < lost.sum() < len(t)
    assert f"t = {t[lost][0]:.6g}..{t[lost][-1]:.6g} s lost" in part.losses[0]
    kept = np.isin(t, part.times["plant"])
    np.testing.assert_array_equal(part.times["plant"], t[kept])
    # what is missing lies in the chunk's span (a boundary step's messages may sit in the chunk before)
    assert 0 < (~kept).sum() <= lost.sum() and np.isin(t[~kept], t[lost]).all()
    np.testing.assert_array_equal(part.signals["plant.x"], whole.signals["plant.x"][kept])
    assert part.incomplete == f"skipped: {part.losses[0]}"
    metrics = run_cli("metrics", damaged)
    assert metrics.returncode == 0
    assert metrics.stderr.startswith(f"warning: {damaged} is incomplete (skipped: a damaged chunk at byte ")
    assert metrics.stderr.count("\n") == 1
    for command in (("metrics", damaged), ("export-csv", damaged, "--out", tmp_path / "x.csv")):
        strict = run_cli(*command, "--strict")
        assert strict.returncode == 3, strict.stderr
        assert strict.stderr == f"error: {damaged} is incomplete ({part.incomplete}) and --strict is given\n"
    assert not (tmp_path / "x.csv").exists() and not list(tmp_path.glob(".*partial"))
    exported = run_cli("export-csv", damaged, "--out", tmp_path / "x.csv")
    assert exported.returncode == 0 and "is incomplete (skipped: a damaged chunk" in exported.stderr
    rows = (tmp_path / "x.csv").read_text().splitlines()
    union = np.unique(np.concatenate(list(part.times.values())))
    assert len(rows) == 1 + len(union)  # the boundary step whose plant message survived has a row too
    header = rows[0].split(",")
    for row in rows[1:]:  # every row's plant x is the intact log's at that row's time
        cells = row.split(",")
        if cells[header.index("plant.x")]:
            at = np.searchsorted(t, float(cells[0]))
            assert float(cells[header.index("plant.x")]) == whole.signals["plant.x"][at]


def test_a_bit_flip_in_an_uncompressed_chunk_is_caught_by_its_crc(tmp_path, fmu_dir, monkeypatch):
    log = small_chunk_log(tmp_path / "none.mcap", fmu_dir, monkeypatch, stop=1.0, compression="none")
    chunks = chunk_offsets(log)
    victim = chunks[3]
    data = bytearray(log.read_bytes())
    data[victim.chunk_start_offset + victim.chunk_length - 40] ^= 0x01  # a value's low bit: still decodes
    flipped = tmp_path / "flipped.mcap"
    flipped.write_bytes(bytes(data))
    part = read_log(flipped)
    assert len(part.losses) == 1 and "its CRC does not match" in part.losses[0]
    whole = read_log(log)
    assert len(part.times["plant"]) < len(whole.times["plant"])


def test_pairwise_sum_has_numpys_bits_for_any_length_and_split():
    rng = np.random.default_rng(7)
    for n in [*range(0, 300), 1000, 8191, 8192, 8193, 100_001, 1_000_003]:
        values = rng.standard_normal(n) ** 2 * 1e-4
        total = PairwiseSum(n)
        at = 0
        while at < n:
            k = int(rng.integers(1, max(2, n // 5 + 2)))
            total.add(values[at : at + k])
            at += k
        assert total.total() == np.sum(values), n
    with pytest.raises(ValueError, match="3 values added of the 4 announced"):
        short = PairwiseSum(4)
        short.add([1.0, 2.0, 3.0])
        short.total()


def test_common_times_equal_intersect1d_for_any_batches():
    rng = np.random.default_rng(3)
    a = np.cumsum(rng.integers(1, 3, 5000)) * 0.001
    b = np.cumsum(rng.integers(1, 4, 4000)) * 0.001
    expected, ia, ib = np.intersect1d(a, b, assume_unique=True, return_indices=True)
    pairs, got = CommonTimes("t"), []
    cuts_a = np.sort(rng.integers(0, len(a), 30))
    cuts_b = np.sort(rng.integers(0, len(b), 30))
    for (a0, a1), (b0, b1) in zip(
        zip(np.r_[0, cuts_a], np.r_[cuts_a, len(a)]), zip(np.r_[0, cuts_b], np.r_[cuts_b, len(b)])
    ):
        got.append(pairs.feed({"t": a[a0:a1], "v": a[a0:a1] * 2}, {"t": b[b0:b1], "w": -b[b0:b1]}))
    got.append(pairs.finish())
    np.testing.assert_array_equal(np.concatenate([g[0] for g in got]), expected)
    np.testing.assert_array_equal(np.concatenate([g[1]["v"] for g in got if g[1] is not None]), a[ia] * 2)
    np.testing.assert_array_equal(np.concatenate([g[2]["w"] for g in got if g[2] is not None]), -b[ib])


def test_an_envelope_keeps_every_column_s_extremes_and_few_points_whole():
    t = np.linspace(0.0, 100.0, 1_000_001)
    v = np.sin(t) + np.where(np.abs(t - 37.123) < 1e-4, 5.0, 0.0)  # a spike two samples wide
    envelope = Envelope(0.0, 100.0, 500)
    for at in range(0, len(t), 77_777):
        envelope.add(t[at : at + 77_777], v[at : at + 77_777])
    x, y = envelope.line()
    assert len(x) == 1000 and np.all(np.diff(x) >= 0)
    assert y.max() == v.max() and y.min() == v.min()  # the spike and the troughs are drawn
    column = np.minimum((t / 100.0 * 500).astype(int), 499)
    assert np.array_equal(y[1::2] + y[::2], np.array([v[column == c].min() + v[column == c].max() for c in range(500)]))
    few = Envelope(0.0, 1.0, 500)
    few.add(t[:300], v[:300])
    assert np.array_equal(few.line()[1], v[:300])


def test_a_dataframe_of_instances_at_other_steps_is_on_the_union_of_their_times(tmp_path, fmu_dir):
    text = (SCENARIOS / "paper_case1.toml").read_text().replace("stop_time = 23.0", "stop_time = 0.2")
    text = text.replace("time = 12.0", "time = 0.1").replace(
        'model = "ReferenceTrajectory"', 'model = "NativeReferenceTrajectory"\nstep = 0.002'
    )
    (tmp_path / "multi.toml").write_text(text)
    result = fuzzyslip.run(tmp_path / "multi.toml", native=True, log=tmp_path / "multi.mcap", fmu_dir=fmu_dir)
    again = fuzzyslip.read_log(result.log_path)
    frame = again.to_pandas(columns=["plant.x", "trajectory.x_d"])
    x_d = again["trajectory.x_d"]
    np.testing.assert_array_equal(frame.index.to_numpy(), again["plant.x"].times)  # every 1 ms
    assert len(x_d) == 101 and len(frame) == 201
    assert frame["trajectory.x_d"].isna().sum() == 100  # the odd milliseconds
    np.testing.assert_array_equal(frame["trajectory.x_d"].dropna().to_numpy(), x_d.values)


def test_the_indices_of_a_synthetic_log_computed_by_hand(tmp_path):
    """A plant and a trajectory of closed form (C FMUs: x = t, y = t^2 / 2, phi = sin t, and the
    reference x_d = x + 0.01 sin 3t, y_d = y - 0.02 cos t, phi_d = phi + 0.05 t), run and logged:
    the log's indices are the errors' RMS and maxima summed here term by term (math.fsum), at the
    points after the start."""
    import math

    from fuzzyslip.models.trivial_fmus import TrivialModel, build_trivial_fmu
    from fuzzyslip_models.component import inp, out

    plant = TrivialModel(  # the plant contract's variables (unconnected here), the pose in closed form
        "ClosedFormPlant",
        "x = t, y = t^2 / 2, phi = sin t",
        (
            inp("tau_left", "left torque", "N.m"),
            inp("tau_right", "right torque", "N.m"),
            out("x", "x", "m"),
            out("y", "y", "m"),
            out("phi", "heading", "rad"),
            out("v_meas", "speed", "m/s"),
            out("omega_meas", "yaw rate", "rad/s"),
        ),
        "R(x) = start_time; R(y) = 0.5 * start_time * start_time; R(phi) = sin(start_time);",
        "double s = t + h; R(x) = s; R(y) = 0.5 * s * s; R(phi) = sin(s); R(v_meas) = 1.0; R(omega_meas) = cos(s);",
    )
    reference = TrivialModel(
        "ClosedFormReference",
        "the plant's pose plus known errors",
        (out("x_d", "x_d", "m"), out("y_d", "y_d", "m"), out("phi_d", "phi_d", "rad")),
        "double s = start_time; R(x_d) = s + 0.01 * sin(3 * s); R(y_d) = 0.5 * s * s - 0.02 * cos(s); "
        "R(phi_d) = sin(s) + 0.05 * s;",
        "double s = t + h; R(x_d) = s + 0.01 * sin(3 * s); R(y_d) = 0.5 * s * s - 0.02 * cos(s); "
        "R(phi_d) = sin(s) + 0.05 * s;",
    )
    for model in (plant, reference):
        build_trivial_fmu(model, tmp_path)
    (tmp_path / "synthetic.toml").write_text(
        'name = "synthetic"\n[run]\nstop_time = 2.0\nstep = 0.01\n'
        '[instances.trajectory]\nfmu = "ClosedFormReference.fmu"\nrole = "trajectory"\n'
        '[instances.plant]\nfmu = "ClosedFormPlant.fmu"\nrole = "plant"\n'
    )
    log = tmp_path / "synthetic.mcap"
    proc = run_cli("run", tmp_path / "synthetic.toml", "--log", log)
    assert proc.returncode == 0, proc.stderr
    indices = indices_from_log(log)
    times = [k * 0.01 for k in range(1, 201)]
    errors = {
        "e_x": [0.01 * math.sin(3 * s) for s in times],
        "e_y": [-0.02 * math.cos(s) for s in times],
        "e_phi": [0.05 * s for s in times],
    }
    assert indices["samples"] == 200
    for name, values in errors.items():
        rms = math.sqrt(math.fsum(e * e for e in values) / len(values))
        assert indices["rmse"][name] == pytest.approx(rms, rel=1e-12)
        assert indices["max"][name] == pytest.approx(max(abs(e) for e in values), rel=1e-12)
