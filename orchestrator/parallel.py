"""Independent runs on a local process pool (fresh interpreters, one per core by default)."""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor


def map_in_processes(function, tasks: list, workers: int | None = None):
    """``function(task)`` for every task, in order, on up to ``workers`` processes.

    Processes are spawned, not forked: no FMU or interpreter state is inherited. Yields
    the results in task order as they become available.
    """
    workers = min(len(tasks), workers or os.cpu_count() or 1) or 1
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        yield from pool.map(function, tasks)
