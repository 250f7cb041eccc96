"""System structure: what is connected (libcosim's "system"), resolved once before a run.

Loads every instance's FMU through fmpy, checks start values, connections and event
targets against the model descriptions, and resolves value references by name. Nothing
here steps or writes FMU values.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from .errors import FuzzyslipError
from .fmu import FmuInstance
from .fmu_info import is_real, value_kind, variable_shape, variable_unit
from .scenario import Scenario
from .scenario_reader import check_event_target, check_start_value


@dataclass(frozen=True)
class VariableMap:
    """The FMU variable behind a name the scenario uses: ``ours = factor * theirs + offset``.

    ``unit`` is the unit of ``ours``; ``their_unit`` that of ``theirs``: the FMU's own, or where
    the FMU declares none, the one the map gives (else the two are taken to be the same).
    """

    ours: str
    theirs: str
    factor: float = 1.0
    offset: float = 0.0
    unit: str = ""
    their_unit: str = ""

    def to_theirs(self, value: float) -> float:
        return (value - self.offset) / self.factor


@dataclass
class Link:
    """One resolved connection: source output -> target input (same FMI type)."""

    source: FmuInstance
    source_variable: object
    target: FmuInstance
    target_variable: object
    text: str
    factor: float
    offset: float


@dataclass
class System:
    scenario: Scenario
    instances: dict  # name -> FmuInstance, in stepping order
    links: list
    start_values: dict  # name -> list of (variable name, value)
    fmu_paths: dict = field(default_factory=dict)
    events: tuple = ()
    notes: list = field(default_factory=list)  # what a model substitution left out
    variable_maps: dict = field(default_factory=dict)  # instance -> {scenario name: VariableMap}

    def close(self) -> None:
        for instance in self.instances.values():
            instance.close()


def resolve_fmu_paths(scenario: Scenario, resolve_models=None) -> dict:
    """Instance name -> FMU file. Instances naming a ``model`` get the files
    ``resolve_models(model names)`` returns (model name -> path): the application's builder."""
    paths, needed = {}, set()
    for name, spec in scenario.instances.items():
        if spec.model is not None:
            needed.add(spec.model)
        elif not spec.fmu.exists():
            raise FuzzyslipError(f"{scenario.source}: [instances.{name}].fmu: file not found: {spec.fmu}")
        else:
            paths[name] = spec.fmu
    if needed:
        if resolve_models is None:
            raise FuzzyslipError(
                f"{scenario.source}: names models ({', '.join(sorted(needed))}) but no builder for them was given"
            )
        built = resolve_models(sorted(needed))
        for name, spec in scenario.instances.items():
            if spec.model is not None:
                paths[name] = built[spec.model]
    return paths


