"""The FMI usage checks of our Python slaves (FMI 2.0, 3.0 and :class:`~.slave.PlantSlave`).

pythonfmu 0.7 and pythonfmu3 0.3 keep no FMI state machine of their own: a step before
initialization, a step that does not start where the last one ended, a step of size zero or
below, a non-finite input or a fixed parameter set after initialization would reach the math
core as they come. The slaves check them here and raise :class:`UsageError`, whose text names
the FMI function; pythonfmu answers every exception with fatal, which the status shim of our
FMI 2.0 FMUs turns into fmi2Error (docs/fmus.md, "Misuse").
"""

from __future__ import annotations

import math

from .component import INPUT, PARAMETER


class UsageError(Exception):
    """A call the FMI standard does not allow at this point (the message names the function)."""


class Lifecycle:
    """Where an instance is in the FMI state machine, for the checks that depend on it.

    ``fmi`` is the function prefix (``"fmi2"`` or ``"fmi3"``); ``inputs`` and ``fixed`` name
    the instance's input variables and its fixed (not tunable) parameters. ``time`` is the
    instance's own time, the start of its next step, or None until initialization is over.
    """

    def __init__(self, fmi: str, inputs, fixed):
        self.fmi, self.inputs, self.fixed = fmi, frozenset(inputs), frozenset(fixed)
        self.time: float | None = None
        self.terminated = False

    def initialized(self, start_time: float) -> None:
        """``ExitInitializationMode``: steps may start, from ``start_time``."""
        self.time = start_time

    def terminate(self) -> None:
        """``Terminate``: no more steps."""
        self.terminated = True

    def check_step(self, t: float, h: float) -> None:
        """A step from ``t`` by ``h`` is allowed: after initialization, ``h > 0``, ``t`` the
        instance's time (to a relative 1e-12)."""
        function = f"{self.fmi}DoStep"
        if self.terminated:
            raise UsageError(f"{function} is not allowed after {self.fmi}Terminate")
        if self.time is None:
            raise UsageError(f"{function} is not allowed before {self.fmi}ExitInitializationMode")
        if not (h > 0.0 and math.isfinite(h)):
            raise UsageError(f"{function}: communicationStepSize = {h!r} must be a finite number > 0")
        if not abs(t - self.time) <= 1e-12 * max(abs(t), abs(self.time)):
            raise UsageError(
                f"{function}: currentCommunicationPoint = {t!r} is not the instance's time "
                f"{self.time!r} (a step must start where the last one ended, or where a "
                f"restored FMU state was taken)"
            )

    def stepped(self, t: float, h: float) -> None:
        self.time = t + h

    def check_set(self, type_name: str, name: str, value) -> None:
        """Setting ``name`` (an FMI ``type_name`` variable: Real, Float64 ...) to ``value`` is
        allowed: a finite number for an input, a fixed parameter only before initialization ends."""
        function = f"{self.fmi}Set{type_name}"
        if name in self.inputs and isinstance(value, float) and not math.isfinite(value):
            raise UsageError(
                f"{function}: input '{name}' = {value!r} at t = {self.time!r}: inputs must be finite numbers"
            )
        if name in self.fixed and self.time is not None:
            raise UsageError(
                f"{function}: parameter '{name}' is fixed: it can be set only before {self.fmi}ExitInitializationMode"
            )


def component_lifecycle(fmi: str, variables) -> Lifecycle:
    """The usage checks of a slave around a math-core component with ``variables``."""
    return Lifecycle(
        fmi,
        [v.name for v in variables if v.causality == INPUT],
        [v.name for v in variables if v.causality == PARAMETER and not v.tunable],
    )


def checked_setter(core, lifecycle: Lifecycle, type_name: str, name: str, cast):
    """The setter of a component's variable ``name``: the value cast, checked
    (:meth:`Lifecycle.check_set`) and set through ``core.set`` (parameter change tracking)."""

    def setter(value):
        value = cast(value)
        lifecycle.check_set(type_name, name, value)
        core.set(name, value)

    return setter
