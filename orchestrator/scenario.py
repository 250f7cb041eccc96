"""Scenario files: plain TOML data describing one co-simulation (docs/scenarios.md).

A scenario names FMU instances (one of our models or any FMU file), their start values,
connections ``instance.variable -> instance.variable``, the algorithm, the time grid,
events and logging. Nothing in it is executed. Every key is checked: a typo is an error
naming the file, the key and the closest valid key.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .errors import FuzzyslipError, close_match_hint

ALGORITHMS = ("gauss-seidel", "jacobi")
DEFAULT_STEP_TIMEOUT = 60.0  # wall seconds one communication step may take (FMI runs)
EVENT_ACTIONS = ("set", "bias", "ramp")
ROLES = ("plant", "trajectory")
DEFAULT_ROLES = {"RobotPlant": "plant", "ReducedPlant": "plant", "IdealPlant": "plant", "NativePlant": "plant",
                 "ReferenceTrajectory": "trajectory"}
_CONNECTION = re.compile(r"^\s*([A-Za-z_]\w*)\.(\S+)\s*->\s*([A-Za-z_]\w*)\.(\S+)\s*$")


@dataclass(frozen=True)
class InstanceSpec:
    """One FMU instance: ``model`` (our component name) or ``fmu`` (a file path)."""

    name: str
    model: str | None
    fmu: Path | None
    role: str | None
    start: dict
    plant_map: tuple = ()  # contract.MapEntry: the plant's variables under other names or units


@dataclass(frozen=True)
class MapEntry:
    """``OURS=THEIRS[:UNIT]``: contract variable ``ours`` is the FMU's ``theirs``."""

    ours: str
    theirs: str
    unit: str | None
    where: str  # how the user wrote it, for messages

    @classmethod
    def parse(cls, ours: str, text, where: str) -> "MapEntry":
        if not isinstance(text, str) or not text.split(":", 1)[0].strip():
            raise FuzzyslipError(f"{where}: must read OURS=THEIRS[:UNIT], got {text!r}")
        theirs, _, unit = text.partition(":")
        return cls(ours.strip(), theirs.strip(), unit.strip() or None, where)

    @classmethod
    def from_option(cls, text: str) -> "MapEntry":
        where = f"--plant-map {text}"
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
    value: float
    duration: float = 0.0


