"""pythonfmu glue: one generic slave that exposes a component's variables and delegates.

Each FMU's slave script is four lines (``fmus/fuzzyslip_models/slaves/``): it names the
component and subclasses :class:`ComponentSlave`. No physics or control happens here.
Only this module imports pythonfmu; the rest of the math core does not need it.
"""

from __future__ import annotations

import ctypes
import math
from typing import ClassVar

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.variables import Boolean, Integer, Real, String

from .component import INPUT, OUTPUT, PARAMETER
from .components import COMPONENTS
from .fmi_usage import checked_setter, component_lifecycle
from .host_path import forget_resources_path

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_CASTS = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
_CAUSALITY = {PARAMETER: Fmi2Causality.parameter, INPUT: Fmi2Causality.input, OUTPUT: Fmi2Causality.output}

# The paper run: 23 s at the 1 ms communication step.
PAPER_EXPERIMENT = DefaultExperiment(start_time=0.0, stop_time=23.0, step_size=0.001)


def pin_module_globals(namespace: dict) -> None:
    """Work around pythonfmu 0.7 releasing a reference it does not own.

    Its C loader re-executes the slave script at every fmi2Instantiate and then calls
    ``Py_DECREF`` on the module's globals dict, a borrowed reference (NTNU-IHB/PythonFMU
    issue 228): a second instance in one process then finds a freed dict, and interpreter
    shutdown crashes. The slave script calls this at module level, so every execution adds
    one reference that nobody releases, balancing the stray decrement. (The execution at
    import has no matching decrement: the dict outlives the interpreter, a harmless leak.)
    """
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(namespace))


def _variability(variable) -> Fmi2Variability:
    if variable.causality == PARAMETER:
        return Fmi2Variability.tunable if variable.tunable else Fmi2Variability.fixed
    if variable.type_name == "Real":
        return Fmi2Variability.continuous
    return Fmi2Variability.discrete


def _fmi_variable(core, lifecycle, variable):
    return _TYPES[variable.type_name](
        variable.name,
        causality=_CAUSALITY[variable.causality],
        variability=_variability(variable),
        description=variable.description,
        getter=lambda name=variable.name: getattr(core, name),
        setter=None
        if variable.causality == OUTPUT
        else checked_setter(core, lifecycle, variable.type_name, variable.name, _CASTS[variable.type_name]),
    )


class ComponentSlave(Fmi2Slave):
    """Generic FMI 2.0 co-simulation slave around one :mod:`fuzzyslip_models` component.

    Subclasses set ``component`` to a key of :data:`fuzzyslip_models.components.COMPONENTS`.
    Invalid parameters make ``enter_initialization_mode`` raise, and so does a call the
    standard does not allow (:mod:`fuzzyslip_models.fmi_usage`); pythonfmu 0.7 logs the
    message (naming the parameter or the function) and returns fmi2Fatal for every Python
    exception, which the status shim turns into fmi2Error (docs/fmus.md).
    """

    component: ClassVar[str]
    author = "fuzzyslip"
    license = "MIT"
    default_experiment = PAPER_EXPERIMENT

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        forget_resources_path(self.resources)
        core_class = COMPONENTS[self.component]
        self.description = (core_class.__doc__ or self.component).strip().splitlines()[0]
        self.core = core = core_class()
        self.start_time = 0.0
        self.lifecycle = lifecycle = component_lifecycle("fmi2", core.variables)
        for variable in core.variables:
            self.register_variable(_fmi_variable(core, lifecycle, variable), nested=False)
        # value reference -> attribute name of the Real variables, for the fast accessors
        self._real_names = {vr: v.name for vr, v in self.vars.items() if isinstance(v, Real)}
        self._real_inputs = {
            vr: v.name for vr, v in self.vars.items() if isinstance(v, Real) and v.causality == Fmi2Causality.input
        }

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self.start_time = start_time

    # Errors propagate as Python exceptions: pythonfmu logs their text through the FMI
    # logger. (Queuing a log message first would make it lose the exception text.)
    def enter_initialization_mode(self):
        self.core.enter_initialization(self.start_time)

    def exit_initialization_mode(self):
        self.core.exit_initialization()
        self.lifecycle.initialized(self.start_time)

    def terminate(self):
        self.lifecycle.terminate()

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.lifecycle.check_step(current_time, step_size)
        self.core.do_step(current_time, step_size)
        self.lifecycle.stepped(current_time, step_size)
        return True

    # pythonfmu calls one getter closure per value; these do the same lookups in one pass
    # (they run several times per communication step).
    def get_real(self, vrs):
        core, names = self.core, self._real_names
        try:
            return [float(getattr(core, names[vr])) for vr in vrs]
        except KeyError:
            return super().get_real(vrs)  # raises pythonfmu's TypeError for a non-Real reference

    def set_real(self, vrs, values):
        inputs = self._real_inputs
        if all(vr in inputs for vr in vrs):
            core, check = self.core, self.lifecycle.check_set
            for vr, value in zip(vrs, values):
                if not math.isfinite(value):
                    check("Real", inputs[vr], value)
                setattr(core, inputs[vr], value)
        else:
            super().set_real(vrs, values)  # parameters go through core.set (change tracking)

    def _get_fmu_state(self):
        return {"time": self.lifecycle.time, "core": self.core.get_state()}

    def _set_fmu_state(self, state):
        self.lifecycle.time = state["time"]
        self.core.set_state(state["core"])
