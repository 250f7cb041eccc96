"""Co-simulation component protocol shared by the FMU slaves and the in-process runner.

A component declares its interface as a tuple of :class:`Variable` and implements the
FMI 2.0 co-simulation lifecycle in plain Python. The pythonfmu slaves register exactly
these variables and delegate every call here, and the in-process oracle drives the very
same objects, so both runs execute one implementation.

Timing convention (documented in docs/model.md): after ``do_step(t, h)`` the outputs of
a plant are its outputs at ``t + h``; a sampled component (trajectory, controllers)
computes its outputs from the inputs present at the call and holds them over the step.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, fields
from typing import Any, ClassVar

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"


class ParameterError(ValueError):
    """A parameter value is invalid; the message names the parameter and the rule."""

    def __init__(self, name: str, value: Any, rule: str):
        super().__init__(f"parameter '{name}' = {value!r} is invalid: {rule}")
        self.name = name


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable of a component.

    Parameters
    ----------
    name : str
        FMI variable name (also the attribute name on the component).
    causality : {"parameter", "input", "output"}
    description : str
        Human readable meaning, shown in modelDescription.xml.
    unit : str
        SI unit symbol as used in the FMI UnitDefinitions ("1" for dimensionless,
        "" for non-Real variables, which carry no unit in FMI 2.0).
    start : float, int, bool or str
        Start value; its Python type selects the FMI type.
    tunable : bool
        For parameters: may change during the run (honoured at the next step).
    minimum, maximum : float or None
        For Real parameters: the range the FMU accepts (inclusive; written as the FMI
        ``min``/``max`` attributes and checked when the parameters are applied).
    """

    name: str
    causality: str
    description: str
    unit: str = "1"
    start: float | int | bool | str = 0.0
    tunable: bool = False
    minimum: float | None = None
    maximum: float | None = None

    @property
    def type_name(self) -> str:
        """FMI type element name: Real, Integer, Boolean or String."""
        if isinstance(self.start, bool):
            return "Boolean"
        if isinstance(self.start, int):
            return "Integer"
        if isinstance(self.start, str):
            return "String"
        return "Real"


def param(name, description, unit, start, tunable=False, minimum=None, maximum=None) -> Variable:
    return Variable(name, PARAMETER, description, unit, start, tunable, minimum, maximum)


def inp(name, description, unit, start=0.0) -> Variable:
    return Variable(name, INPUT, description, unit, start)


def out(name, description, unit, start=0.0) -> Variable:
    return Variable(name, OUTPUT, description, unit, start)


def output_dependencies(variables, feedthrough) -> dict[str, tuple[str, ...]]:
    """Every output of ``variables`` -> the inputs it depends on (``feedthrough`` as
    :attr:`Component.feedthrough` declares it: None for every input, an output not named: none)."""
    inputs = tuple(v.name for v in variables if v.causality == INPUT)
    outputs = [v.name for v in variables if v.causality == OUTPUT]
    if feedthrough is None:
        return dict.fromkeys(outputs, inputs)
    unknown = (set(feedthrough) - set(outputs)) | {i for names in feedthrough.values() for i in names} - set(inputs)
    if unknown:
        raise ValueError(f"feedthrough names what is no output or input: {', '.join(sorted(unknown))}")
    return {name: tuple(feedthrough.get(name, ())) for name in outputs}


def require(condition: bool, name: str, value: Any, rule: str) -> None:
    """Raise :class:`ParameterError` for ``name`` unless ``condition`` holds."""
    if not condition:
        raise ParameterError(name, value, rule)


def require_finite(obj) -> None:
    """Check every float field of a dataclass is finite."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, float):
            require(math.isfinite(value), f.name, value, "must be a finite number")


def parse_numbers(name: str, text: str) -> tuple[float, ...]:
    """Parse a whitespace or comma separated list of numbers (String parameters)."""
    try:
        values = tuple(float(tok) for tok in text.replace(",", " ").split())
    except ValueError:
        raise ParameterError(name, text, "must be a list of numbers such as '0 0.2 0.4'") from None
    require(len(values) > 0, name, text, "must hold at least one number")
    require(all(math.isfinite(v) for v in values), name, text, "numbers must be finite")
    return values


class Component(ABC):
    """Base class: variables as attributes, FMI-shaped lifecycle, state snapshots.

    Subclasses define ``variables``, ``parameters_type`` (a frozen dataclass whose
    field names are the parameter names) and implement ``_configure``, ``_outputs_at_start``
    and ``do_step``. The attributes listed in ``state_attributes`` form the internal state
    saved by :meth:`get_state`.
    """

    variables: ClassVar[tuple[Variable, ...]] = ()
    # direct feedthrough, as the FMUs' ModelStructure declares it: output -> the inputs whose
    # values at a communication point it is computed from; None: every output from every input
    # (a sampled controller's law reads them all)
    feedthrough: ClassVar[dict[str, tuple[str, ...]] | None] = None
    parameters_type: ClassVar[type]
    state_attributes: ClassVar[tuple[str, ...]] = ()

    def __init__(self):
        for v in self.variables:
            setattr(self, v.name, v.start)
        self._parameter_names = frozenset(v.name for v in self.variables if v.causality == PARAMETER)
        self._parameters_changed = True
        self.params = None

    # -- variable access -------------------------------------------------------------
    def set(self, name: str, value) -> None:
        """Set a variable; parameter changes take effect at the next step."""
        setattr(self, name, value)
        if name in self._parameter_names:
            self._parameters_changed = True

    def get(self, name: str):
        return getattr(self, name)

    def build_parameters(self):
        """Validated frozen parameter set from the current parameter attributes."""
        kwargs = {f.name: getattr(self, f.name) for f in fields(self.parameters_type)}
        return self.parameters_type(**kwargs)

    def _refresh_parameters(self) -> None:
        if self._parameters_changed:
            self.params = self.build_parameters()
            self._configure(self.params)
            self._parameters_changed = False

    # -- lifecycle ---------------------------------------------------------------------
    def enter_initialization(self, start_time: float) -> None:
        """Validate parameters (raises :class:`ParameterError`) and set initial outputs."""
        self.start_time = start_time
        self._parameters_changed = True
        self._refresh_parameters()
        self._outputs_at_start(start_time)

    def exit_initialization(self) -> None:
        """Recompute the outputs from the inputs exchanged during initialization."""
        self._refresh_parameters()
        self._outputs_after_exchange()

    def _configure(self, params) -> None:
        """React to a new parameter set (reset derived constants, not state)."""

    @abstractmethod
    def _outputs_at_start(self, start_time: float) -> None:
        """Set the outputs valid at the start time, from parameters and start inputs."""

    def _outputs_after_exchange(self) -> None:
        """Feedthrough components recompute their outputs here; default: nothing."""

    @abstractmethod
    def do_step(self, t: float, h: float) -> None:
        """Advance from communication point ``t`` by ``h``."""

    # -- state ------------------------------------------------------------------------
    def get_state(self) -> dict:
        """Snapshot of every variable and internal state attribute (deep copy)."""
        names = [v.name for v in self.variables] + list(self.state_attributes)
        snapshot = {n: copy.deepcopy(getattr(self, n)) for n in names}
        snapshot["params"] = self.params
        snapshot["_parameters_changed"] = self._parameters_changed
        return snapshot

    def set_state(self, snapshot: dict) -> None:
        for name, value in snapshot.items():
            setattr(self, name, copy.deepcopy(value))
        if self.params is not None:
            self._configure(self.params)
