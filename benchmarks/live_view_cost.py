"""What the live view costs a run: the paper run logged to a file, with and without `--live`
and a Foxglove WebSocket client subscribed to every channel, alternately in one process:

    .venv/bin/python benchmarks/live_view_cost.py [--repeats N] [--native]

Needs the test extra (`websockets`, for the client).
"""

import argparse
import asyncio
import json
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import websockets

from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.fmu_dirs import DEFAULT_FMU_DIR
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario

REPO = Path(__file__).resolve().parents[1]


class Client(threading.Thread):
    """Subscribes to every advertised channel and counts the messages until the server goes."""

    def __init__(self, url: str):
        super().__init__(daemon=True)
        self.url, self.messages = url, 0

    def run(self):
        asyncio.run(self._listen())

    async def _listen(self):
        try:
            async with websockets.connect(self.url, subprotocols=["foxglove.sdk.v1"]) as ws:
                async for frame in ws:
                    if isinstance(frame, bytes):
                        self.messages += 1
                        continue
                    message = json.loads(frame)
                    if message["op"] == "advertise":
                        await ws.send(
                            json.dumps(
                                {
                                    "op": "subscribe",
                                    "subscriptions": [
                                        {"id": c["id"], "channelId": c["id"]} for c in message["channels"]
                                    ],
                                }
                            )
                        )
        except websockets.ConnectionClosed:
            pass


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--native", action="store_true", help="run the native C twins (the cost shows more)")
    args = parser.parse_args()
    scenario = load_scenario(REPO / "scenarios" / "paper_case1.toml")
    if args.native:
        scenario = scenario.with_models(TWIN_OF)
    build_fmus(DEFAULT_FMU_DIR)
    times = {"log": [], "log + live": []}
    clients = []

    def connect(url):
        clients.append(Client(url))
        clients[-1].start()
        time.sleep(0.5)  # let it subscribe before the first step

    with tempfile.TemporaryDirectory(prefix="fuzzyslip_live_") as tmp:
        for _ in range(args.repeats):
            for label, live in (("log", None), ("log + live", 0)):
                result = run_fmi(
                    scenario, Path(tmp) / "run.mcap", DEFAULT_FMU_DIR, read_back=False, live=live, on_live=connect
                )
                times[label].append(result.wall_time)  # from the first step on: the client's wait is not in it
    for client in clients:
        client.join(timeout=10)
    log, live = statistics.median(times["log"]), statistics.median(times["log + live"])
    received = statistics.median(c.messages for c in clients)
    print(
        f"{scenario.name}{' (native twins)' if args.native else ''}: log only {log:.2f} s, log and live view "
        f"with a subscribed client {live:.2f} s (median of {args.repeats}); the client got {received:.0f} "
        f"messages a run"
    )
    print(f"ratio live / log only: {live / log:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
