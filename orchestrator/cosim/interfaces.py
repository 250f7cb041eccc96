"""The engine's written interfaces for what plugs into a run: observers (read-only) and
manipulators (write), after libcosim's ``observer.hpp`` and ``manipulator.hpp``.

The master algorithm's interface is :class:`fuzzyslip.cosim.algorithm.Algorithm` (an abstract
base class: the algorithms share its code). These two are protocols: anything with the methods
plugs in, and :func:`isinstance` checks it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable


@runtime_checkable
class Observer(Protocol):
    """Reads the run, never changes it (the MCAP logger, the live view).

    Call order: created before the first FMU call; :meth:`observe` for every logged instance
    at ``t0`` (after initialization), then after each step at the points its logging period
    selects; :meth:`flush` now and then (at least every 0.5 s of wall time) and after the first
    point; :meth:`close` exactly once, however the run ended, with how it ended.
    """

    def observe(self, t: float, name: str, values: Sequence[float], typed: Sequence | None = None) -> None:
        """Instance ``name``'s observed outputs at simulated time ``t``, in the layout's order: its
        Float64 scalars ``values`` and, for an instance that logs others (other types, arrays),
        their values ``typed`` (arrays flat, row-major; None when it logs none)."""

    def observe_block(self, block) -> None:
        """Many points at once (the compiled loop's blocks, on a thread of their own for systems
        of C FMUs, else on the stepping thread between blocks), equal to
        :meth:`observe` of each in turn: ``block`` is a list, in the instances' logging order, of
        ``(name, points, times, rows)``: the instance, its logged points ``k`` (a range), their
        simulated times and an ``(n, m)`` array of its Float64 outputs, a row per point."""

    def flush(self) -> None:
        """Make what was observed so far durable (a crash after it loses nothing before)."""

    def close(self, status: str, message: str = "", steps: int = 0, details: dict | None = None) -> None:
        """The run ended: ``status`` is ``"completed"``, ``"stopped"``, ``"interrupted"`` or
        ``"failed"``, ``message`` why, ``steps`` how many steps were done, ``details`` what else
        the run reports (a paced run: its overruns)."""


@runtime_checkable
class Manipulator(Protocol):
    """Writes inputs and tunable parameters during a run (the scenario events).

    Call order: at every communication point ``t`` before the step from ``t``, the master calls
    :meth:`writes_at` if ``t >= next_time`` and applies the writes in their order.
    """

    next_time: float  # before this simulated time, writes_at has nothing to write

    def writes_at(self, t: float) -> list[tuple[str, str, float]]:
        """The writes ``(instance, variable, value)`` to apply at communication point ``t``."""
