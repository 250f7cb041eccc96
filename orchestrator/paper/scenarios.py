"""The paper's scenarios: the engine's scenario format (:mod:`fuzzyslip.cosim.scenario`) read
with our catalogue (:mod:`fuzzyslip.models.catalogue`), the shipped files, plant swaps and
``[report].paper_case``, which of the paper's tables a run is compared with.
"""

from __future__ import annotations

from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.scenario import Scenario
from ..cosim.scenario_reader import load_scenario as load_any_scenario
from ..cosim.scenario_reader import scenario_from_dict
from ..models.catalogue import CATALOGUE
from .shipped import shipped_scenarios


def resolve_scenario_path(path: str | Path) -> Path:
    """``path`` itself, or for a bare name that is no file here (``paper_case1``,
    ``paper_case2.toml``) the shipped scenario of that name."""
    source = Path(path)
    if source.exists() or source.parent != Path("."):
        return source
    shipped = shipped_scenarios() / (source.name if source.suffix == ".toml" else f"{source.name}.toml")
    return shipped if shipped.exists() else source


def file_named_in(source: Path, text, where: str = "a file name") -> Path:
    """A file a study file (a sweep design, a calibration) names: relative to ``source``'s
    folder; a bare name that is no file there is a shipped scenario's (``paper_case1.toml``).
    ``where`` names the key in the error when ``text`` is no file name."""
    if not isinstance(text, str) or not text or "\x00" in text:
        raise FuzzyslipError(f"{source}: {where} must be a file name (a string), got {text!r}")
    path = source.parent / text
    return path if path.exists() or Path(text).parent != Path(".") else Path(text)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (or a shipped scenario by name, :func:`resolve_scenario_path`)
    with our models and roles; raises :class:`FuzzyslipError` with a one-line message."""
    source = resolve_scenario_path(path)
    if source.suffix.lower() == ".fmu" and not source.is_dir():
        raise FuzzyslipError(
            f"{source}: is an FMU, not a scenario: name it in a scenario's [instances] "
            f"(docs/scenarios.md) or swap it in as the plant with --plant"
        )
    return _checked(load_any_scenario(source, CATALOGUE))


def scenario_from_data(data: dict, source: Path) -> Scenario:
    """A scenario from the tables a scenario file holds (``data``, as :mod:`tomllib` reads it),
    with the same checks as :func:`load_scenario`; ``source`` names it in messages and is the
    folder relative FMU paths start from."""
    return _checked(scenario_from_dict(data, source, CATALOGUE))


def _checked(scenario: Scenario) -> Scenario:
    """The paper layer's checks on top of the engine's: maps only on the plant, ``[report].paper_case``."""
    for spec in scenario.instances.values():
        if spec.variable_map and spec.role != "plant":
            raise FuzzyslipError(
                f"{scenario.source}: [instances.{spec.name}].map applies to an FMU file with role plant"
            )
    paper_case(scenario)
    return scenario


def with_plant(scenario: Scenario, plant: str, where: str = "--plant", plant_map=()) -> Scenario:
    """Copy whose plant-role instance runs ``plant``: one of our models or an FMU file, whose
    variables may have other names and units (``plant_map``: MapEntry); docs/plants.md."""
    return scenario.with_role_model("plant", plant, where, plant_map)


def paper_case(scenario: Scenario) -> int | None:
    """``[report].paper_case``: the paper table (1 or 2) a run of ``scenario`` compares with."""
    case = scenario.report.get("paper_case")
    if case is not None and (isinstance(case, bool) or not isinstance(case, int)):
        raise FuzzyslipError(f"{scenario.source}: [report].paper_case must be of type int, got {case!r}")
    return case


def plant_substituted(scenario: Scenario) -> bool:
    """Whether the plant-role instance runs another model than the scenario file named."""
    return scenario.role("plant") in scenario.substituted
