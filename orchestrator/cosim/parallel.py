"""Independent runs on a local process pool (fresh interpreters, one per core by default)."""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FuturesTimeout

HEARTBEAT_INTERVAL_S = 5.0


def map_in_processes(
    function, tasks: list, workers: int | None = None, heartbeat=None, interval: float = HEARTBEAT_INTERVAL_S
):
    """``function(task)`` for every task, in order, on up to ``workers`` processes.

    Processes are spawned, not forked: no FMU or interpreter state is inherited. Yields
    the results in task order as they become available; while waiting, ``heartbeat(done,
    total)`` is called every ``interval`` seconds.
    """
    workers = min(len(tasks), workers or os.cpu_count() or 1) or 1
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        futures = [pool.submit(function, task) for task in tasks]
        for future in futures:
            while True:
                try:
                    result = future.result(timeout=interval if heartbeat else None)
                    break
                except FuturesTimeout:
                    heartbeat(sum(f.done() for f in futures), len(futures))
            yield result
