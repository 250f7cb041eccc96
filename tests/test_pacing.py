"""Real-time pacing (run --realtime) and a live view that can be watched (run --live-wait)."""

import asyncio
import json
import re
import subprocess
import sys

import websockets
from conftest import REPO, assert_one_line_error, run_cli
from mcap.reader import make_reader

from fuzzyslip.cosim.log_reader import read_log_metadata
from fuzzyslip.cosim.mcap_log import POSE_PERIOD_S


def wall_time(stdout: str) -> float:
    return float(re.search(r"steps in ([0-9.]+) s wall time", stdout).group(1))


def test_realtime_paces_the_run_to_the_wall_clock_and_reports_overruns(tmp_path, fmu_dir):
    log = tmp_path / "paced.mcap"
    proc = run_cli(
        "run", "paper_case1", "--native", "--stop-time", "2", "--realtime", "--log", log, "--fmu-dir", fmu_dir
    )
    assert proc.returncode == 0, proc.stderr
    # the unpaced native run takes a fraction of this; paced, the last point waits for t = 2 s
    assert 2.0 <= wall_time(proc.stdout) < 2.5, proc.stdout
    line = re.search(r"paced at 1x real time: (\d+) steps fell behind \(worst lag ([0-9.]+) ms\)", proc.stdout)
    assert line, proc.stdout
    result = read_log_metadata(log)["fuzzyslip.result"]
    assert result["status"] == "completed" and float(result["realtime_factor"]) == 1.0
    assert int(result["overruns"]) == int(line.group(1))

    faster = run_cli(
        "run",
        "paper_case1",
        "--native",
        "--stop-time",
        "2",
        "--realtime",
        "4",
        "--json",
        "--log",
        tmp_path / "fast.mcap",
        "--fmu-dir",
        fmu_dir,
    )
    assert faster.returncode == 0, faster.stderr
    assert json.loads(faster.stdout)["realtime"]["realtime_factor"] == 4.0
    assert 0.5 <= wall_time(faster.stderr + faster.stdout) < 1.0


def test_bad_pacing_options_are_one_line_errors(fmu_dir):
    assert_one_line_error(run_cli("run", "paper_case1", "--realtime", "0"), "--realtime 0", "> 0")
    assert_one_line_error(run_cli("run", "paper_case1", "--live-wait", "-1"), "--live-wait -1")
    assert_one_line_error(run_cli("run", "paper_case1", "--in-process", "--realtime"), "--in-process", "--realtime")


def frames_of_a_late_client(url: str, topics: tuple) -> tuple[dict, list]:
    """Connect, learn the channels, wait a moment (the run must wait too), subscribe to
    ``topics``, and collect every message until the run ends: (channels, [(topic, log time, payload)])."""

    async def client():
        async with websockets.connect(url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"]) as ws:
            advertised = {}
            while not set(topics) <= set(advertised):
                message = json.loads(await asyncio.wait_for(ws.recv(), 30))
                if message["op"] == "advertise":
                    advertised.update({c["topic"]: c for c in message["channels"]})
            await asyncio.sleep(0.5)
            subscriptions = [{"id": i, "channelId": advertised[topic]["id"]} for i, topic in enumerate(topics)]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            frames = []
            try:
                while True:
                    frame = await asyncio.wait_for(ws.recv(), 60)
                    if isinstance(frame, bytes) and frame[0] == 1:  # opcode 1: message data
                        subscription = int.from_bytes(frame[1:5], "little")
                        frames.append((topics[subscription], int.from_bytes(frame[5:13], "little"), frame[13:]))
            except websockets.ConnectionClosed:  # the run ended and stopped the server
                return advertised, frames

    return asyncio.run(client())


def test_live_wait_starts_the_run_for_the_first_client_with_poses_on_the_log_grid(tmp_path, fmu_dir):
    log = tmp_path / "live.mcap"
    command = [
        sys.executable,
        "-m",
        "fuzzyslip",
        "run",
        "paper_case1",
        "--native",
        "--stop-time",
        "1",
        "--realtime",
        "--live",
        "0",
        "--live-wait",
        "60",
        "--log-time",
        "sim",
        "--log",
        str(log),
        "--fmu-dir",
        str(fmu_dir),
    ]
    proc = subprocess.Popen(command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        assert line.startswith("live view: ws://127.0.0.1:") and "waiting up to 60 s" in line, line
        _, frames = frames_of_a_late_client(line.split()[2], ("/plant", "/plant/pose"))
    finally:
        stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert "warning" not in stderr
    signals = [(t, payload) for topic, t, payload in frames if topic == "/plant"]
    poses = [(t, payload) for topic, t, payload in frames if topic == "/plant/pose"]
    assert signals[0][0] == 0 and poses[0][0] == 0  # the client saw the run from its first point
    grid_ns = round(POSE_PERIOD_S * 1e9)
    assert all(t % grid_ns == 0 for t, _ in poses) and [t for t, _ in poses] == sorted({t for t, _ in poses})
    assert len(poses) >= 90  # of the 101 on the grid: the server may drop some under load, never add one
    assert 20 <= len(signals) <= 60  # throttled to about 30 steps per second of a 1 s run
    logged = {}
    with open(log, "rb") as handle:
        for _, channel, message in make_reader(handle).iter_messages(topics=["/plant", "/plant/pose"]):
            logged[(channel.topic, message.log_time)] = message.data
    for topic, t, payload in frames:  # every message sent is the log's message of that point, byte for byte
        assert logged[(topic, t)] == payload


def test_live_wait_without_a_client_starts_after_the_timeout_with_a_warning(tmp_path, fmu_dir):
    proc = run_cli(
        "run",
        "paper_case1",
        "--native",
        "--stop-time",
        "0.5",
        "--live-wait",
        "0.5",
        "--live",
        "0",
        "--log",
        tmp_path / "alone.mcap",
        "--fmu-dir",
        fmu_dir,
    )
    assert proc.returncode == 0, proc.stderr
    assert "warning: no client subscribed to the live view within 0.5 s; the run starts without one" in proc.stderr
