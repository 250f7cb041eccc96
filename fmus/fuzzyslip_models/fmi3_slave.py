"""pythonfmu3 glue: the FMI 3.0 counterpart of :mod:`fuzzyslip_models.fmi_slave`.

One generic slave exposes a component's variables (Real -> Float64, Integer -> Int32,
Boolean, String) and delegates to the math core; each FMU's slave script, generated at
build time, names the component and subclasses :class:`ComponentSlave3`. Only this module
imports pythonfmu3. FMI 3.0 needs one independent variable: ``time``, the instance's
current time. Units are completed in the modelDescription by the builder, as for FMI 2.0.
"""

from __future__ import annotations

from typing import ClassVar

from pythonfmu3 import Boolean, DefaultExperiment, Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability, Int32, String

from .component import INPUT, OUTPUT, PARAMETER
from .components import COMPONENTS
from .fmi_usage import checked_setter, component_lifecycle
from .host_path import forget_resources_path

_TYPES = {"Real": Float64, "Integer": Int32, "Boolean": Boolean, "String": String}
_CASTS = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
_CAUSALITY = {PARAMETER: Fmi3Causality.parameter, INPUT: Fmi3Causality.input, OUTPUT: Fmi3Causality.output}


def _variability(variable) -> Fmi3Variability:
    if variable.causality == PARAMETER:
        return Fmi3Variability.tunable if variable.tunable else Fmi3Variability.fixed
    return Fmi3Variability.continuous if variable.type_name == "Real" else Fmi3Variability.discrete


def _fmi_variable(core, lifecycle, variable):
    fmi_type = _TYPES[variable.type_name]
    start = {} if variable.causality == OUTPUT else {"start": variable.start}
    return fmi_type(
        variable.name,
        causality=_CAUSALITY[variable.causality],
        variability=_variability(variable),
        description=variable.description,
        getter=lambda name=variable.name: getattr(core, name),
        setter=None
        if variable.causality == OUTPUT
        else checked_setter(core, lifecycle, fmi_type.__name__, variable.name, _CASTS[variable.type_name]),
        **start,
    )


class ComponentSlave3(Fmi3Slave):
    """Generic FMI 3.0 co-simulation slave around one :mod:`fuzzyslip_models` component.

    Subclasses set ``component`` to a key of :data:`fuzzyslip_models.components.COMPONENTS`.
    An invalid parameter makes ``enter_initialization_mode`` raise, and so does a call the
    standard does not allow (:mod:`fuzzyslip_models.fmi_usage`); pythonfmu3 logs the
    message (naming the parameter or the function) and returns fmi3Fatal (docs/fmus.md).
    """

    component: ClassVar[str]

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        forget_resources_path(self.resources)
        core_class = COMPONENTS[self.component]
        self.author, self.license = "fuzzyslip", "MIT"
        self.description = (core_class.__doc__ or self.component).strip().splitlines()[0]
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=23.0, step_size=0.001)
        self.core = core = core_class()
        self.time = 0.0
        self.lifecycle = lifecycle = component_lifecycle("fmi3", core.variables)
        self.register_variable(
            Float64(
                "time",
                causality=Fmi3Causality.independent,
                variability=Fmi3Variability.continuous,
                description="simulation time",
            )
        )
        for variable in core.variables:
            self.register_variable(_fmi_variable(core, lifecycle, variable))

    def setup_experiment(self, start_time: float):
        self.time = start_time

    def enter_initialization_mode(self):
        self.core.enter_initialization(self.time)

    def exit_initialization_mode(self):
        self.core.exit_initialization()
        self.lifecycle.initialized(self.time)

    def terminate(self):
        self.lifecycle.terminate()

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.lifecycle.check_step(current_time, step_size)
        self.core.do_step(current_time, step_size)
        self.lifecycle.stepped(current_time, step_size)
        self.time = current_time + step_size
        return True

    def _get_fmu_state(self):
        return {"time": self.time, "core": self.core.get_state()}

    def _set_fmu_state(self, state):
        self.time = self.lifecycle.time = state["time"]
        self.core.set_state(state["core"])
