"""What writing a paper log costs in the Foxglove SDK alone, and whether it holds the interpreter lock.

Runs the native paper case once with full logging, reads its messages back, and writes them
again through the SDK's MCAP writer the way our logger does (one ``log`` call per message, in
the file's order) under each chunk compression, timing the calls: the floor under any logged
run of ours. Then runs a Python counting loop on one thread for a second, alone and beside a
thread that logs messages without pause: if ``log`` released the interpreter lock, the counter
would keep (on two cores) its solo rate (docs/performance.md, "Peers"):

    .venv/bin/python benchmarks/log_writer_cost.py [--json]
"""

import argparse
import json
import sys
import tempfile
import threading
import time
from pathlib import Path

import foxglove
from foxglove.mcap import MCAPWriteOptions
from mcap.reader import make_reader

from fuzzyslip.cosim.mcap_log import CHUNK_SIZE, COMPRESSIONS
from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.fmu_dirs import DEFAULT_FMU_DIR
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario


def writer(path: Path, compression: str, threads: int = 0):
    context = foxglove.Context()
    options = MCAPWriteOptions(
        compression=COMPRESSIONS[compression], chunk_size=CHUNK_SIZE, compression_threads=threads
    )
    return context, foxglove.open_mcap(path, allow_overwrite=True, context=context, writer_options=options)


def channel(context, topic: str):
    schema = foxglove.Schema(name="bench", encoding="protobuf", data=b"")
    return foxglove.Channel(topic, message_encoding="protobuf", context=context, schema=schema).base


def write_time(messages, folder: Path, compression: str, threads: int = 0) -> tuple[float, int]:
    """Seconds spent in the SDK's ``log`` calls (and closing) for ``messages``, and the file's size
    (``threads``: the SDK's zstd worker threads; 0, as our logger, compresses in the calls)."""
    path = folder / f"{compression}.mcap"
    context, mcap = writer(path, compression, threads)
    channels = {topic: channel(context, topic) for topic in {topic for topic, _, _ in messages}}
    calls = [(channels[topic].log, data, stamp) for topic, data, stamp in messages]
    start = time.perf_counter()
    for log, data, stamp in calls:
        log(data, stamp, None)
    mcap.close()
    return time.perf_counter() - start, path.stat().st_size


def counting_rate(folder: Path, beside_a_logger: bool, seconds: float = 1.0) -> int:
    """How far a Python loop counts in ``seconds``, alone or beside a thread that logs."""
    context, mcap = writer(folder / "lock.mcap", "zstd")
    log = channel(context, "/lock").log
    payload = bytes(range(160))
    stop = threading.Event()
    counted = []

    def count():
        n = 0
        while not stop.is_set():
            n += 1
        counted.append(n)

    def keep_logging():
        k = 0
        while not stop.is_set():
            log(payload, k, None)
            k += 1

    threads = [threading.Thread(target=count)] + ([threading.Thread(target=keep_logging)] if beside_a_logger else [])
    for thread in threads:
        thread.start()
    time.sleep(seconds)
    stop.set()
    for thread in threads:
        thread.join()
    mcap.close()
    return counted[0]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    build_fmus(DEFAULT_FMU_DIR)
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_writer_") as tmp:
        folder = Path(tmp)
        native = load_scenario(Path("paper_case1")).with_models(TWIN_OF)
        log = run_fmi(native, folder / "paper.mcap", read_back=False).log_path
        with open(log, "rb") as stream:
            messages = [(c.topic, m.data, m.log_time) for _, c, m in make_reader(stream).iter_messages()]
        costs = {compression: write_time(messages, folder, compression) for compression in COMPRESSIONS}
        costs["zstd, 1 worker thread"] = write_time(messages, folder, "zstd", threads=1)
        alone, beside = counting_rate(folder, False), counting_rate(folder, True)
    result = {
        "messages": len(messages),
        "write_s": {c: seconds for c, (seconds, _) in costs.items()},
        "us_per_message": {c: seconds / len(messages) * 1e6 for c, (seconds, _) in costs.items()},
        "log_bytes": {c: size for c, (_, size) in costs.items()},
        "counting_beside_a_logger_vs_alone": beside / alone,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    for compression, (seconds, size) in costs.items():
        per_message = seconds / len(messages) * 1e6
        print(f"{compression:21s} {seconds:.3f} s, {per_message:.2f} us a message, {size / 1e6:.2f} MB")
    print(f"({len(messages)} messages)")
    print(f"a Python loop beside a logging thread counts {beside / alone:.2f} of its rate alone")
    return 0


if __name__ == "__main__":
    sys.exit(main())
