"""Real-time pacing (run --realtime) and a live view that can be watched (run --live-wait)."""

import asyncio
import json
import re
import subprocess
import sys

import pytest
import websockets
from conftest import REPO, assert_one_line_error, run_cli
from mcap.reader import make_reader

from fuzzyslip.cosim.log_reader import read_log_metadata
from fuzzyslip.cosim.mcap_log import POSE_PERIOD_S
from fuzzyslip.cosim.pacing import RealTimePacer


class SimulatedClock:
    """A wall clock that moves only when told to, or when the pacer sleeps."""

    def __init__(self):
        self.now = 100.0
        self.sleeps = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


def paced(factor, step, work, points=100):
    """Pace ``points`` points on a simulated clock; ``work(k)``: the wall seconds step k takes."""
    clock = SimulatedClock()
    pacer = RealTimePacer(factor, step, clock=clock, sleep=clock.sleep)
    pacer.start()
    for k in range(1, points + 1):
        clock.now += work(k)
        pacer.wait(k, clock())
    return pacer, clock


def test_the_pacer_holds_each_point_to_its_wall_time():
    pacer, clock = paced(2.0, 0.01, lambda k: 0.001)
    # each step takes 1 ms of the 5 ms it has: the pacer sleeps the other 4, point k leaves at start + k h / 2
    assert all(abs(s - 0.004) < 1e-12 for s in clock.sleeps) and len(clock.sleeps) == 100
    assert clock.now == pytest.approx(100.0 + 100 * 0.005, abs=1e-12)
    record = pacer.record()
    assert record["overruns"] == 0 and record["worst_lag_s"] == 0.0
    assert record["achieved_factor"] == pytest.approx(2.0, rel=1e-9)


def test_steps_that_fall_behind_are_counted_and_caught_up():
    # step 10 takes 30.1 ms at 1 ms steps in real time: it and the steps until the schedule is met again lag
    pacer, clock = paced(1.0, 0.001, lambda k: 0.0301 if k == 10 else 0.0002)
    record = pacer.record()
    # step 10 leaves 29.1 ms late; each step after catches up 0.8 ms (1 ms due, 0.2 ms taken): the 31
    # steps until the lag is 5 ms or less are counted
    assert record["worst_lag_s"] == pytest.approx(0.0291, abs=1e-9)
    assert record["overruns"] == 31
    assert clock.now == pytest.approx(100.0 + 0.1, abs=1e-9)  # and the end is on schedule again
    assert record["achieved_factor"] == pytest.approx(1.0, rel=1e-9)


def test_a_run_that_cannot_keep_up_is_not_slowed():
    pacer, clock = paced(1.0, 0.001, lambda k: 0.002)  # every step takes twice its share
    assert clock.sleeps == []
    record = pacer.record()
    assert record["overruns"] == sum(0.001 * k > 0.005 for k in range(1, 101))
    assert record["achieved_factor"] == pytest.approx(0.5, rel=1e-9)


def assert_consistent_pacing(record, factor, stop_time, step=0.001):
    """What a record must say whatever the machine's load: no point leaves before its time and none
    later than the worst lag, so between the first paced point (k = 1) and the last the wall time is
    the schedule's plus or minus that lag."""
    span = stop_time - step  # simulated time from the first paced point to the last
    lag = float(record["worst_lag_s"])
    achieved = float(record["achieved_factor"])
    assert span / (span / factor + lag) - 1e-9 <= achieved <= span / max(span / factor - lag, 1e-12) + 1e-9
    if int(record["overruns"]) == 0:  # nothing fell behind: the schedule itself, to 5 ms in 2 s
        assert achieved == pytest.approx(factor, rel=0.01)


def test_realtime_paces_the_run_and_records_its_factor(tmp_path, fmu_dir):
    log = tmp_path / "paced.mcap"
    proc = run_cli(
        "run", "paper_case1", "--native", "--stop-time", "2", "--realtime", "--log", log, "--fmu-dir", fmu_dir
    )
    assert proc.returncode == 0, proc.stderr
    line = re.search(r"paced at 1x real time: (\d+) steps fell behind \(worst lag ([0-9.]+) ms\)", proc.stdout)
    assert line, proc.stdout
    result = read_log_metadata(log)["fuzzyslip.result"]
    assert result["status"] == "completed" and float(result["realtime_factor"]) == 1.0
    assert int(result["overruns"]) == int(line.group(1))
    assert_consistent_pacing(result, 1.0, 2.0)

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
    pacing = json.loads(faster.stdout)["realtime"]
    assert pacing["realtime_factor"] == 4.0
    assert_consistent_pacing(pacing, 4.0, 2.0)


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
    assert 0 < len(poses) <= 101  # the grid's points: the server may drop some under load, never add one
    # the live view sends at most 30 signal messages per wall second (its throttle, LiveView rate)
    wall = float(read_log_metadata(log)["fuzzyslip.result"]["wall_time_s"])
    assert 0 < len(signals) <= 30 * wall + 2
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
