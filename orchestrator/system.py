"""System structure: what is connected (libcosim's "system"), resolved once before a run.

Loads every instance's FMU through fmpy, checks start values, connections and event
targets against the model descriptions, and resolves value references by name. Nothing
here steps or writes FMU values.
"""
from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .build import DEFAULT_FMU_DIR, MODEL_NAMES, build_fmus
from .contract import require_plant
from .errors import FuzzyslipError, close_match_hint
from .fmu import FmuInstance
from .fmu_info import variable_unit
from .scenario import Scenario, check_event_target, check_start_value


@dataclass
class Link:
    """One resolved connection: source output -> target input (same FMI type)."""

    source: FmuInstance
    source_variable: object
    target: FmuInstance
    target_variable: object
    text: str
    factor: float = 1.0
    offset: float = 0.0


@dataclass
class System:
    scenario: Scenario
    instances: dict                     # name -> FmuInstance, in stepping order
    links: list
    start_values: dict                  # name -> list of (variable name, value)
    fmu_paths: dict = field(default_factory=dict)
    events: tuple = ()
    notes: list = field(default_factory=list)  # what a plant substitution left out
    plant_map: dict = field(default_factory=dict)  # contract name -> contract.MappedVariable

    def close(self) -> None:
        for instance in self.instances.values():
            instance.close()


def resolve_fmu_paths(scenario: Scenario, fmu_dir: Path = DEFAULT_FMU_DIR, report=None) -> dict:
    """Instance name -> FMU file; our models are built into ``fmu_dir`` if missing or stale."""
    paths, needed = {}, []
    for name, spec in scenario.instances.items():
        if spec.model is not None:
            if spec.model not in MODEL_NAMES:
                raise FuzzyslipError(f"{scenario.source}: [instances.{name}].model = {spec.model!r} is not one of "
                                     f"{', '.join(MODEL_NAMES)}{close_match_hint(spec.model, MODEL_NAMES)}")
            needed.append(spec.model)
        else:
            if not spec.fmu.exists():
                raise FuzzyslipError(f"{scenario.source}: [instances.{name}].fmu: file not found: {spec.fmu}")
            paths[name] = spec.fmu
    if needed:
        built = build_fmus(fmu_dir, sorted(set(needed)), report=report)
        for name, spec in scenario.instances.items():
            if spec.model is not None:
                paths[name] = built[spec.model]
    return paths


def build_system(scenario: Scenario, extract_root: Path, fmu_dir: Path = DEFAULT_FMU_DIR, report=None) -> System:
    """Load and check everything the scenario names; on error every loaded instance is released."""
    paths = resolve_fmu_paths(scenario, fmu_dir, report)
    instances = {}
    notes = []
    try:
        for name in scenario.order:
            instances[name] = FmuInstance(name, paths[name], extract_root)
        plant = scenario.role("plant")
        mapped = {}
        if plant is not None:
            mapped = require_plant(paths[plant], plant, scenario.instances[plant].plant_map,
                                   warn=lambda line: print(line, file=sys.stderr)).mapped
        # After a plant substitution, what the new plant does not offer is left out, not an error.
        lenient = plant if scenario.plant_substituted else None

        def fmu_name(inst: str, var: str) -> str:
            """The FMU's own name of ``inst.var`` (a mapped plant calls it differently)."""
            return mapped[var].theirs if inst == plant and var in mapped else var

        def offered(inst: str, var: str, what: str) -> bool:
            if inst == lenient and fmu_name(inst, var) not in instances[inst].variables:
                notes.append(f"{what}: '{inst}.{var}' left out, the substituted plant "
                             f"({paths[inst].name}) does not offer it")
                return False
            return True

        start_values = {}
        from_command_line = dict(scenario.overrides)
        for name, spec in scenario.instances.items():
            checked = []
            for var, value in spec.start.items():
                where = (f"--set {name}.{var}={value}" if f"{name}.{var}" in from_command_line
                         else f"{scenario.source}: [instances.{name}.start]")
                if not offered(name, var, "start value"):
                    continue
                variable = instances[name].variable(fmu_name(name, var), where)
                value = check_start_value(var, variable.type, variable.causality, value, where)
                if name == plant and var in mapped:
                    value = mapped[var].to_theirs(value)
                checked.append((variable.name, value))
            start_values[name] = checked
        links = []
        for c in scenario.connections:
            if not (offered(c.source, c.source_variable, f"connection '{c}'")
                    and offered(c.target, c.target_variable, f"connection '{c}'")):
                continue
            where = f"{scenario.source}: connection '{c}'"
            src = instances[c.source].variable(fmu_name(c.source, c.source_variable), where)
            dst = instances[c.target].variable(fmu_name(c.target, c.target_variable), where)
            for inst, v, wanted in ((c.source, src, "output"), (c.target, dst, "input")):
                if v.causality != wanted:
                    raise FuzzyslipError(f"{where}: '{inst}.{v.name}' is an {v.causality}, a connection must go "
                                         f"from an output to an input")
            if src.type != dst.type:
                raise FuzzyslipError(f"{where}: types differ ({src.type} -> {dst.type})")
            factor, offset = c.factor, c.offset
            through_map = False
            if c.source == plant and c.source_variable in mapped:  # ours = f theirs + o, then the link
                m = mapped[c.source_variable]
                factor, offset, through_map = factor * m.factor, factor * m.offset + offset, True
            if c.target == plant and c.target_variable in mapped:  # theirs = (ours - o) / f
                m = mapped[c.target_variable]
                factor, offset, through_map = factor / m.factor, (offset - m.offset) / m.factor, True
            src_unit, dst_unit = variable_unit(src) or "", variable_unit(dst) or ""
            if src_unit != dst_unit and not (c.transformed or through_map):
                raise FuzzyslipError(f"{where}: units differ ('{src_unit or 'none'}' -> '{dst_unit or 'none'}'); "
                                     f"connect variables of the same unit")
            links.append(Link(instances[c.source], src, instances[c.target], dst, str(c), factor, offset))
        events = []
        for event in scenario.events:
            if not offered(event.instance, event.variable, f"event at t = {event.time}"):
                continue
            if event.instance == plant and event.variable in mapped:
                m = mapped[event.variable]
                value = event.value / m.factor if event.action == "bias" else m.to_theirs(event.value)
                event = dataclasses.replace(event, variable=m.theirs, value=value)
            events.append(event)
            where = f"{scenario.source}: event at t = {event.time}"
            v = instances[event.instance].variable(event.variable, where)
            check_event_target(event, v.type, v.causality, v.variability == "tunable", scenario.source)
        return System(scenario, instances, links, start_values, paths, tuple(events), notes, mapped)
    except BaseException:
        for instance in instances.values():
            instance.close()
        raise
