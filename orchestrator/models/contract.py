"""The plant contract of docs/plants.md, as code: what any plant FMU must offer to be swapped in."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..cosim.errors import FuzzyslipError, close_match_hint
from ..cosim.fmu_info import FMI_VERSIONS, is_float64, load_model_description, variable_unit
from ..cosim.system import VariableMap
from ..cosim.units import UNITS, SiUnit, UnitError, resolve_unit


@dataclass(frozen=True)
class Requirement:
    name: str
    causality: str
    unit: str
    meaning: str
    variability: str | None = None


REQUIRED = (
    Requirement("tau_left", "input", "N.m", "total drive torque of the left side"),
    Requirement("tau_right", "input", "N.m", "total drive torque of the right side"),
    Requirement("x", "output", "m", "x of point R in the world frame"),
    Requirement("y", "output", "m", "y of point R in the world frame"),
    Requirement("phi", "output", "rad", "heading, continuous"),
    Requirement("v_meas", "output", "m/s", "velocity fed back to the velocity controller"),
    Requirement("omega_meas", "output", "rad/s", "yaw rate fed back to the velocity controller"),
)
OPTIONAL = (
    Requirement("tau_dist_left", "input", "N.m", "disturbance torque, left"),
    Requirement("tau_dist_right", "input", "N.m", "disturbance torque, right"),
    Requirement("rolling_resistance", "parameter", "1", "rolling resistance (tunable)", "tunable"),
    Requirement("v_x", "output", "m/s", "true longitudinal body velocity"),
    Requirement("v_y", "output", "m/s", "true lateral body velocity"),
    Requirement("omega", "output", "rad/s", "true yaw rate"),
    Requirement("omega_wheel_left", "output", "rad/s", "left spin rate"),
    Requirement("omega_wheel_right", "output", "rad/s", "right spin rate"),
    Requirement("a_x", "output", "m/s2", "body acceleration, longitudinal"),
    Requirement("a_y", "output", "m/s2", "body acceleration, lateral"),
) + tuple(
    Requirement(f"{kind}_{i}", "output", unit, f"{kind.replace('_', ' ')} of wheel {i}")
    for i in range(1, 5)
    for kind, unit in (("slip_long", "1"), ("slip_lat", "1"), ("normal_force", "N"))
)


CONTRACT = {req.name: req for req in REQUIRED + OPTIONAL}


def _defined_unit(md, name: str) -> SiUnit | None:
    """The SI form the FMU's own UnitDefinitions give the unit ``name``, if any."""
    for unit in md.unitDefinitions:
        if unit.name == name and unit.baseUnit is not None:
            b = unit.baseUnit
            exponents = {k: int(getattr(b, k) or 0) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")}
            return SiUnit(
                tuple((k, e) for k, e in exponents.items() if e), float(b.factor or 1.0), float(b.offset or 0.0)
            )
    return None


def declared_unit(md, variable) -> tuple[str | None, SiUnit | None]:
    """A variable's unit name and its SI form from the FMU's UnitDefinitions (or pint)."""
    name = variable_unit(variable)
    if not name:
        return None, None
    return name, _defined_unit(md, name) or resolve_unit(name)


def resolve_plant_map(md, entries, path, warn=None) -> dict:
    """Check a plant map against the FMU's model description: contract name -> VariableMap.

    Every mistake is one :class:`FuzzyslipError` naming the map entry; ``warn`` receives a
    line for each variable without a unit anywhere (taken to be in the contract's unit).
    """
    variables = {v.name: v for v in md.modelVariables}
    mapped, used = {}, {}
    for entry in entries:
        where = entry.where
        requirement = CONTRACT.get(entry.ours)
        if requirement is None:
            raise FuzzyslipError(
                f"{where}: '{entry.ours}' is not a plant contract variable{close_match_hint(entry.ours, CONTRACT)}"
            )
        if entry.ours in mapped:
            raise FuzzyslipError(f"{where}: '{entry.ours}' is mapped twice")
        variable = variables.get(entry.theirs)
        if variable is None:
            raise FuzzyslipError(
                f"{where}: {path.name} has no variable '{entry.theirs}'{close_match_hint(entry.theirs, variables)}"
            )
        if variable.causality != requirement.causality:
            raise FuzzyslipError(
                f"{where}: '{entry.theirs}' is an {variable.causality} of {path.name}, but "
                f"'{entry.ours}' is an {requirement.causality} of the contract"
            )
        if not is_float64(variable):
            raise FuzzyslipError(
                f"{where}: '{entry.theirs}' is {variable.type}, the contract needs Real (FMI 2.0) or Float64 (FMI 3.0)"
            )
        if entry.theirs in used:
            raise FuzzyslipError(
                f"{where}: {path.name} variable '{entry.theirs}' is already mapped to '{used[entry.theirs]}'"
            )
        try:
            unit_name, unit = declared_unit(md, variable)
            if unit is None and entry.unit is not None:
                unit_name, unit = entry.unit, resolve_unit(entry.unit)
        except UnitError as exc:
            raise FuzzyslipError(f"{where}: {exc}") from None
        contract = resolve_unit(requirement.unit)
        if unit is None:
            if warn:
                warn(
                    f"warning: {where}: '{entry.theirs}' declares no unit and the map gives none; taken to be "
                    f"in the contract's unit '{requirement.unit}'"
                )
            unit_name, unit = requirement.unit, contract
        elif not unit.same_dimension(contract):
            raise FuzzyslipError(
                f"{where}: unit '{unit_name}' of '{entry.theirs}' is not compatible with "
                f"'{requirement.unit}' of '{entry.ours}'"
            )
        mapped[entry.ours] = VariableMap(
            entry.ours,
            entry.theirs,
            unit.factor / contract.factor,
            (unit.offset - contract.offset) / contract.factor,
            requirement.unit,
            unit_name,
        )
        used[entry.theirs] = entry.ours
    return mapped


def _base_exponents(md, unit_name: str):
    """SI base exponents of a unit the FMU defines with factor 1 and offset 0, else None."""
    si = _defined_unit(md, unit_name)
    if si is None or si.factor != 1.0 or si.offset != 0.0:
        return None
    return dict(si.exponents)


def unit_matches(md, variable, expected: str) -> bool:
    """Same unit name, or a unit whose SI base exponents equal ours (factor 1, offset 0)."""
    unit = variable_unit(variable)
    if unit == expected:
        return True
    return unit is not None and _base_exponents(md, unit) == UNITS.get(expected)


@dataclass
class ContractReport:
    path: Path
    lines: list
    violations: list
    missing_optional: list
    mapped: dict = field(default_factory=dict)  # contract name -> VariableMap

    @property
    def ok(self) -> bool:
        return not self.violations

    def text(self) -> str:
        status = "meets the plant contract" if self.ok else f"violates the plant contract ({len(self.violations)})"
        summary = [] if self.ok else ["violations: " + "; ".join(self.violations)]
        return "\n".join([f"{self.path}: {status}"] + self.lines + summary)


def check_requirement(md, req: Requirement, mapped: dict | None = None):
    """None if met, else the reason. A variable in ``mapped`` was checked by the map already."""
    variables = {v.name: v for v in md.modelVariables}
    if mapped and req.name in mapped:
        return None
    v = variables.get(req.name)
    if v is None:
        return "missing"
    if v.causality != req.causality:
        return f"is an {v.causality}, must be an {req.causality}"
    if not is_float64(v):
        return f"is {v.type}, must be Real (FMI 2.0) or Float64 (FMI 3.0)"
    if req.variability and v.variability != req.variability:
        return f"is {v.variability}, must be {req.variability}"
    if not unit_matches(md, v, req.unit):
        return f"has unit '{variable_unit(v) or 'none'}', must be '{req.unit}'"
    return None


def check_plant(path: Path | str, plant_map=(), warn=None) -> ContractReport:
    """Check an FMU file against the plant contract (docs/plants.md), through ``plant_map``
    (a sequence of :class:`MapEntry`) when the FMU uses other names or units."""
    path = Path(path)
    md = load_model_description(path)
    mapped = resolve_plant_map(md, plant_map, path, warn)
    lines, violations, missing_optional = [], [], []
    version_ok = md.fmiVersion in FMI_VERSIONS
    # co-simulation, or Model Exchange, which the engine integrates (docs/orchestrator.md)
    if md.coSimulation is not None:
        interface = "co-simulation: ok"
    elif md.modelExchange is not None:
        interface = "Model Exchange only: ok (integrated by fuzzyslip with CVODE)"
    else:
        interface = None
    lines.append(f"  FMI version {md.fmiVersion}: {'ok' if version_ok else 'must be 2.0 or 3.0'}")
    lines.append(f"  interface: {interface or 'neither co-simulation nor Model Exchange'}")
    if not version_ok:
        violations.append(f"FMI version {md.fmiVersion}, must be 2.0 or 3.0")
    if interface is None:
        violations.append("no co-simulation and no Model Exchange interface")

    def shown(req):
        if req.name not in mapped:
            return req.name
        m = mapped[req.name]
        return f"{req.name} = {m.theirs}" + (
            ""
            if (m.factor, m.offset) == (1.0, 0.0)
            else f" (x {m.factor:.6g}{f' + {m.offset:.6g}' if m.offset else ''})"
        )

    for req in REQUIRED:
        reason = check_requirement(md, req, mapped)
        lines.append(
            f"  required {req.causality:<9} {shown(req):<12} [{req.unit}]: {'ok' if reason is None else reason}"
        )
        if reason is not None:
            violations.append(f"'{req.name}' {reason}")
    offered = []
    for req in OPTIONAL:
        reason = check_requirement(md, req, mapped)
        if reason is None:
            offered.append(req.name)
        else:
            missing_optional.append(req.name)
            if reason != "missing":
                lines.append(
                    f"  optional {req.causality:<9} {req.name:<12} [{req.unit}]: present but {reason}; "
                    f"it will be left unconnected"
                )
    lines.append(f"  optional offered: {', '.join(offered) or 'none'}")
    return ContractReport(path, lines, violations, missing_optional, mapped)


def require_plant(path: Path | str, instance: str, plant_map=(), warn=None) -> ContractReport:
    """The orchestrator's check for the instance with role plant; raises on a violation."""
    report = check_plant(path, plant_map, warn)
    if not report.ok:
        raise FuzzyslipError(
            f"{path}: instance '{instance}' has role plant but violates the plant contract: "
            + "; ".join(report.violations)
            + " (see fuzzyslip check-plant)"
        )
    return report
