"""How a run hands its points to its observers (the MCAP log, the live view): to each in turn,
point by point or a block at a time, on the stepping thread or on a thread of their own."""

from __future__ import annotations

import queue
import threading
import time as wallclock

# The log is flushed to disk at least this often (wall time), so a crash loses at most
# this much of the run (docs/reliability.md).
FLUSH_INTERVAL_S = 0.5


class Observers:
    """The run's observers (file log, live view) called as one; each is closed even if another fails."""

    def __init__(self, observers):
        self.observers = list(observers)

    def observe(self, t, name, values, typed=None) -> None:
        for observer in self.observers:
            observer.observe(t, name, values, typed)

    def observe_block(self, block) -> None:
        for observer in self.observers:
            observer.observe_block(block)

    def flush(self) -> None:
        for observer in self.observers:
            observer.flush()

    def close(self, status, message="", steps=0, details=None) -> None:
        errors = []
        for observer in self.observers:
            try:
                observer.close(status, message, steps, details)
            except Exception as exc:  # closing the others first; the first failure is then raised
                errors.append(exc)
        if errors:
            raise errors[0]


class BlockObserver:
    """Gives the compiled loop's blocks to the observers on the stepping thread, between blocks,
    flushing them at least every FLUSH_INTERVAL_S: for systems with an FMU that runs Python in
    this interpreter (:func:`~fuzzyslip.cosim.fmu_info.runs_python`), whose every FMI call
    takes the interpreter lock that an observer thread would hold while the log is written
    (docs/orchestrator.md, "The hot loop"). The same interface as :class:`ObserverThread`."""

    def __init__(self, observers):
        self.observers = observers
        self._last_flush = wallclock.perf_counter()

    def submit(self, block) -> None:
        self.observers.observe_block(block)
        now = wallclock.perf_counter()
        if now - self._last_flush >= FLUSH_INTERVAL_S:
            self.observers.flush()
            self._last_flush = now

    def finish(self) -> None:
        pass


class ObserverThread(threading.Thread):
    """Gives the compiled loop's blocks to the observers on a thread of their own, so that the log
    is encoded and written while the next block steps (the C loop runs without the interpreter
    lock); flushes them at least every FLUSH_INTERVAL_S. At most two blocks wait: a log slower
    than the run holds the run back. A failure of an observer is raised to the run at the next
    :meth:`submit` or at :meth:`finish`."""

    def __init__(self, observers):
        super().__init__(daemon=True, name="fuzzyslip-observers")
        self._observe = BlockObserver(observers).submit  # on this thread: observe, flush when due
        self._blocks: queue.Queue = queue.Queue(maxsize=2)
        self._failure: BaseException | None = None

    def run(self) -> None:
        while (block := self._blocks.get()) is not None:
            if self._failure is not None:
                continue  # after a failure the rest is dropped; the run raises it
            try:
                self._observe(block)
            except BaseException as exc:  # raised again on the run's thread
                self._failure = exc

    def _raise_failure(self) -> None:
        if self._failure is not None:
            raise self._failure

    def submit(self, block) -> None:
        self._raise_failure()
        self._blocks.put(block)

    def finish(self) -> None:
        """Wait until every block submitted is observed; raise an observer's failure."""
        self._blocks.put(None)
        self.join()
        self._raise_failure()
