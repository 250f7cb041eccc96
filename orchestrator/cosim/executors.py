"""Where independent runs go: a local process pool (the default) or a Dask cluster.

Both take a picklable ``function`` and its tasks and yield ``(index, result)`` as the runs
finish, so that a study writes every result as soon as it exists. A task whose worker
process died under it (a signal, a segfault inside an FMU, the out-of-memory killer) gives
a :class:`WorkerLost` naming the cause instead of a result; the pool replaces the worker
and the other tasks go on, so one crashing point cannot stop a study of hundreds. Used as a context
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
import multiprocessing.connection
import os
import re
import signal
import tempfile
from dataclasses import dataclass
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


@dataclass(frozen=True)
class WorkerLost:
    """The result of a task whose worker died while running it; ``cause`` says how
    (``worker died: signal 11 (SIGSEGV)``)."""

    cause: str


def _serve(connection) -> None:
    """A local worker process: run ``(function, task)`` jobs until told to stop (None)."""
    while (job := connection.recv()) is not None:
        function, task = job
        try:
            outcome = (True, function(task))
        except Exception as exc:  # a bug of the task function: re-raised by the caller
            outcome = (False, exc)
        connection.send(outcome)


def death_cause(exitcode: int | None) -> str:
    """``worker died: signal 9 (SIGKILL)`` or ``worker died: exit code 1``, from a process's exit code."""
    if exitcode is not None and exitcode < 0:
        try:
            name = f" ({signal.Signals(-exitcode).name})"
        except ValueError:
            name = ""
        return f"worker died: signal {-exitcode}{name}"
    return f"worker died: exit code {exitcode}"


class _Worker:
    """One spawned worker process and the pipe to it; ``index``: the task it runs, or None."""

    def __init__(self, context):
        self.connection, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(child,), name="fuzzyslip-worker")
        self.process.start()
        child.close()
        self.index: int | None = None

    def stop(self) -> None:
        if self.process.is_alive():
            try:
                self.connection.send(None)
            except OSError:  # it died since: nothing to tell
                pass
            self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.connection.close()


class LocalPool:
    """Up to ``workers`` spawned processes (default: one per core), each running one task at a
    time, so that the task a dying worker took with it is known and reported."""

    def __init__(self, workers: int | None = None):
        if workers is not None and workers < 1:
            raise FuzzyslipError(f"--workers: must be >= 1, got {workers}")
        self.workers = workers or os.cpu_count() or 1
        self.name = f"local pool of {self.workers} process{'es' if self.workers > 1 else ''}"
        self._context = multiprocessing.get_context("spawn")  # fresh interpreters: no FMU state inherited
        self._processes: list[_Worker] = []  # the open pool's workers; none outside a with block

    def __enter__(self):
        self._processes = [_Worker(self._context) for _ in range(self.workers)]
        return self

    def __exit__(self, *exc):
        for worker in self._processes:
            worker.stop()
        self._processes = []
        return False

    @staticmethod
    def stage(paths) -> dict:
        """The workers run on this machine and read the files where they are."""
        return {str(path): str(path) for path in paths}

    def map_unordered(self, function, tasks):
        tasks = list(tasks)
        if not tasks:
            return
        own = not self._processes
        workers = [_Worker(self._context) for _ in range(min(self.workers, len(tasks)))] if own else self._processes
        queue = list(range(len(tasks) - 1, -1, -1))  # popped from the end: the tasks in order
        try:
            while queue or any(w.index is not None for w in workers):
                for position, worker in enumerate(workers):
                    if worker.index is None and queue:
                        if not worker.process.is_alive():  # died between tasks: no task lost
                            worker.stop()
                            workers[position] = worker = _Worker(self._context)
                        worker.index = queue.pop()
                        worker.connection.send((function, tasks[worker.index]))
                busy = [w for w in workers if w.index is not None]
                multiprocessing.connection.wait([w.connection for w in busy] + [w.process.sentinel for w in busy])
                for position, worker in enumerate(workers):
                    if worker.index is None:
                        continue
                    index, outcome = worker.index, None
                    if worker.connection.poll():
                        try:
                            outcome = worker.connection.recv()
                        except (EOFError, OSError):  # the pipe closed: the process is gone
                            pass
                    elif worker.process.is_alive():
                        continue  # still running
                    worker.index = None
                    if outcome is None:
                        worker.process.join()
                        lost = WorkerLost(death_cause(worker.process.exitcode))
                        worker.stop()
                        workers[position] = _Worker(self._context)
                        yield index, lost
                    elif outcome[0]:
                        yield index, outcome[1]
                    else:
                        raise outcome[1]
        finally:
            if own:
                for worker in workers:
                    worker.stop()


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
        self.name = (
            f"Dask LocalCluster of {self.local_workers} workers"
            if self.local_workers is not None
            else f"Dask scheduler {address}"
        )
        self._connection = None

    def _connect(self):
        from distributed import Client, LocalCluster

        cluster = None
        try:
            if self.local_workers is not None:
                cluster = LocalCluster(
                    n_workers=self.local_workers, threads_per_worker=1, processes=True, dashboard_address=None
                )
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
        from distributed.scheduler import KilledWorker

        tasks = list(tasks)
        if not tasks:
            return
        connection = self._connection or self._connect()
        try:
            # pure=False: a task with the same arguments is still a run of its own
            futures = {connection[0].submit(function, task, pure=False): index for index, task in enumerate(tasks)}
            for future in dask_completed(futures):
                try:
                    result = future.result()
                except KilledWorker as exc:  # its workers died under it, as often as Dask retries
                    result = WorkerLost(f"worker died: {exc}".replace("\n", " "))
                yield futures[future], result
        finally:
            if connection is not self._connection:
                self._close(connection)


def executor(workers: int | None = None, dask: str | None = None):
    """The local pool, or the Dask cluster ``dask`` names (``--workers`` and ``--dask`` exclude each other)."""
    if dask is not None:
        if workers is not None:
            raise FuzzyslipError(
                "--workers and --dask exclude each other (a Dask cluster has its own workers: --dask local:N)"
            )
        return DaskCluster(dask)
    return LocalPool(workers)