def build_system(scenario: Scenario, extract_root: Path, paths: dict, variable_maps=None) -> System:
    """Load and check everything the scenario names, with the FMU files ``paths``
    (:func:`resolve_fmu_paths`) and, per instance, the :class:`VariableMap` of the names the
    scenario uses for its variables; on error every loaded instance is released."""
    variable_maps = variable_maps or {}
    instances = {}
    notes = []
    try:
        for name in scenario.order:
            spec = scenario.instances[name]
            instances[name] = FmuInstance(name, paths[name], extract_root, spec.interface, spec.solver)

        def mapping(inst: str, var: str):
            return variable_maps.get(inst, {}).get(var)

        def fmu_name(inst: str, var: str) -> str:
            """The FMU's own name of ``inst.var`` (a mapped instance calls it differently)."""
            m = mapping(inst, var)
            return m.theirs if m is not None else var

        def offered(inst: str, var: str, what: str) -> bool:
            # after a model substitution, what the new FMU does not offer is left out, not an error
            if inst in scenario.substituted and fmu_name(inst, var) not in instances[inst].variables:
                role = scenario.instances[inst].role
                notes.append(
                    f"{what}: '{inst}.{var}' left out, the substituted {role or 'instance'} "
                    f"({paths[inst].name}) does not offer it"
                )
                return False
            return True

        start_values = {}
        from_command_line = dict(scenario.overrides)
        for name, spec in scenario.instances.items():
            checked = []
            for var, value in spec.start.items():
                where = (
                    f"--set {name}.{var}={value}"
                    if f"{name}.{var}" in from_command_line
                    else f"{scenario.source}: [instances.{name}.start]"
                )
                if not offered(name, var, "start value"):
                    continue
                variable = instances[name].variable(fmu_name(name, var), where)
                value = check_start_value(
                    var, variable.type, variable.causality, value, where, variable_shape(variable)
                )
                if mapping(name, var) is not None:
                    value = mapping(name, var).to_theirs(value)
                checked.append((variable.name, value))
            start_values[name] = checked
        links = []
        for c in scenario.connections:
            if not (
                offered(c.source, c.source_variable, f"connection '{c}'")
                and offered(c.target, c.target_variable, f"connection '{c}'")
            ):
                continue
            where = f"{scenario.source}: connection '{c}'"
            src = instances[c.source].variable(fmu_name(c.source, c.source_variable), where)
            dst = instances[c.target].variable(fmu_name(c.target, c.target_variable), where)
            for inst, v, wanted in ((c.source, src, "output"), (c.target, dst, "input")):
                if v.causality != wanted:
                    raise FuzzyslipError(
                        f"{where}: '{inst}.{v.name}' is an {v.causality}, a connection must go "
                        f"from an output to an input"
                    )
            for v in (src, dst):
                if v.type in ("Binary", "Clock"):
                    raise FuzzyslipError(
                        f"{where}: '{v.name}' is {v.type}; connections of {v.type} variables are not supported"
                    )
            if value_kind(src) != value_kind(dst):
                raise FuzzyslipError(f"{where}: types differ ({src.type} -> {dst.type})")
            if variable_shape(src) != variable_shape(dst):
                shapes = [("x".join(map(str, variable_shape(v))) or "scalar") for v in (src, dst)]
                raise FuzzyslipError(
                    f"{where}: shapes differ ({shapes[0]} -> {shapes[1]}); connect arrays of one shape"
                )
            if (c.factor != 1.0 or c.offset != 0.0) and not is_real(src):
                raise FuzzyslipError(f"{where}: a linear transformation needs floating-point variables, not {src.type}")
            factor, offset = c.factor, c.offset
            through_map = False
            m = mapping(c.source, c.source_variable)
            if m is not None:  # ours = f theirs + o, then the link
                factor, offset, through_map = factor * m.factor, factor * m.offset + offset, True
            m = mapping(c.target, c.target_variable)
            if m is not None:  # theirs = (ours - o) / f
                factor, offset, through_map = factor / m.factor, (offset - m.offset) / m.factor, True
            src_unit, dst_unit = variable_unit(src) or "", variable_unit(dst) or ""
            if src_unit != dst_unit and not (c.transformed or through_map):
                raise FuzzyslipError(
                    f"{where}: units differ ('{src_unit or 'none'}' -> '{dst_unit or 'none'}'); "
                    f"connect variables of the same unit"
                )
            links.append(Link(instances[c.source], src, instances[c.target], dst, str(c), factor, offset))
        events = []
        for event in scenario.events:
            if not offered(event.instance, event.variable, f"event at t = {event.time}"):
                continue
            m = mapping(event.instance, event.variable)
            if m is not None:
                value = event.value / m.factor if event.action == "bias" else m.to_theirs(event.value)
                event = dataclasses.replace(event, variable=m.theirs, value=value)
            where = f"{scenario.source}: event at t = {event.time}"
            v = instances[event.instance].variable(event.variable, where)
            if variable_shape(v):
                raise FuzzyslipError(f"{where}: '{event.instance}.{event.variable}' is an array; events write scalars")
            events.append(check_event_target(event, v.type, v.causality, v.variability == "tunable", scenario.source))
        return System(scenario, instances, links, start_values, paths, tuple(events), notes, variable_maps)
    except BaseException:
        for instance in instances.values():
            instance.close()
        raise
