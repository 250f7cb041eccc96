"""Where independent runs go: a local process pool (the default) or a Dask cluster.

Both take a picklable ``function`` and its tasks and yield ``(index, result)`` as the runs
finish, so that a study writes every result as soon as it exists. Used as a context
manager (``with executor(...) as pool:``), the processes or the cluster live for the whole
block: an optimiser mapping generation after generation pays their start-up once. The local pool spawns
fresh interpreters (no FMU or interpreter state is inherited); a Dask cluster is an
existing scheduler (``tcp://host:8786``) or ``local[:N]``, a ``LocalCluster`` of N worker
processes started for the study and closed after it.

Files the runs read (FMUs) are *staged*: ``pool.stage(paths)`` gives a token per file that
the tasks carry, and :func:`local_copies` turns the tokens into paths in the worker. The
local pool shares this machine's files, so its tokens are the paths; a Dask cluster gets
each file's bytes once per worker (scattered by the client), stored in the worker's temp
folder under the content's SHA-256, so a worker on another machine needs no shared file
system for them.
"""
from __future__ import annotations

import hashlib
import multiprocessing
import os
import re
import tempfile
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from .errors import FuzzyslipError

_LOCAL_CLUSTER = re.compile(r"^local(?::(\d+))?$")
STAGED_FOLDER = "fuzzyslip_staged"


def local_copies(tokens: dict) -> dict:
    """Path as the client named it -> path of the file in this process, from :meth:`stage` tokens.

    A token is the path itself (the local pool) or ``(sha256, name, data)`` (a Dask cluster:
    ``data`` the file's bytes), written once per worker to
    ``<temp>/fuzzyslip_staged/<sha256>/<name>`` (atomically: concurrent runs in one worker
    folder never see half a file).
    """
    paths = {}
    for original, token in tokens.items():
        if isinstance(token, str):
            paths[original] = Path(token)
            continue
        digest, name, data = token
        target = Path(tempfile.gettempdir()) / STAGED_FOLDER / digest / name
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_name(f".{name}.{os.getpid()}.partial")
            partial.write_bytes(data)
            os.replace(partial, target)
        paths[original] = target
    return paths


class LocalPool:
    """Up to ``workers`` spawned processes (default: one per core)."""

    def __init__(self, workers: int | None = None):
        if workers is not None and workers < 1:
            raise FuzzyslipError(f"--workers: must be >= 1, got {workers}")
        self.workers = workers or os.cpu_count() or 1
        self.name = f"local pool of {self.workers} process{'es' if self.workers > 1 else ''}"
        self._pool = None

    def _start(self, workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

    def __enter__(self):
        self._pool = self._start(self.workers)
        return self

    def __exit__(self, *exc):
        self._pool.shutdown()
        self._pool = None
        return False

    @staticmethod
    def stage(paths) -> dict:
        """The workers run on this machine and read the files where they are."""
        return {str(path): str(path) for path in paths}

    def map_unordered(self, function, tasks):
        tasks = list(tasks)
        if not tasks:
            return
        pool = self._pool or self._start(min(self.workers, len(tasks)))
        try:
            futures = {pool.submit(function, task): index for index, task in enumerate(tasks)}
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            if pool is not self._pool:
                pool.shutdown()


class DaskCluster:
    """Runs on a Dask distributed scheduler at ``address``, or on a ``LocalCluster`` of N
    single-threaded worker processes for ``local[:N]`` (N: the cores by default)."""

    def __init__(self, address: str):
        self.address = address
        match = _LOCAL_CLUSTER.match(address)
        self.local_workers = (int(match.group(1)) if match.group(1) else os.cpu_count() or 1) if match else None
        if self.local_workers is not None and self.local_workers < 1:
            raise FuzzyslipError(f"--dask {address}: a local cluster needs at least one worker")
        if match is None and "://" not in address and ":" not in address:
            raise FuzzyslipError(f"--dask {address}: give a scheduler address (tcp://host:8786) or local[:N]")
        self.name = (f"Dask LocalCluster of {self.local_workers} workers" if self.local_workers is not None
                     else f"Dask scheduler {address}")
        self._connection = None

    def _connect(self):
        from distributed import Client, LocalCluster

        cluster = None
        try:
            if self.local_workers is not None:
                cluster = LocalCluster(n_workers=self.local_workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
                return Client(cluster), cluster
            return Client(self.address, timeout="10s"), None
        except OSError as exc:
            if cluster is not None:
                cluster.close()
            raise FuzzyslipError(f"--dask {self.address}: cannot reach the scheduler ({exc})") from None

    @staticmethod
    def _close(connection) -> None:
        client, cluster = connection
        client.close()
        if cluster is not None:
            cluster.close()

    def __enter__(self):
        self._connection = self._connect()
        return self

    def __exit__(self, *exc):
        self._close(self._connection)
        self._connection = None
        return False

    def stage(self, paths) -> dict:
        """Each file's bytes scattered to every worker once (inside ``with``: the tokens hold
        futures of this connection)."""
        if self._connection is None:
            raise RuntimeError("DaskCluster.stage needs the cluster open: use it inside 'with'")
        tokens = {}
        for path in paths:
            try:
                data = Path(path).read_bytes()
            except OSError as exc:
                raise FuzzyslipError(f"{path}: cannot read the file to send to the workers ({exc.strerror})") from None
            digest = hashlib.sha256(data).hexdigest()
            future = self._connection[0].scatter(data, broadcast=True, hash=False)
            tokens[str(path)] = (digest, Path(path).name, future)
        return tokens

    def map_unordered(self, function, tasks):
        from distributed import as_completed as dask_completed

        tasks = list(tasks)
        if not tasks:
            return
        connection = self._connection or self._connect()
        try:
            # pure=False: a task with the same arguments is still a run of its own
            futures = {connection[0].submit(function, task, pure=False): index for index, task in enumerate(tasks)}
            for future in dask_completed(futures):
                yield futures[future], future.result()
        finally:
            if connection is not self._connection:
                self._close(connection)


def executor(workers: int | None = None, dask: str | None = None):
    """The local pool, or the Dask cluster ``dask`` names (``--workers`` and ``--dask`` exclude each other)."""
    if dask is not None:
        if workers is not None:
            raise FuzzyslipError("--workers and --dask exclude each other (a Dask cluster has its own workers: "
                                 "--dask local:N)")
        return DaskCluster(dask)
    return LocalPool(workers)
