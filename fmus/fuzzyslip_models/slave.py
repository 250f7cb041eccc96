"""Write a plant (or any component) as a pythonfmu slave, every variable declared once.

A user's slave script (docs/plants.md, examples/unicycle_plant.py)::

    from fuzzyslip_models.slave import PlantSlave as Fmi2Slave, Signal

    class UnicyclePlant(Fmi2Slave):
        description = "..."
        signals = (Signal("tau_left", "input", "N.m", "left drive torque"), ...)

        def do_step(self, current_time, step_size):
            ...
            return True

``fuzzyslip build-fmu FILE.py`` turns it into an FMU whose modelDescription carries every
unit (with UnitDefinitions), the initial unknowns and a default experiment, with the status
shim in front of pythonfmu's library. The name ``Fmi2Slave`` in the class line matters:
pythonfmu's C loader finds the slave class by the text ``class <Name>(Fmi2Slave):``.
"""

from __future__ import annotations

import copy
import ctypes
import functools
import sys
from dataclasses import dataclass
from typing import ClassVar

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.variables import Real

from .fmi_usage import Lifecycle
from .host_path import forget_resources_path

CAUSALITIES = ("input", "output", "parameter")


@dataclass(frozen=True)
class Signal:
    """One Real variable of a slave.

    Parameters
    ----------
    name : str
        FMI variable name, also the attribute holding its value on the slave.
    causality : {"input", "output", "parameter"}
    unit : str
        Unit symbol ("m", "N.m", "rad/s", "mm", "deg", "1" for dimensionless). Units other
        than our SI names are resolved by ``build-fmu`` with pint; an unknown one is an error
        naming the variable.
    description : str
    start : float
    tunable : bool
        For parameters: may change during the run.
    """

    name: str
    causality: str
    unit: str
    description: str
    start: float = 0.0
    tunable: bool = False

    def __post_init__(self):
        if self.causality not in CAUSALITIES:
            raise ValueError(
                f"signal '{self.name}': causality {self.causality!r} is not one of {', '.join(CAUSALITIES)}"
            )


def _variability(signal: Signal) -> Fmi2Variability:
    if signal.causality == "parameter":
        return Fmi2Variability.tunable if signal.tunable else Fmi2Variability.fixed
    return Fmi2Variability.continuous


class PlantSlave(Fmi2Slave):
    """pythonfmu slave whose Real variables come from ``signals``.

    Subclasses set ``signals`` and implement ``do_step`` (and, when they keep state other than
    their signals, list its attribute names in ``state_attributes`` so that FMU get/set state
    saves it). Values live in attributes named like the signals.
    """

    signals: ClassVar[tuple] = ()
    state_attributes: ClassVar[tuple] = ()
    author = "fuzzyslip user"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=23.0, step_size=0.001)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # pythonfmu 0.7 re-executes the slave script at every fmi2Instantiate and then drops
        # a reference to its globals that it never owned (NTNU-IHB/PythonFMU issue 228):
        # balance it once per execution, as our own slaves do (fmi_slave.pin_module_globals).
        module = sys.modules.get(cls.__module__)
        if module is not None:
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))
        if "do_step" in vars(cls):
            cls.do_step = _checked_step(vars(cls)["do_step"])

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        forget_resources_path(self.resources)
        self.lifecycle = Lifecycle(
            "fmi2",
            [s.name for s in self.signals if s.causality == "input"],
            [s.name for s in self.signals if s.causality == "parameter" and not s.tunable],
        )
        for signal in self.signals:
            setattr(self, signal.name, float(signal.start))
            causality = getattr(Fmi2Causality, signal.causality)
            self.register_variable(
                Real(signal.name, causality=causality, variability=_variability(signal), description=signal.description)
            )

    @classmethod
    def units(cls) -> dict:
        """Variable name -> unit, for ``build-fmu``."""
        return {signal.name: signal.unit for signal in cls.signals}

    def set_real(self, vrs, values):
        for vr, value in zip(vrs, values):
            self.lifecycle.check_set("Real", self.vars[vr].name, value)
        super().set_real(vrs, values)

    def _get_fmu_state(self):
        names = [s.name for s in self.signals] + list(self.state_attributes)
        return {"lifecycle.time": self.lifecycle.time, **{name: copy.deepcopy(getattr(self, name)) for name in names}}

    def _set_fmu_state(self, state):
        state = dict(state)
        self.lifecycle.time = state.pop("lifecycle.time")
        for name, value in state.items():
            setattr(self, name, copy.deepcopy(value))


def _checked_step(do_step):
    """A plant's ``do_step`` behind the usage checks (:mod:`fuzzyslip_models.fmi_usage`): a step
    of size > 0 from where the last one ended. The first step sets the time: a plant's own
    initialization methods may not call ours."""

    @functools.wraps(do_step)
    def checked(self, current_time, step_size):
        if self.lifecycle.time is None:
            self.lifecycle.initialized(current_time)
        self.lifecycle.check_step(current_time, step_size)
        result = do_step(self, current_time, step_size)
        self.lifecycle.stepped(current_time, step_size)
        return result

    return checked
