"""Manipulators: scenario events that write inputs or tunable parameters during a run."""

from __future__ import annotations

import math
from collections.abc import Callable

from .scenario import Event

# Events fire at the first communication point not before their time; the tolerance
# absorbs the rounding of ``start + k * h`` (a 12 s event on a 1 ms grid fires at k = 12000).
_TIME_TOLERANCE = 1e-9


class EventManipulator:
    """Turns the scenario events into writes ``(instance, variable, value)`` per communication point.

    Parameters
    ----------
    events : sequence of Event
    read : callable ``(instance, variable) -> float``
        Reads the current value (the base of ``bias`` and ``ramp``, which write floating-point
        variables; ``set`` writes any scalar type).
    """

    def __init__(self, events, read: Callable[[str, str], float]):
        self._pending = sorted(events, key=lambda e: e.time)
        self._ramps: list[tuple[Event, float]] = []
        self._read = read
        self._update_next_time()

    def _update_next_time(self) -> None:
        # before next_time, writes_at has nothing to write: the master skips the call
        if self._ramps:
            self.next_time = -math.inf
        else:
            self.next_time = self._pending[0].time - _TIME_TOLERANCE if self._pending else math.inf

    def writes_at(self, t: float) -> list[tuple[str, str, float]]:
        """The writes to apply at communication point ``t`` before the step from ``t``."""
        writes = []
        while self._pending and self._pending[0].time <= t + _TIME_TOLERANCE:
            event = self._pending.pop(0)
            if event.action == "set":  # of any type: no base value read
                writes.append((event.instance, event.variable, event.value))
                continue
            base = float(self._read(event.instance, event.variable))
            if event.action == "bias":  # bias and ramp events are of floats (check_event_target)
                writes.append((event.instance, event.variable, base + float(event.value)))
            else:
                self._ramps.append((event, base))
        still_running = []
        for event, base in self._ramps:
            fraction = min(1.0, (t - event.time) / event.duration)
            writes.append((event.instance, event.variable, base + fraction * (float(event.value) - base)))
            if fraction < 1.0:
                still_running.append((event, base))
        self._ramps = still_running
        self._update_next_time()
        return writes
