"""What stops a run from outside its FMUs' calls: the step watchdog (a communication step that
takes longer than ``[run].step_timeout`` of wall time) and the interrupt guard (Ctrl-C and
SIGTERM turned into a stop request checked between steps)."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time as wallclock
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .compiled import CompiledLoop


class StepWatchdog(threading.Thread):
    """Ends the process if one communication step takes longer than ``timeout`` seconds.

    The master only writes the index (``step``) and time of the step it starts; the
    watchdog's thread notices when the index stops changing. A hung FMU call cannot be
    interrupted from Python, so on expiry the watchdog finishes the log (the main thread is
    blocked inside the FMU, not in the logger), removes the extraction folder, prints the
    error and exits with status 3. It fires between ``timeout`` and ``1.5 timeout`` after
    the step began (it looks every ``timeout / 4``, at most every 50 ms).
    """

    EXIT_CODE = 3

    def __init__(self, timeout: float, on_expiry):
        super().__init__(daemon=True, name="fuzzyslip-step-watchdog")
        self.timeout, self.on_expiry = timeout, on_expiry
        self.current = ""
        self.time = 0.0
        self.step: int | None = None  # the step in progress; None before the first
        # what says where the run is: this watchdog's own fields (the Python loop writes them)
        # or the compiled loop's progress, which its C code writes
        self.source: StepWatchdog | CompiledLoop = self
        self._stop_event = threading.Event()

    def stop(self) -> None:
        self._stop_event.set()

    def run(self) -> None:
        seen, since = None, 0.0
        while not self._stop_event.wait(min(0.05, self.timeout / 4)):
            source = self.source
            step, now = source.step, wallclock.monotonic()
            if step is None:
                continue
            if step != seen:
                seen, since = step, now
            elif now - since > self.timeout:
                message = (
                    f"instance '{source.current}' did not finish the step from t = {source.time:g} within "
                    f"the step timeout of {self.timeout:g} s (scenario [run].step_timeout)"
                )
                self.on_expiry(message)
                print(f"error: {message}", file=sys.stderr, flush=True)
                os._exit(self.EXIT_CODE)


class InterruptGuard:
    """Turns SIGINT/SIGTERM during a run into a stop request checked between steps.

    A signal delivered while an FMU's Python code runs would otherwise raise inside the
    FMU (pythonfmu then reports fmi2Fatal); the master stops at the next communication
    point instead, finishes the log and raises KeyboardInterrupt. Active only in the main
    thread (where Python delivers signals).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested = False
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._request)
        return self

    def _request(self, signum, frame):
        self.requested = True

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False
