"""Scenario files read and checked: a TOML file (or its dict) into a
:class:`~fuzzyslip.cosim.scenario.Scenario` (docs/scenarios.md). Every key is checked: a typo
is an error naming the file, the key and the closest valid key; start values and event
targets are checked against the FMU variables they name (:func:`check_start_value`,
:func:`check_event_target`, used by the system once the FMUs are loaded).
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path

from .errors import FuzzyslipError, close_match_hint
from .log_options import COMPRESSIONS as LOG_COMPRESSIONS
from .log_options import PRECISIONS as LOG_PRECISIONS
from .model_exchange import SOLVERS, ModelExchangeOptions
from .scenario import (
    ALGORITHMS,
    DEFAULT_LOOP_BOUND,
    DEFAULT_LOOP_MAX_ITERATIONS,
    DEFAULT_LOOP_TOLERANCE,
    DEFAULT_STEP_TIMEOUT,
    EVENT_ACTIONS,
    FLOAT_TYPES,
    FMU_FILES_ONLY,
    INTEGER_RANGES,
    INTERFACES,
    LOOP_MODES,
    Catalogue,
    Connection,
    Event,
    InstanceSpec,
    LoggingSpec,
    MapEntry,
    Scenario,
    check_instance_steps,
    check_time_grid,
)

_CONNECTION = re.compile(r"^\s*([A-Za-z_]\w*)\.(\S+)\s*->\s*([A-Za-z_]\w*)\.(\S+)\s*$")


def check_keys(table, allowed, where: str, source) -> None:
    """``table`` is a TOML table with keys among ``allowed`` only; else a one-line error naming
    ``source``, the table (``where``), the key and the closest allowed key."""
    if not isinstance(table, dict):
        raise FuzzyslipError(f"{source}: {where} must be a table")
    for key in table:
        if key not in allowed:
            raise FuzzyslipError(f"{source}: unknown key '{key}' in {where}{close_match_hint(key, allowed)}")


# a scenario, design or calibration file is text of at most this size
MAX_TEXT_BYTES = 16 * 1024 * 1024


def read_toml(path: Path, kind: str, binary_hint: str = "") -> dict:
    """The TOML file ``path`` (a ``kind`` file: scenario, design, calibration) as a dict, or a
    one-line error: a folder, a missing or unreadable file, binary content, invalid TOML."""
    if path.is_dir():
        raise FuzzyslipError(f"{path}: is a folder, not a {kind} file")
    if path.exists() and not path.is_file():  # a device (/dev/zero never ends), a pipe, a socket
        raise FuzzyslipError(f"{path}: not a regular file, so not a {kind} file")
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_TEXT_BYTES + 1)
        if len(data) > MAX_TEXT_BYTES:
            raise FuzzyslipError(f"{path}: larger than the {MAX_TEXT_BYTES // 2**20} MiB a {kind} file may be")
        text = data.decode("utf-8")
    except FileNotFoundError:
        raise FuzzyslipError(f"{path}: {kind} file not found") from None
    except OSError as exc:
        raise FuzzyslipError(f"{path}: cannot read the {kind} file ({exc.strerror})") from None
    except UnicodeDecodeError:
        hint = f"; {binary_hint}" if binary_hint else ""
        raise FuzzyslipError(f"{path}: not a {kind} file (binary content{hint})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FuzzyslipError(f"{path}: invalid TOML: {exc}") from None


class _Table:
    """One TOML table with its allowed keys; an unknown key is rejected at once."""

    def __init__(self, data, where: str, source: Path, keys: tuple):
        check_keys(data, keys, where, source)
        self.data, self.where, self.source = data, where, source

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
            raise FuzzyslipError(f"{self.source}: {self.where}.{key} must be of type {names}, got {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise FuzzyslipError(f"{self.source}: {self.where}.{key} must be a finite number, got {value!r}")
        return value

    def choice(self, key, choices: tuple, default: str) -> str:
        """The string at ``key``, one of ``choices`` (``default`` if the key is absent)."""
        value = self.get(key, str, default)
        if value not in choices:
            raise FuzzyslipError(
                f"{self.source}: {self.where}.{key} must be one of {', '.join(choices)}, got '{value}'"
            )
        return value


def _leaves(value) -> list:
    """The scalars of a start value: itself, or the elements of a (nested) list."""
    if isinstance(value, (list, tuple)):
        return [leaf for item in value for leaf in _leaves(item)] if value else [value]
    return [value]


def _nested_shape(value) -> tuple | None:
    """The shape of a nested list whose rows all have one length (a scalar: ()), else None."""
    if not isinstance(value, (list, tuple)):
        return ()
    shapes = {_nested_shape(item) for item in value}
    if len(shapes) > 1:
        return None
    inner = shapes.pop() if shapes else ()
    return None if inner is None else (len(value), *inner)


def check_start_value(name: str, kind: str, causality: str, value, where: str, shape: tuple = ()):
    """``value`` as a start value of variable ``name`` (FMI type ``kind``; ``shape``: an FMI 3.0
    array's, whose start value is a nested list of that shape, or a flat list of its elements),
    or why it cannot be one."""
    if causality not in ("parameter", "input"):
        raise FuzzyslipError(f"{where}: '{name}' is an {causality}; only parameters and inputs take start values")
    if shape:
        given = _nested_shape(value)
        if given not in (shape, (math.prod(shape),)):
            dims = "x".join(map(str, shape))
            raise FuzzyslipError(
                f"{where}: {name} is a {dims} array of {kind}, got {value!r} (a list of shape "
                f"{'x'.join(map(str, given)) if given else 'none'})"
            )
        return [check_start_value(name, kind, causality, element, where) for element in _leaves(value)]
    integer = isinstance(value, int) and not isinstance(value, bool)
    if kind in FLOAT_TYPES and (integer or isinstance(value, float)):
        return float(value)
    if kind in INTEGER_RANGES and integer:
        low, high = INTEGER_RANGES[kind]
        if not low <= value <= high:
            raise FuzzyslipError(f"{where}: {name} is {kind}, {value} is outside [{low}, {high}]")
        return value
    if (kind == "Boolean" and isinstance(value, bool)) or (kind == "String" and isinstance(value, str)):
        return value
    if kind == "Binary" and isinstance(value, str):
        try:
            return bytes.fromhex(value)
        except ValueError:
            raise FuzzyslipError(f"{where}: {name} is Binary, give its bytes in hex, got {value!r}") from None
    raise FuzzyslipError(
        f"{where}: {name} is {kind}" + (" (a scalar)" if _leaves(value) != [value] else "") + f", got {value!r}"
    )


def check_event_target(event: Event, kind: str, causality: str, tunable: bool, where) -> Event:
    """Events write inputs and tunable parameters: ``set`` any scalar type (a whole number for an
    integer, ``true``/``false`` for a Boolean, a string for a String), ``bias`` and ``ramp``
    floating-point ones only. Returns the event with its value in the variable's type."""
    what = f"{where}: event at t = {event.time} targets '{event.instance}.{event.variable}'"
    if not (causality == "input" or (causality == "parameter" and tunable)):
        raise FuzzyslipError(f"{what}, which is not an input or tunable parameter")
    if kind in FLOAT_TYPES:
        if isinstance(event.value, (bool, str)):
            raise FuzzyslipError(f"{what} ({kind}): its value must be a number, got {event.value!r}")
        return event
    if event.action != "set":
        raise FuzzyslipError(f"{what} ({kind}): only 'set' events write variables that are not floating-point")
    value = event.value
    if kind in INTEGER_RANGES and isinstance(value, float) and value.is_integer():
        value = int(value)
    return dataclasses.replace(
        event, value=check_start_value(event.variable, kind, causality, value, f"{what} ({kind})")
    )


def check_single_driver(connections, where: str) -> None:
    """Every input is driven by at most one connection."""
    driven: dict[tuple[str, str], str] = {}
    for c in connections:
        key = (c.target, c.target_variable)
        if key in driven:
            raise FuzzyslipError(
                f"{where}: input '{c.target}.{c.target_variable}' is driven twice (by '{driven[key]}' and '{c}')"
            )
        driven[key] = str(c)


def parse_connection(text: str, where: str) -> Connection:
    match = _CONNECTION.match(text) if isinstance(text, str) else None
    if not match:
        raise FuzzyslipError(f"{where}: connection {text!r} must read 'instance.variable -> instance.variable'")
    source, source_variable, target, target_variable = match.groups()
    return Connection(source, source_variable, target, target_variable)


def _interface_and_solver(table: _Table, where: str) -> tuple:
    """An instance's ``interface`` and, for Model Exchange, its solver keys, checked."""
    interface = table.get("interface", str)
    if interface is not None and interface not in INTERFACES:
        raise FuzzyslipError(
            f"{where}.interface = {interface!r} must be one of {', '.join(INTERFACES)} "
            f"(co-simulation, Model Exchange){close_match_hint(interface, INTERFACES)}"
        )
    keys = {
        key: table.get(key, kind)
        for key, kind in (("solver", str), ("rtol", float), ("atol", float), ("max_step", float), ("log_states", bool))
    }
    given = [key for key, value in keys.items() if value is not None]
    if interface != "me":
        if given:
            raise FuzzyslipError(f'{where}.{given[0]} applies to a Model Exchange instance: add interface = "me"')
        return interface, None
    if keys["solver"] is not None and keys["solver"] not in SOLVERS:
        raise FuzzyslipError(
            f"{where}.solver = {keys['solver']!r} must be one of {', '.join(SOLVERS)}"
            f"{close_match_hint(keys['solver'], SOLVERS)}"
        )
    for key in ("rtol", "atol", "max_step"):
        if keys[key] is not None and keys[key] <= 0.0:
            raise FuzzyslipError(f"{where}.{key} must be > 0, got {keys[key]}")
    return interface, ModelExchangeOptions(
        keys["solver"] or SOLVERS[0], keys["rtol"], keys["atol"], keys["max_step"], bool(keys["log_states"])
    )


def load_scenario(path: str | Path, catalogue: Catalogue = FMU_FILES_ONLY) -> Scenario:
    """Read and validate a scenario file whose model names and roles are ``catalogue``'s;
    raises :class:`FuzzyslipError` with a one-line message."""
    source = Path(path)
    if source.suffix.lower() == ".fmu" and not source.is_dir():
        raise FuzzyslipError(
            f"{source}: is an FMU, not a scenario: name it in a scenario's [instances] (docs/scenarios.md)"
        )
    data = read_toml(source, "scenario", "scenarios are TOML text, SSP archives end in .ssp")
    return scenario_from_dict(data, source, catalogue)


def check_loop_options(mode: str, tolerance: float, max_iterations: int, bound: float, where: str) -> None:
    """The ``[run]`` loop options in their ranges (docs/scenarios.md); ``where`` starts each message
    (``"FILE: [run]."``, or an SSP archive's annotation)."""
    if mode not in LOOP_MODES:
        raise FuzzyslipError(f"{where}loops must be one of {', '.join(LOOP_MODES)}, got '{mode}'")
    if not 0.0 < tolerance < 1.0:
        raise FuzzyslipError(f"{where}loop_tolerance must be > 0 and < 1, got {tolerance}")
    if not 1 <= max_iterations <= 100_000:
        raise FuzzyslipError(f"{where}loop_max_iterations must be 1 to 100000, got {max_iterations}")
    if not 0.0 < bound < math.inf:
        raise FuzzyslipError(f"{where}loop_bound must be a finite number > 0, got {bound}")


def scenario_from_dict(data: dict, source: Path, catalogue: Catalogue = FMU_FILES_ONLY) -> Scenario:
    top = _Table(
        data,
        "the scenario",
        source,
        ("name", "description", "run", "instances", "connections", "events", "logging", "report", *catalogue.roles),
    )
    name = top.get("name", str, source.stem)
    description = top.get("description", str, "")

    run = _Table(
        top.get("run", dict, required=True),
        "[run]",
        source,
        (
            "start_time",
            "stop_time",
            "step",
            "algorithm",
            "order",
            "step_timeout",
            "loops",
            "loop_tolerance",
            "loop_max_iterations",
            "loop_bound",
        ),
    )
    start_time = run.get("start_time", float, 0.0)
    stop_time = run.get("stop_time", float, required=True)
    step = run.get("step", float, required=True)
    algorithm = run.get("algorithm", str, "gauss-seidel")
    if algorithm not in ALGORITHMS:
        raise FuzzyslipError(
            f"{source}: [run].algorithm = {algorithm!r} must be one of "
            f"{', '.join(ALGORITHMS)}{close_match_hint(algorithm, ALGORITHMS)}"
        )
    order = run.get("order", list, None)
    step_timeout = run.get("step_timeout", float, DEFAULT_STEP_TIMEOUT)
    if step_timeout <= 0.0:
        raise FuzzyslipError(f"{source}: [run].step_timeout must be > 0 s, got {step_timeout}")
    check_time_grid(start_time, stop_time, step, str(source))
    loops = run.get("loops", str, "solve")
    loop_tolerance = run.get("loop_tolerance", float, DEFAULT_LOOP_TOLERANCE)
    loop_max_iterations = run.get("loop_max_iterations", int, DEFAULT_LOOP_MAX_ITERATIONS)
    loop_bound = run.get("loop_bound", float, DEFAULT_LOOP_BOUND)
    check_loop_options(loops, loop_tolerance, loop_max_iterations, loop_bound, f"{source}: [run].")

    instances = {}
    raw_instances = top.get("instances", dict, required=True)
    for inst_name, raw in raw_instances.items():
        t = _Table(
            raw,
            f"[instances.{inst_name}]",
            source,
            (
                "model",
                "fmu",
                "role",
                "start",
                "map",
                "step",
                "interface",
                "solver",
                "rtol",
                "atol",
                "max_step",
                "log_states",
            ),
        )
        model = t.get("model", str)
        fmu = t.get("fmu", str)
        role = t.get("role", str)
        start = t.get("start", dict, {})
        raw_map = t.get("map", dict, {})
        own_step = t.get("step", float)
        interface, solver = _interface_and_solver(t, f"{source}: [instances.{inst_name}]")
        if (model is None) == (fmu is None):
            what = "'model' (a model name) or " if catalogue.models else ""
            raise FuzzyslipError(
                f"{source}: [instances.{inst_name}] needs exactly one of {what}'fmu' (a path to an .fmu file)"
            )
        if model is not None and model not in catalogue.models:
            known = f"one of {', '.join(catalogue.models)}" if catalogue.models else "a known model (none here)"
            raise FuzzyslipError(
                f"{source}: [instances.{inst_name}].model = {model!r} is not {known}"
                f"{close_match_hint(model, catalogue.models)}"
            )
        roles = catalogue.roles
        if role is not None and role not in roles:
            raise FuzzyslipError(
                f"{source}: [instances.{inst_name}].role = {role!r} must be one of "
                f"{', '.join(roles) or '(no roles here)'}{close_match_hint(role, roles)}"
            )
        for key, value in start.items():
            for element in _leaves(value):
                if isinstance(element, float) and not math.isfinite(element):
                    raise FuzzyslipError(f"{source}: [instances.{inst_name}.start].{key} must be finite, got {value}")
                if not isinstance(element, (bool, int, float, str)):
                    raise FuzzyslipError(
                        f"{source}: [instances.{inst_name}.start].{key} must be a number, boolean or string "
                        f"(or, for an array, a list of them), got {value!r}"
                    )
        if role is None:
            role = catalogue.default_roles.get(model)
        if raw_map and fmu is None:
            raise FuzzyslipError(f"{source}: [instances.{inst_name}].map applies to an FMU file, not to a model")
        variable_map = tuple(
            MapEntry.parse(ours, theirs, f"{source}: [instances.{inst_name}.map].{ours}")
            for ours, theirs in raw_map.items()
        )
        fmu_path = (source.parent / fmu) if fmu is not None else None
        instances[inst_name] = InstanceSpec(
            inst_name, model, fmu_path, role, dict(start), variable_map, own_step, interface, solver
        )
    if not instances:
        raise FuzzyslipError(f"{source}: [instances] must define at least one instance")

    if order is None:
        order = list(instances)
    for inst_name in order:
        if inst_name not in instances:
            raise FuzzyslipError(
                f"{source}: [run].order names unknown instance '{inst_name}'{close_match_hint(inst_name, instances)}"
            )
    if sorted(order) != sorted(instances):
        missing = sorted(set(instances) - set(order))
        raise FuzzyslipError(
            f"{source}: [run].order must list every instance exactly once "
            f"(missing or repeated: {', '.join(missing) or 'a repeated name'})"
        )

    connections = []
    for i, text in enumerate(top.get("connections", list, [])):
        c = parse_connection(text, f"{source}: connections[{i}]")
        for inst in (c.source, c.target):
            if inst not in instances:
                raise FuzzyslipError(
                    f"{source}: connection '{c}' names unknown instance '{inst}'{close_match_hint(inst, instances)}"
                )
        connections.append(c)
    check_single_driver(connections, str(source))

    events = []
    for i, raw in enumerate(top.get("events", list, [])):
        t = _Table(raw, f"events[{i}]", source, ("time", "variable", "action", "value", "duration"))
        time = t.get("time", float, required=True)
        target = t.get("variable", str, required=True)
        action = t.get("action", str, "set")
        # a set event may write any scalar type (build_system checks it against the variable)
        given = t.data.get("value")
        value = given if action == "set" and isinstance(given, (bool, str)) else t.get("value", float, required=True)
        duration = t.get("duration", float, 0.0)
        if action not in EVENT_ACTIONS:
            raise FuzzyslipError(
                f"{source}: events[{i}].action = {action!r} must be one of "
                f"{', '.join(EVENT_ACTIONS)}{close_match_hint(action, EVENT_ACTIONS)}"
            )
        if "." not in target:
            raise FuzzyslipError(f"{source}: events[{i}].variable = {target!r} must read 'instance.variable'")
        inst, var = target.split(".", 1)
        if inst not in instances:
            raise FuzzyslipError(
                f"{source}: events[{i}].variable names unknown instance '{inst}'{close_match_hint(inst, instances)}"
            )
        if action == "ramp" and duration <= 0.0:
            raise FuzzyslipError(f"{source}: events[{i}] is a ramp and needs duration > 0")
        if time < start_time:  # (a finite number: checked above) at or after the stop: kept, it does not happen
            raise FuzzyslipError(f"{source}: events[{i}].time = {time} lies before the run's start ({start_time} s)")
        events.append(Event(time, inst, var, action, value, duration))

    log_table = _Table(
        top.get("logging", dict, {}),
        "[logging]",
        source,
        ("decimation", "variables", "precision", "exact", "compression"),
    )
    decimation = log_table.get("decimation", int, 1)
    patterns = {}
    for key in ("variables", "exact"):
        patterns[key] = tuple(log_table.get(key, list, []))
        for pattern in patterns[key]:
            if not isinstance(pattern, str) or "." not in pattern:
                raise FuzzyslipError(
                    f"{source}: [logging].{key} entry {pattern!r} must read 'instance.variable' "
                    f"(wildcards * and ? allowed, e.g. 'plant.slip_*')"
                )
    if decimation < 1:
        raise FuzzyslipError(f"{source}: [logging].decimation must be >= 1, got {decimation}")
    precision = log_table.choice("precision", LOG_PRECISIONS, "double")
    compression = log_table.choice("compression", LOG_COMPRESSIONS, "zstd")
    logging = LoggingSpec(decimation, patterns["variables"], precision, patterns["exact"], compression)

    report = dict(_Table(top.get("report", dict, {}), "[report]", source, catalogue.report_keys).data)

    scenario = Scenario(
        name,
        source,
        start_time,
        stop_time,
        step,
        algorithm,
        tuple(order),
        instances,
        tuple(connections),
        tuple(sorted(events, key=lambda e: e.time)),
        logging,
        report,
        description,
        step_timeout,
        loops=loops,
        loop_tolerance=loop_tolerance,
        loop_max_iterations=loop_max_iterations,
        loop_bound=loop_bound,
        catalogue=catalogue,
    )
    check_instance_steps(scenario, str(source))
    for role in catalogue.roles:
        model = top.get(role, str)
        if model is not None:
            resolved = model if not model.endswith(".fmu") else str(source.parent / model)
            scenario = scenario.with_role_model(role, resolved, f"{source}: {role}")
    return scenario
