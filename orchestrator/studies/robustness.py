"""``fuzzyslip robustness --box``: both paper cases at the corners and the centre of the
plant-parameter box a user would sweep, in process. (``fuzzyslip robustness`` without
``--box`` is the sweep of the shipped design ``scenarios/robustness.toml``, docs/sweeps.md.)
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from fuzzyslip_models.components import PlantSettings

from ..cosim.errors import FuzzyslipError
from ..cosim.parallel import map_in_processes
from ..paper.indices import ERROR_NAMES
from ..paper.inprocess import run_in_process
from ..paper.scenarios import load_scenario

# The plant-parameter box (issue: a user sweeping tyre and load parameters): name, low, high.
# "mass_scale" scales every mass and the yaw inertia together (the spin inertia follows the
# wheel and belt masses); its centre is the geometric one, x1.
BOX = (
    ("peak_slip", 0.02, 0.5),
    ("peak_adhesion", 0.1, 1.2),
    ("lateral_friction_ratio", 0.0, 1.5),
    ("rolling_resistance", 0.0, 0.2),
    ("mass_scale", 0.5, 2.0),
)
SCALED_BY_MASS = ("mass_platform", "mass_wheel", "mass_belt", "yaw_inertia")
# Tracking counts as kept while position errors stay below 0.5 m and the heading error below 1 rad.
LOST_POSITION_M, LOST_HEADING_RAD = 0.5, 1.0


def _finite(result) -> bool:
    return all(np.isfinite(v).all() for v in result.signals.values())


def _tracking_kept(indices: dict) -> bool:
    worst = indices["max"]
    return max(worst["e_x"], worst["e_y"]) < LOST_POSITION_M and worst["e_phi"] < LOST_HEADING_RAD


def box_points() -> list[dict]:
    """The 32 corners of :data:`BOX` and its centre, as ``{parameter: value}``."""
    corners = [
        dict(zip((name for name, _, _ in BOX), values))
        for values in itertools.product(*((low, high) for _, low, high in BOX))
    ]
    centre = {name: (low * high) ** 0.5 if name == "mass_scale" else (low + high) / 2.0 for name, low, high in BOX}
    return corners + [centre]


def _box_run(task) -> dict:
    scenarios, case, point, stop_time = task
    base = load_scenario(Path(scenarios) / f"paper_case{case}.toml")
    start = base.instances["plant"].start
    overrides = [("plant", name, value) for name, value in point.items() if name != "mass_scale"]
    overrides += [
        ("plant", name, start.get(name, getattr(PlantSettings, name)) * point["mass_scale"]) for name in SCALED_BY_MASS
    ]
    scenario = base.with_overrides(stop_time=stop_time, start_values=overrides)
    row = {"case": case, **point}
    try:
        result = run_in_process(scenario)
    except FuzzyslipError as exc:
        return {**row, "outcome": "stopped", "message": str(exc)}
    if not _finite(result):
        return {**row, "outcome": "non-finite", "message": "a signal became non-finite"}
    indices = result.indices
    return {**row, "outcome": "tracks" if _tracking_kept(indices) else "lost", "indices": indices}


def parameter_box(
    scenarios: Path = Path("scenarios"),
    stop_time: float | None = None,
    workers: int | None = None,
    report=None,
    runs=None,
) -> list[dict]:
    """Both paper cases at every :func:`box_points` point, in process, on ``workers`` processes
    (``runs``: other ``(case, point)`` pairs instead).

    Each row has the point, ``case`` and ``outcome``: ``tracks``, ``lost`` (finite, but the
    errors passed the bounds above), ``stopped`` (the clear error, in ``message``) or
    ``non-finite`` (a fault: never expected).
    """
    if runs is None:
        runs = [(case, point) for case in (1, 2) for point in box_points()]
    tasks = [(str(scenarios), case, point, stop_time) for case, point in runs]
    if report:
        for line in box_header():
            report(line)
    rows = []
    for row in map_in_processes(_box_run, tasks, workers):
        rows.append(row)
        if report:
            report(format_box_row(row))
    return rows


def format_box_row(row: dict) -> str:
    point = " | ".join(f"{row[name]:g}" for name, _, _ in BOX)
    if "indices" in row:
        i = row["indices"]
        detail = " | ".join(f"{i[k][n]:.3g}" for k in ("rmse",) for n in ERROR_NAMES)
    else:
        detail = f"{row['message']} | |"
    return f"| {row['case']} | {point} | {row['outcome']} | {detail} |"


def box_header() -> list[str]:
    head = (
        "| case | "
        + " | ".join(name for name, _, _ in BOX)
        + " | outcome | "
        + " | ".join(f"RMSE {n}" for n in ERROR_NAMES)
        + " |"
    )
    return [head, "|" + "---|" * (len(BOX) + 5)]


def box_table(rows: list[dict]) -> str:
    return "\n".join(box_header() + [format_box_row(r) for r in rows])
