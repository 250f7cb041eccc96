"""The plant contract of interfaces.md, as code: what any plant FMU must offer to be swapped in."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .build import UNITS
from .errors import FuzzyslipError
from .fmu_info import load_model_description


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
) + tuple(Requirement(f"{kind}_{i}", "output", unit, f"{kind.replace('_', ' ')} of wheel {i}")
          for i in range(1, 5) for kind, unit in (("slip_long", "1"), ("slip_lat", "1"), ("normal_force", "N")))


def _base_exponents(md, unit_name: str):
    for unit in md.unitDefinitions:
        if unit.name == unit_name and unit.baseUnit is not None:
            b = unit.baseUnit
            if float(b.factor or 1.0) != 1.0 or float(b.offset or 0.0) != 0.0:
                return None
            return {k: int(getattr(b, k)) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                    if getattr(b, k, 0)}
    return None


def unit_matches(md, variable, expected: str) -> bool:
    """Same unit name, or a unit whose SI base exponents equal ours (factor 1, offset 0)."""
    unit = variable.unit or (variable.declaredType.unit if variable.declaredType is not None else None)
    if unit == expected:
        return True
    return unit is not None and _base_exponents(md, unit) == UNITS.get(expected)


@dataclass
class ContractReport:
    path: Path
    lines: list
    violations: list
    missing_optional: list

    @property
    def ok(self) -> bool:
        return not self.violations

    def text(self) -> str:
        status = "meets the plant contract" if self.ok else f"violates the plant contract ({len(self.violations)})"
        summary = [] if self.ok else ["violations: " + "; ".join(self.violations)]
        return "\n".join([f"{self.path}: {status}"] + self.lines + summary)


def check_requirement(md, req: Requirement):
    """None if met, else the reason."""
    variables = {v.name: v for v in md.modelVariables}
    v = variables.get(req.name)
    if v is None:
        return "missing"
    if v.causality != req.causality:
        return f"is an {v.causality}, must be an {req.causality}"
    if v.type != "Real":
        return f"is {v.type}, must be Real"
    if req.variability and v.variability != req.variability:
        return f"is {v.variability}, must be {req.variability}"
    if not unit_matches(md, v, req.unit):
        found = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        return f"has unit '{found or 'none'}', must be '{req.unit}'"
    return None


def check_plant(path: Path | str) -> ContractReport:
    """Check an FMU file against the plant contract (docs/plants.md)."""
    path = Path(path)
    md = load_model_description(path)
    lines, violations, missing_optional = [], [], []
    version_ok = md.fmiVersion == "2.0"
    cs_ok = md.coSimulation is not None
    lines.append(f"  FMI version {md.fmiVersion}: {'ok' if version_ok else 'must be 2.0'}")
    lines.append(f"  co-simulation: {'ok' if cs_ok else 'missing (model exchange only)'}")
    if not version_ok:
        violations.append(f"FMI version {md.fmiVersion}, must be 2.0")
    if not cs_ok:
        violations.append("no co-simulation interface")
    for req in REQUIRED:
        reason = check_requirement(md, req)
        lines.append(f"  required {req.causality:<9} {req.name:<12} [{req.unit}]: {'ok' if reason is None else reason}")
        if reason is not None:
            violations.append(f"'{req.name}' {reason}")
    offered = []
    for req in OPTIONAL:
        reason = check_requirement(md, req)
        if reason is None:
            offered.append(req.name)
        else:
            missing_optional.append(req.name)
            if reason != "missing":
                lines.append(f"  optional {req.causality:<9} {req.name:<12} [{req.unit}]: present but {reason}; "
                             f"it will be left unconnected")
    lines.append(f"  optional offered: {', '.join(offered) or 'none'}")
    return ContractReport(path, lines, violations, missing_optional)


def require_plant(path: Path | str, instance: str) -> ContractReport:
    """The orchestrator's check for the instance with role plant; raises on a violation."""
    report = check_plant(path)
    if not report.ok:
        raise FuzzyslipError(f"{path}: instance '{instance}' has role plant but violates the plant contract: "
                             + "; ".join(report.violations) + " (see fuzzyslip check-plant)")
    return report
