"""Scenario files: plain TOML data describing one co-simulation (docs/scenarios.md).

A scenario names FMU instances (an FMU file, or a model name an application's
:class:`Catalogue` resolves to one), their start values, connections
``instance.variable -> instance.variable``, the algorithm, the time grid, events and
logging. Nothing in it is executed. Every key is checked: a typo is an error naming the
file, the key and the closest valid key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from .errors import FuzzyslipError, close_match_hint
from .model_exchange import ModelExchangeOptions

ALGORITHMS = ("gauss-seidel", "jacobi")
INTERFACES = ("cs", "me")
# the most communication steps a run may take (about 32 years at 1 ms; t = start + k h stays exact)
MAX_STEPS = 1e12
DEFAULT_STEP_TIMEOUT = 60.0  # wall seconds one communication step may take (FMI runs)
LOOP_MODES = ("solve", "delay")  # what a run does with an algebraic loop ([run].loops)
DEFAULT_LOOP_TOLERANCE = 1e-9  # |g - u| <= tolerance * (1 + |u|) for every unknown of a loop
DEFAULT_LOOP_MAX_ITERATIONS = 100  # the solver's iterations at one point
DEFAULT_LOOP_BOUND = 1e15  # a loop's value beyond it has diverged
EVENT_ACTIONS = ("set", "bias", "ramp")
# value types of FMI 2.0 and 3.0 that take numbers (integers: their range)
FLOAT_TYPES = ("Real", "Float64", "Float32")
INTEGER_RANGES = {
    "Integer": (-(2**31), 2**31 - 1),
    "Enumeration": (-(2**63), 2**63 - 1),
    **{f"Int{n}": (-(2 ** (n - 1)), 2 ** (n - 1) - 1) for n in (8, 16, 32, 64)},
    **{f"UInt{n}": (0, 2**n - 1) for n in (8, 16, 32, 64)},
}


@dataclass(frozen=True)
class Catalogue:
    """What an application adds to the scenario format: named models, roles, a [report] table.

    Parameters
    ----------
    models : tuple of str
        The names ``[instances.X].model`` accepts (the application builds them into FMUs).
    roles : tuple of str
        The labels ``[instances.X].role`` accepts; a top-level key named like a role
        (``plant = "..."``) makes the instance of that role run another model or FMU.
    default_roles : dict
        Model name -> the role its instances get when the scenario names none.
    report_keys : tuple of str
        The keys the ``[report]`` table accepts (kept, unread, in :attr:`Scenario.report`).
    """

    models: tuple = ()
    roles: tuple = ()
    default_roles: dict = field(default_factory=dict)
    report_keys: tuple = ()


# A scenario of FMU files only: no model names, no roles, no [report] keys.
FMU_FILES_ONLY = Catalogue()


@dataclass(frozen=True)
class InstanceSpec:
    """One FMU instance: ``model`` (a catalogue name) or ``fmu`` (a file path).

    ``step``: the instance's own communication step (a whole multiple of the run's), or None
    to step at the run's step; ``variable_map``: :class:`MapEntry` items, the FMU's variables
    under other names or units; ``interface``: ``"cs"`` or ``"me"`` (Model Exchange, integrated
    by the engine with ``solver``'s settings), None for co-simulation where the FMU has it.
    """

    name: str
    model: str | None
    fmu: Path | None
    role: str | None
    start: dict
    variable_map: tuple = ()
    step: float | None = None
    interface: str | None = None  # "cs", "me", or None: co-simulation where the FMU has it
    solver: ModelExchangeOptions | None = None  # a Model Exchange instance's settings


@dataclass(frozen=True)
class MapEntry:
    """``OURS=THEIRS[:UNIT]``: the variable the scenario calls ``ours`` is the FMU's ``theirs``."""

    ours: str
    theirs: str
    unit: str | None
    where: str  # how the user wrote it, for messages

    @classmethod
    def parse(cls, ours: str, text, where: str) -> MapEntry:
        if not isinstance(text, str) or not text.split(":", 1)[0].strip():
            raise FuzzyslipError(f"{where}: must read OURS=THEIRS[:UNIT], got {text!r}")
        theirs, _, unit = text.partition(":")
        return cls(ours.strip(), theirs.strip(), unit.strip() or None, where)

    @classmethod
    def from_option(cls, text: str, option: str) -> MapEntry:
        where = f"{option} {text}"
        if "=" not in text:
            raise FuzzyslipError(f"{where}: must read OURS=THEIRS[:UNIT]")
        ours, theirs = text.split("=", 1)
        return cls.parse(ours, theirs, where)


@dataclass(frozen=True)
class Connection:
    """``target = factor * source + offset`` (an SSP linear transformation; identity by default)."""

    source: str
    source_variable: str
    target: str
    target_variable: str
    factor: float = 1.0
    offset: float = 0.0

    @property
    def transformed(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0

    def __str__(self) -> str:
        return f"{self.source}.{self.source_variable} -> {self.target}.{self.target_variable}"


@dataclass(frozen=True)
class Event:
    """At ``time``, apply ``action`` to ``instance.variable``.

    ``set``: the value becomes ``value``; ``bias``: ``value`` is added to the value at the
    event; ``ramp``: the value moves linearly from its value at the event to ``value``
    over ``duration`` seconds, updated at every communication point.
    """

    time: float
    instance: str
    variable: str
    action: str
    value: float | int | bool | str
    duration: float = 0.0


@dataclass(frozen=True)
class LoggingSpec:
    """``[logging]``: every ``decimation``-th step, the outputs matching ``variables`` (all if
    empty), stored in ``precision`` (``"double"``: float64, ``"single"``: float32) except the
    outputs matching ``exact``, always float64; the file's chunks compressed with
    ``compression`` (``"zstd"``: smallest, ``"lz4"``: faster to write, ``"none"``)."""

    decimation: int = 1
    variables: tuple = ()
    precision: str = "double"
    exact: tuple = ()
    compression: str = "zstd"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``source`` is the file it came from (for messages and paths).

    Two scenarios are equal when they describe the same run: where they were read from
    (``source``) and how the command line arrived at their values (``overrides``) do not count.
    """

    name: str
    source: Path = field(compare=False)
    start_time: float
    stop_time: float
    step: float
    algorithm: str
    order: tuple
    instances: dict
    connections: tuple
    events: tuple
    logging: LoggingSpec
    report: dict = field(default_factory=dict)  # the application's [report] table, unread here
    description: str = ""
    step_timeout: float = DEFAULT_STEP_TIMEOUT
    # algebraic loops (docs/orchestrator.md): solved ("solve") or broken by a delay ("delay")
    loops: str = "solve"
    loop_tolerance: float = DEFAULT_LOOP_TOLERANCE
    loop_max_iterations: int = DEFAULT_LOOP_MAX_ITERATIONS
    loop_bound: float = DEFAULT_LOOP_BOUND
    # instances whose model was replaced (with_role_model): what the new FMU lacks is left out
    substituted: tuple = ()
    # what the command line changed: ("inst.var" | "stop_time" | "step", value), in order
    overrides: tuple = field(default=(), compare=False)
    catalogue: Catalogue = field(default=FMU_FILES_ONLY, compare=False, repr=False)

    @property
    def steps(self) -> int:
        """Number of communication steps n with t_n = start + n h = stop."""
        return int(round((self.stop_time - self.start_time) / self.step))

    def role(self, role: str) -> str | None:
        """Instance name with the given role, if any."""
        for spec in self.instances.values():
            if spec.role == role:
                return spec.name
        return None

    def roles(self) -> dict:
        """Role -> instance name, for the instances that have one."""
        return {spec.role: spec.name for spec in self.instances.values() if spec.role is not None}

    def instance_step(self, name: str) -> float:
        """The communication step of instance ``name`` [s]: its own ``step`` or the run's."""
        own = self.instances[name].step
        return self.step if own is None else own

    def step_ratio(self, name: str) -> int:
        """Instance ``name``'s own step in run steps (1 unless it runs multi-rate)."""
        return int(round(self.instance_step(name) / self.step))

    def with_role_model(self, role: str, model: str, where: str, variable_map=()) -> Scenario:
        """Copy whose instance of role ``role`` runs ``model``: a catalogue name or an FMU file,
        whose variables may have other names and units (``variable_map``: :class:`MapEntry`).

        Connections, start values and events of the old instance that the new FMU lacks are
        then dropped (and reported) instead of being errors.
        """
        name = self.role(role)
        if name is None:
            raise FuzzyslipError(f"{where}: {self.source} has no instance with role '{role}' to replace")
        old = self.instances[name]
        if model.endswith(".fmu"):
            path = Path(model)
            if not path.is_file():
                raise FuzzyslipError(
                    f"{where} {model}: " + ("is a folder, not an FMU" if path.is_dir() else "file not found")
                )
            spec = dataclasses.replace(old, model=None, fmu=path, variable_map=tuple(variable_map))
        else:
            models = self.catalogue.models
            if model not in models:
                ours = f"one of the models ({', '.join(models)}) " if models else "a model name "
                raise FuzzyslipError(
                    f"{where} {model}: neither {ours}nor an .fmu file{close_match_hint(model, models)}"
                )
            if variable_map:
                raise FuzzyslipError(
                    f"{variable_map[0].where}: a variable map applies to an FMU file, not to the model {model}"
                )
            spec = dataclasses.replace(old, model=model, fmu=None, variable_map=())
        return dataclasses.replace(
            self, instances={**self.instances, name: spec}, substituted=tuple(sorted({*self.substituted, name}))
        )

    def with_models(self, replacements: dict) -> Scenario:
        """Copy in which every instance of a model in ``replacements`` runs the replacement
        instead (same name, role, start values and connections); e.g. the native twins."""
        instances = {
            name: dataclasses.replace(spec, model=replacements[spec.model]) if spec.model in replacements else spec
            for name, spec in self.instances.items()
        }
        return dataclasses.replace(self, instances=instances)

    def with_interface(self, name: str, interface: str, solver: ModelExchangeOptions | None = None) -> Scenario:
        """Copy in which instance ``name`` runs through ``interface`` (``"cs"`` or ``"me"``, with
        ``solver``'s settings or the defaults)."""
        if interface not in INTERFACES:
            raise FuzzyslipError(f"interface {interface!r} must be one of {', '.join(INTERFACES)}")
        solver = (solver or ModelExchangeOptions()) if interface == "me" else None
        spec = dataclasses.replace(self.instances[name], interface=interface, solver=solver)
        return dataclasses.replace(self, instances={**self.instances, name: spec})

    def with_logging(self, **changes) -> Scenario:
        """Copy with ``[logging]`` fields changed (how the run is logged, not what it computes:
        not recorded as an override)."""
        return dataclasses.replace(self, logging=dataclasses.replace(self.logging, **changes))

    def with_overrides(self, stop_time=None, step=None, start_values=()) -> Scenario:
        """Copy with CLI overrides applied (``start_values``: ``(instance, variable, value)``)."""
        instances = dict(self.instances)
        overrides = list(self.overrides)
        for inst, var, value in start_values:
            if inst not in instances:
                raise FuzzyslipError(
                    f"--set {inst}.{var}: no instance '{inst}' in {self.source}{close_match_hint(inst, instances)}"
                )
            spec = instances[inst]
            instances[inst] = dataclasses.replace(spec, start={**spec.start, var: value})
            overrides.append((f"{inst}.{var}", value))
        overrides += [
            (key, float(value)) for key, value in (("stop_time", stop_time), ("step", step)) if value is not None
        ]
        scenario = dataclasses.replace(
            self,
            instances=instances,
            overrides=tuple(overrides),
            stop_time=self.stop_time if stop_time is None else float(stop_time),
            step=self.step if step is None else float(step),
        )
        check_time_grid(scenario.start_time, scenario.stop_time, scenario.step, "command line")
        check_instance_steps(scenario, "command line")
        return scenario


def check_instance_steps(scenario: Scenario, where: str) -> None:
    """Every instance's own step is a whole multiple of the run's step (multi-rate) and
    divides the run; its instance then steps at every ``own / step``-th communication point."""
    for name, spec in scenario.instances.items():
        if spec.step is None:
            continue
        ratio = spec.step / scenario.step
        if spec.step <= 0.0 or abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise FuzzyslipError(
                f"{where}: [instances.{name}].step = {spec.step:g} s is not a whole multiple "
                f"of [run].step = {scenario.step:g} s"
            )
        if scenario.steps % int(round(ratio)):
            raise FuzzyslipError(
                f"{where}: [instances.{name}].step = {spec.step:g} s does not divide the run "
                f"({scenario.stop_time - scenario.start_time:g} s in steps of "
                f"[run].step = {scenario.step:g} s)"
            )


def check_time_grid(start_time: float, stop_time: float, step: float, where: str) -> None:
    if step <= 0.0:
        raise FuzzyslipError(f"{where}: step must be > 0, got {step}")
    if stop_time <= start_time:
        raise FuzzyslipError(f"{where}: stop_time ({stop_time}) must be after start_time ({start_time})")
    n = (stop_time - start_time) / step
    if not n <= MAX_STEPS:  # also an infinite count (stop_time = 1e308): no grid start + k h to run
        raise FuzzyslipError(
            f"{where}: the run would take {n:.3g} steps of {step} s, more than the {MAX_STEPS:.0e} fuzzyslip runs"
        )
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise FuzzyslipError(
            f"{where}: stop_time - start_time ({stop_time - start_time}) must be a whole number of steps of {step} s"
        )
