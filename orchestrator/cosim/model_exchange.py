"""Model Exchange instances (FMI 2.0 and 3.0): an FMU that leaves the solver to the host, integrated by the engine
over each communication step with SUNDIALS CVODE as fmpy bundles it (``fmpy.sundials``).

The standard's lifecycle (FMI 2.0 section 3.2.3): after ``fmi2ExitInitializationMode`` the event
iteration (``fmi2NewDiscreteStates`` until no new discrete states are needed), then
continuous-time mode. In a communication step from t to t + h the solver integrates, stopping
at the FMU's next time event (hit exactly) and at state events (the zero crossings of the event
indicators, located by CVODE's root finding); at each event the FMU goes through event mode and
the event iteration again, and the solver restarts from the event. ``terminateSimulation``
(from the event iteration or ``fmi2CompletedIntegratorStep``) ends the run at t, the last
point the whole system completed (:class:`~fuzzyslip.cosim.errors.RunStopped`).

Inputs hold over the step, as for co-simulation: the master sets them at t, so a communication
point is a discontinuity of the inputs; an instance with inputs (or whose values an event
set) restarts the solver at every step, one without integrates on across the points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import FuzzyslipError, RunStopped

SOLVERS = ("cvode",)
# fmpy's simulate_fmu defaults for Model Exchange, so that a run compares with it
DEFAULT_RTOL = 1e-5
MAX_STEP_FRACTION = 1.0 / 50.0  # of the run, as fmpy's simulate_fmu
_TIME_EPS = 1e-12  # relative: how close to a point counts as at it


@dataclass(frozen=True)
class ModelExchangeOptions:
    """``[instances.X]`` keys of a Model Exchange instance.

    ``solver``: ``"cvode"``; ``rtol``: CVODE's relative tolerance (default 1e-5, fmpy's);
    ``atol``: its absolute tolerance (default ``rtol`` times each state's nominal value,
    fmpy's); ``max_step``: the largest internal step [s] (default a 50th of the run, fmpy's);
    ``log_states``: also log the continuous states that are not outputs.
    """

    solver: str = "cvode"
    rtol: float | None = None
    atol: float | None = None
    max_step: float | None = None
    log_states: bool = False


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= _TIME_EPS * max(1.0, abs(a), abs(b))


class _NoInput:
    """fmpy's solver asks its input object to apply the input at each root-function call: our
    inputs are set by the master and held, so there is nothing to apply."""

    def apply(self, time, continuous=True, discrete=True, after_event=False):
        return None


def _cvode_solver():
    """fmpy's CVODE wrapper with the absolute tolerance ours may set, and failures of the FMU
    inside the right-hand side reported instead of lost in a ctypes callback."""
    from ctypes import c_int

    from fmpy.sundials import NV_DATA_S, CVodeSolver, CVodeSVtolerances, SUNContext, SUNContext_PushErrHandler
    from fmpy.sundials.sundials_context import sundials_core

    class Solver(CVodeSolver):
        def __init__(self, atol, **kwargs):
            self.atol, self.failure = atol, None
            super().__init__(**kwargs)
            # SUNDIALS' default handler prints every error to stderr: ours becomes the one line
            # of our error instead (fmpy's handler, which keeps the message, stays)
            clear_handlers = sundials_core.SUNContext_ClearErrHandlers
            clear_handlers.argtypes, clear_handlers.restype = [SUNContext], c_int
            clear_handlers(self.sunctx)
            SUNContext_PushErrHandler(self.sunctx, self.ehfun_, None)
            self._apply_atol()

        def _apply_atol(self):
            if self.atol is not None:
                self.npabstol[:] = self.atol
                CVodeSVtolerances(self.cvode_mem, self.reltol, self.abstol)

        def reset(self, time):
            super().reset(time)
            self._apply_atol()

        def f(self, t, y, ydot, user_data):
            try:
                super().f(t, y, ydot, user_data)
            except Exception as exc:  # an FMU error in a ctypes callback would only be printed
                self.failure = f"{type(exc).__name__}: {exc}"
                return -1
            derivatives = np.ctypeslib.as_array(NV_DATA_S(ydot), (self.nx,))
            if not np.all(np.isfinite(derivatives)):
                self.failure = f"the derivatives are not finite at t = {t:g} ({derivatives.tolist()})"
                return -1
            return 0

        def g(self, t, y, gout, user_data):
            try:
                return super().g(t, y, gout, user_data)
            except Exception as exc:
                self.failure = f"{type(exc).__name__}: {exc}"
                return -1

    return Solver


class ModelExchangeStepper:
    """Steps one Model Exchange instance (fmpy's ``FMU2Model`` or ``FMU3Model``) like a co-simulation one.

    Parameters
    ----------
    instance : FmuInstance
        The instance (its ``slave`` is the FMU2Model), for messages and calls.
    options : ModelExchangeOptions
    start_time, stop_time : float
        The run, for the default largest internal step.
    restart_every_step : bool
        Restart the solver at every communication point (an instance with inputs).
    """

    def __init__(
        self, instance, options: ModelExchangeOptions, start_time: float, stop_time: float, restart_every_step: bool
    ):
        self.instance, self.options = instance, options
        self.fmu = instance.slave
        md = instance.model_description
        self.nx, self.nz = md.numberOfContinuousStates, md.numberOfEventIndicators
        self.needs_completed_step = bool(md.modelExchange.needsCompletedIntegratorStep)
        self.restart_every_step = restart_every_step
        self.max_step = options.max_step or (stop_time - start_time) * MAX_STEP_FRACTION
        self.rtol = options.rtol or DEFAULT_RTOL
        # the event iteration's call: FMI 2.0 fmi2NewDiscreteStates, FMI 3.0 fmi3UpdateDiscreteStates
        self.update_discrete_states = "updateDiscreteStates" if instance.fmi3 else "newDiscreteStates"
        self.next_event: float | None = None
        self.restart = False  # a value was set since the last step: restart the solver
        self.step_start = start_time
        self.solver: Any = None  # fmpy's CVodeSolver (untyped), made by start()

    def start(self, t0: float) -> None:
        """After exitInitializationMode: the event iteration, continuous-time mode, the solver."""
        self._event_iteration(t0, "initialization")
        self.instance.call("enterContinuousTimeMode", time=t0)
        self.solver = _cvode_solver()(
            self.options.atol,
            nx=self.nx,
            nz=self.nz,
            get_x=self.fmu.getContinuousStates,
            set_x=self.fmu.setContinuousStates,
            get_dx=self.fmu.getContinuousStateDerivatives if self.instance.fmi3 else self.fmu.getDerivatives,
            get_z=self.fmu.getEventIndicators,
            get_nominals=self.fmu.getNominalsOfContinuousStates,
            set_time=self.fmu.setTime,
            input=_NoInput(),
            startTime=t0,
            maxStep=self.max_step,
            relativeTolerance=self.rtol,
        )

    def _event_iteration(self, t: float, where: str) -> None:
        needed, terminate = True, False
        while needed and not terminate:
            needed, terminate, _, _, defined, next_time = self.instance.call(self.update_discrete_states, time=t)
        self.next_event = next_time if defined else None
        if terminate:
            raise self._stopped(t, self.step_start, f"asked to end the simulation in the event iteration of {where}")

    def _stopped(self, asked_at: float, ends_at: float, what: str) -> RunStopped:
        inst = self.instance
        return RunStopped(
            f"instance '{inst.name}' ({inst.path.name}): the FMU {what} (t = {asked_at:g}); the run ends at "
            f"t = {ends_at:g}, the last completed point",
            ends_at,
        )

    def step(self, t: float, h: float) -> None:
        """Integrate from the communication point ``t`` to ``t + h``, through every event in between."""
        target = t + h
        self.step_start = t
        if self.restart_every_step or self.restart:
            self.solver.reset(t)
            self.restart = False
        time = t
        while not _close(time, target) and time < target:
            stop = target
            if self.next_event is not None and self.next_event < stop and not _close(self.next_event, stop):
                stop = self.next_event
            try:
                state_event, _, time = self.solver.step(time, stop)
            except RuntimeError as exc:
                cause = self.solver.failure or str(exc)
                raise FuzzyslipError(
                    f"instance '{self.instance.name}' ({self.instance.path.name}): the CVODE solver failed in the step "
                    f"from t = {t:g} (reached t = {time:g}): {cause}",
                    category="fmu",
                ) from None
            if _close(time, stop):
                time = stop  # the solver lands on its stop up to rounding: the point itself
            self.instance.call("setTime", time, time=time)
            step_event = False
            if self.needs_completed_step:
                step_event, terminate = self.instance.call("completedIntegratorStep", time=time)
                if terminate:
                    raise self._stopped(time, t, "asked to end the simulation after an integrator step")
            time_event = self.next_event is not None and _close(time, self.next_event)
            if state_event or time_event or step_event:
                self.instance.call("enterEventMode", time=time)
                self._event_iteration(time, f"the event at t = {time:.17g}")
                self.instance.call("enterContinuousTimeMode", time=time)
                self.solver.reset(time)
        if not math.isfinite(time):
            raise FuzzyslipError(f"instance '{self.instance.name}': the solver's time is {time}", category="fmu")
