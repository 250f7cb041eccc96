"""Real-time pacing: a run's simulated time held to the wall clock (``run --realtime FACTOR``)."""

from __future__ import annotations

import time as wallclock

# A step "falls behind" when the wall clock has passed its point on the schedule by more than
# this, or by more than the step's own share of wall time if that is longer. Measured on the
# native paper case (docs/orchestrator.md, "Real time"): the MCAP writer stalls the loop by
# 2-4 ms now and then (a chunk compressed), which the following steps catch up; a lag above
# 5 ms is one a 100 Hz consumer of the live view would see.
_LAG_TOLERANCE_S = 0.005


class RealTimePacer:
    """Holds communication point ``k`` (simulated ``t0 + k h``) back until the wall clock reaches
    ``start + k h / factor``; counts the points it reached late (overruns) and the worst lag, and
    keeps when it released the first and the last point it paced.

    Parameters
    ----------
    factor : float
        Simulated seconds per wall second (1: real time, 2: twice as fast).
    step : float
        The run's communication step h [s].
    clock, sleep : callable
        The wall clock (seconds) and how to wait (seconds); ``time.perf_counter`` and
        ``time.sleep``, injectable so the pacing can be tested without the machine's timing.
    """

    def __init__(self, factor: float, step: float, clock=wallclock.perf_counter, sleep=wallclock.sleep):
        self.factor = factor
        self._step = step
        self._wall_step = step / factor
        self._tolerance = max(_LAG_TOLERANCE_S, self._wall_step)
        self._clock, self._sleep = clock, sleep
        self.overruns = 0
        self.worst_lag = 0.0
        self._start = 0.0
        self._first: tuple[int, float] | None = None  # (point, wall time it was released)
        self._last: tuple[int, float] | None = None

    def start(self) -> None:
        """The wall time of communication point 0: now."""
        self._start = self._clock()

    def wait(self, k: int, now: float) -> None:
        """Communication point ``k`` was reached at wall time ``now``: sleep until its time, or
        record how late it is."""
        lag = now - (self._start + k * self._wall_step)
        if lag < 0.0:
            self._sleep(-lag)
            released = self._clock()
        else:
            released = now
            self.worst_lag = max(self.worst_lag, lag)
            if lag > self._tolerance:
                self.overruns += 1
        if self._first is None:
            self._first = (k, released)
        self._last = (k, released)

    def achieved_factor(self) -> float | None:
        """Simulated over wall time between the first and the last point paced (None before two)."""
        if self._first is None or self._last is None or self._last[1] <= self._first[1]:
            return None
        return (self._last[0] - self._first[0]) * self._step / (self._last[1] - self._first[1])

    def record(self) -> dict:
        """What the run's summary and the log's ``fuzzyslip.result`` record say of the pacing."""
        return {
            "realtime_factor": self.factor,
            "overruns": self.overruns,
            "worst_lag_s": self.worst_lag,
            "achieved_factor": self.achieved_factor(),
        }