@dataclass(frozen=True)
class LoggingSpec:
    decimation: int = 1
    variables: tuple = ()


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``source`` is the file it came from (for messages and paths)."""

    name: str
    source: Path
    start_time: float
    stop_time: float
    step: float
    algorithm: str
    order: tuple
    instances: dict
    connections: tuple
    events: tuple
    logging: LoggingSpec
    paper_case: int | None = None
    description: str = ""
    step_timeout: float = DEFAULT_STEP_TIMEOUT
    plant_substituted: bool = False
    # what the command line changed: ("inst.var" | "stop_time" | "step", value), in order
    overrides: tuple = ()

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

    def with_plant(self, plant: str, where: str = "--plant", plant_map=()) -> "Scenario":
        """Copy whose plant-role instance runs ``plant``: one of our models or an FMU file,
        whose variables may have other names and units (``plant_map``: contract.MapEntry).

        Connections, start values and events of the old plant that the new one lacks are
        then dropped (and reported) instead of being errors; see docs/plants.md.
        """
        name = self.role("plant")
        if name is None:
            raise FuzzyslipError(f"{where}: {self.source} has no instance with role 'plant' to replace")
        old = self.instances[name]
        if plant.endswith(".fmu"):
            path = Path(plant)
            if not path.is_file():
                raise FuzzyslipError(f"{where} {plant}: " + ("is a folder, not an FMU" if path.is_dir()
                                                              else "file not found"))
            spec = InstanceSpec(name, None, path, "plant", dict(old.start), tuple(plant_map))
        else:
            from .build import MODEL_NAMES

            if plant not in MODEL_NAMES:
                raise FuzzyslipError(f"{where} {plant}: neither one of our models ({', '.join(MODEL_NAMES)}) "
                                     f"nor an .fmu file{close_match_hint(plant, MODEL_NAMES)}")
            if plant_map:
                raise FuzzyslipError(f"{plant_map[0].where}: a plant map applies to an FMU file, not to our "
                                     f"model {plant}")
            spec = InstanceSpec(name, plant, None, "plant", dict(old.start))
        return dataclasses.replace(self, instances={**self.instances, name: spec}, plant_substituted=True)

    def with_models(self, replacements: dict) -> "Scenario":
        """Copy in which every instance of a model in ``replacements`` runs the replacement
        instead (same name, role, start values and connections); e.g. the native twins."""
        instances = {name: dataclasses.replace(spec, model=replacements[spec.model])
                     if spec.model in replacements else spec for name, spec in self.instances.items()}
        return dataclasses.replace(self, instances=instances)

    def with_overrides(self, stop_time=None, step=None, start_values=()) -> "Scenario":
        """Copy with CLI overrides applied (``start_values``: ``(instance, variable, value)``)."""
        instances = dict(self.instances)
        overrides = list(self.overrides)
        for inst, var, value in start_values:
            if inst not in instances:
                raise FuzzyslipError(f"--set {inst}.{var}: no instance '{inst}' in {self.source}"
                                     f"{close_match_hint(inst, instances)}")
            spec = instances[inst]
            instances[inst] = dataclasses.replace(spec, start={**spec.start, var: value})
            overrides.append((f"{inst}.{var}", value))
        overrides += [(key, float(value)) for key, value in (("stop_time", stop_time), ("step", step))
                      if value is not None]
        scenario = dataclasses.replace(
            self, instances=instances, overrides=tuple(overrides),
            stop_time=self.stop_time if stop_time is None else float(stop_time),
            step=self.step if step is None else float(step))
        _check_time_grid(scenario.start_time, scenario.stop_time, scenario.step, "command line")
        return scenario


class _Table:
    """One TOML table with its allowed keys; an unknown key is rejected at once."""

    def __init__(self, data, where: str, source: Path, keys: tuple):
        if not isinstance(data, dict):
            raise FuzzyslipError(f"{source}: {where} must be a table")
        self.data, self.where, self.source = data, where, source
        for key in data:
            if key not in keys:
                raise FuzzyslipError(f"{source}: unknown key '{key}' in {where}{close_match_hint(key, keys)}")

    def get(self, key, kind, default=None, required=False):
        if key not in self.data:
            if required:
                raise FuzzyslipError(f"{self.source}: {self.where} is missing the key '{key}'")
            return default
        value = self.data[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
            names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise FuzzyslipError(f"{self.source}: {self.where}.{key} must be of type {names}, "
                                 f"got {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise FuzzyslipError(f"{self.source}: {self.where}.{key} must be a finite number, got {value!r}")
        return value


def check_start_value(name: str, kind: str, causality: str, value, where: str):
    """``value`` as a start value of variable ``name`` (FMI type ``kind``), or why it cannot be one."""
    if causality not in ("parameter", "input"):
        raise FuzzyslipError(f"{where}: '{name}' is an {causality}; only parameters and inputs take start values")
    integer = isinstance(value, int) and not isinstance(value, bool)
    if kind == "Real" and (integer or isinstance(value, float)):
        return float(value)
    if (kind in ("Integer", "Enumeration") and integer) or (kind == "Boolean" and isinstance(value, bool)) \
            or (kind == "String" and isinstance(value, str)):
        return value
    raise FuzzyslipError(f"{where}: {name} is {kind}, got {value!r}")


def check_event_target(event: Event, kind: str, causality: str, tunable: bool, where) -> None:
    """Events write Real inputs and tunable Real parameters only."""
    if kind != "Real" or not (causality == "input" or (causality == "parameter" and tunable)):
        raise FuzzyslipError(f"{where}: event at t = {event.time} targets '{event.instance}.{event.variable}', "
                             f"which is not a Real input or tunable parameter")


def check_single_driver(connections, where: str) -> None:
    """Every input is driven by at most one connection."""
    driven = {}
    for c in connections:
        key = (c.target, c.target_variable)
        if key in driven:
            raise FuzzyslipError(f"{where}: input '{c.target}.{c.target_variable}' is driven twice "
                                 f"(by '{driven[key]}' and '{c}')")
        driven[key] = str(c)


def parse_connection(text: str, where: str) -> Connection:
    match = _CONNECTION.match(text) if isinstance(text, str) else None
    if not match:
        raise FuzzyslipError(f"{where}: connection {text!r} must read 'instance.variable -> instance.variable'")
    return Connection(*match.groups())


def _check_time_grid(start_time: float, stop_time: float, step: float, where: str) -> None:
    if step <= 0.0:
        raise FuzzyslipError(f"{where}: step must be > 0, got {step}")
    if stop_time <= start_time:
        raise FuzzyslipError(f"{where}: stop_time ({stop_time}) must be after start_time ({start_time})")
    n = (stop_time - start_time) / step
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise FuzzyslipError(f"{where}: stop_time - start_time ({stop_time - start_time}) must be a "
                             f"whole number of steps of {step} s")


def shipped_scenarios() -> Path:
    """The folder of the scenarios that come with fuzzyslip (the package ``fuzzyslip.scenarios``:
    ``scenarios/`` in a checkout, inside the installed package otherwise)."""
    spec = importlib.util.find_spec("fuzzyslip.scenarios")
    return Path(next(iter(spec.submodule_search_locations)))


def resolve_scenario_path(path: str | Path) -> Path:
    """``path`` itself, or for a bare name that is no file here (``paper_case1``,
    ``paper_case2.toml``) the shipped scenario of that name."""
    source = Path(path)
    if source.exists() or source.parent != Path("."):
        return source
    shipped = shipped_scenarios() / (source.name if source.suffix == ".toml" else f"{source.name}.toml")
    return shipped if shipped.exists() else source


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (or a shipped scenario by name, :func:`resolve_scenario_path`);
    raises :class:`FuzzyslipError` with a one-line message."""
    source = resolve_scenario_path(path)
    if source.is_dir():
        raise FuzzyslipError(f"{source}: is a folder, not a scenario file")
    if source.suffix.lower() == ".fmu":
        raise FuzzyslipError(f"{source}: is an FMU, not a scenario: name it in a scenario's [instances] "
                             f"(docs/scenarios.md) or swap it in as the plant with --plant")
    try:
        text = source.read_text()
    except FileNotFoundError:
        raise FuzzyslipError(f"{source}: scenario file not found") from None
    except OSError as exc:
        raise FuzzyslipError(f"{source}: cannot read the scenario file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise FuzzyslipError(f"{source}: not a scenario file (binary content; scenarios are TOML text, "
                             f"SSP archives end in .ssp)") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FuzzyslipError(f"{source}: invalid TOML: {exc}") from None
    return scenario_from_dict(data, source)


def scenario_from_dict(data: dict, source: Path) -> Scenario:
    top = _Table(data, "the scenario", source,
                 ("name", "description", "plant", "run", "instances", "connections", "events", "logging",
                  "report"))
    name = top.get("name", str, source.stem)
    description = top.get("description", str, "")

    run = _Table(top.get("run", dict, required=True), "[run]", source,
               ("start_time", "stop_time", "step", "algorithm", "order", "step_timeout"))
    start_time = run.get("start_time", float, 0.0)
    stop_time = run.get("stop_time", float, required=True)
    step = run.get("step", float, required=True)
    algorithm = run.get("algorithm", str, "gauss-seidel")
    if algorithm not in ALGORITHMS:
        raise FuzzyslipError(f"{source}: [run].algorithm = {algorithm!r} must be one of "
                             f"{', '.join(ALGORITHMS)}{close_match_hint(algorithm, ALGORITHMS)}")
    order = run.get("order", list, None)
    step_timeout = run.get("step_timeout", float, DEFAULT_STEP_TIMEOUT)
    if step_timeout <= 0.0:
        raise FuzzyslipError(f"{source}: [run].step_timeout must be > 0 s, got {step_timeout}")
    _check_time_grid(start_time, stop_time, step, str(source))

    instances = {}
    raw_instances = top.get("instances", dict, required=True)
    for inst_name, raw in raw_instances.items():
        t = _Table(raw, f"[instances.{inst_name}]", source, ("model", "fmu", "role", "start", "map"))
        model = t.get("model", str)
        fmu = t.get("fmu", str)
        role = t.get("role", str)
        start = t.get("start", dict, {})
        raw_map = t.get("map", dict, {})
        if (model is None) == (fmu is None):
            raise FuzzyslipError(f"{source}: [instances.{inst_name}] needs exactly one of 'model' "
                                 f"(one of our components) or 'fmu' (a path to an .fmu file)")
        if role is not None and role not in ROLES:
            raise FuzzyslipError(f"{source}: [instances.{inst_name}].role = {role!r} must be one of "
                                 f"{', '.join(ROLES)}{close_match_hint(role, ROLES)}")
        for key, value in start.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise FuzzyslipError(f"{source}: [instances.{inst_name}.start].{key} must be finite, got {value}")
            if not isinstance(value, (bool, int, float, str)):
                raise FuzzyslipError(f"{source}: [instances.{inst_name}.start].{key} must be a number, "
                                     f"boolean or string, got {value!r}")
        if role is None:
            role = DEFAULT_ROLES.get(model)
        if raw_map and (role != "plant" or fmu is None):
            raise FuzzyslipError(f"{source}: [instances.{inst_name}].map applies to an FMU file with role plant")
        plant_map = tuple(MapEntry.parse(ours, theirs, f"{source}: [instances.{inst_name}.map].{ours}")
                          for ours, theirs in raw_map.items())
        fmu_path = (source.parent / fmu) if fmu is not None else None
        instances[inst_name] = InstanceSpec(inst_name, model, fmu_path, role, dict(start), plant_map)
    if not instances:
        raise FuzzyslipError(f"{source}: [instances] must define at least one instance")

    if order is None:
        order = list(instances)
    for inst_name in order:
        if inst_name not in instances:
            raise FuzzyslipError(f"{source}: [run].order names unknown instance '{inst_name}'"
                                 f"{close_match_hint(inst_name, instances)}")
    if sorted(order) != sorted(instances):
        missing = sorted(set(instances) - set(order))
        raise FuzzyslipError(f"{source}: [run].order must list every instance exactly once "
                             f"(missing or repeated: {', '.join(missing) or 'a repeated name'})")

    connections = []
    for i, text in enumerate(top.get("connections", list, [])):
        c = parse_connection(text, f"{source}: connections[{i}]")
        for inst in (c.source, c.target):
            if inst not in instances:
                raise FuzzyslipError(f"{source}: connection '{c}' names unknown instance '{inst}'"
                                     f"{close_match_hint(inst, instances)}")
        connections.append(c)
    check_single_driver(connections, str(source))

    events = []
    for i, raw in enumerate(top.get("events", list, [])):
        t = _Table(raw, f"events[{i}]", source, ("time", "variable", "action", "value", "duration"))
        time = t.get("time", float, required=True)
        target = t.get("variable", str, required=True)
        action = t.get("action", str, "set")
        value = t.get("value", float, required=True)
        duration = t.get("duration", float, 0.0)
        if action not in EVENT_ACTIONS:
            raise FuzzyslipError(f"{source}: events[{i}].action = {action!r} must be one of "
                                 f"{', '.join(EVENT_ACTIONS)}{close_match_hint(action, EVENT_ACTIONS)}")
        if "." not in target:
            raise FuzzyslipError(f"{source}: events[{i}].variable = {target!r} must read 'instance.variable'")
        inst, var = target.split(".", 1)
        if inst not in instances:
            raise FuzzyslipError(f"{source}: events[{i}].variable names unknown instance '{inst}'"
                                 f"{close_match_hint(inst, instances)}")
        if action == "ramp" and duration <= 0.0:
            raise FuzzyslipError(f"{source}: events[{i}] is a ramp and needs duration > 0")
        if not start_time <= time < stop_time:
            raise FuzzyslipError(f"{source}: events[{i}].time = {time} lies outside the run "
                                 f"[{start_time}, {stop_time})")
        events.append(Event(time, inst, var, action, value, duration))

    log_table = _Table(top.get("logging", dict, {}), "[logging]", source, ("decimation", "variables"))
    decimation = log_table.get("decimation", int, 1)
    variables = tuple(log_table.get("variables", list, []))
    for pattern in variables:
        if not isinstance(pattern, str) or "." not in pattern:
            raise FuzzyslipError(f"{source}: [logging].variables entry {pattern!r} must read 'instance.variable' "
                                 f"(wildcards * and ? allowed, e.g. 'plant.slip_*')")
    if decimation < 1:
        raise FuzzyslipError(f"{source}: [logging].decimation must be >= 1, got {decimation}")

    report = _Table(top.get("report", dict, {}), "[report]", source, ("paper_case",))
    paper_case = report.get("paper_case", int)

    scenario = Scenario(name, source, start_time, stop_time, step, algorithm, tuple(order), instances,
                        tuple(connections), tuple(sorted(events, key=lambda e: e.time)),
                        LoggingSpec(decimation, variables), paper_case, description, step_timeout)
    plant = top.get("plant", str)
    if plant is not None:
        resolved = plant if not plant.endswith(".fmu") else str(source.parent / plant)
        scenario = scenario.with_plant(resolved, f"{source}: plant")
    return scenario
