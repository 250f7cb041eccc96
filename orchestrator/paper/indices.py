"""The paper's quality indices (section 6): RMSE and maximum of e_x, e_y, e_phi."""

from __future__ import annotations

import numpy as np

from ..models.controller_names import NAME as CONTROLLER_NAME
from ..models.controller_names import REFERENCE_OUTPUTS

ERROR_NAMES = ("e_x", "e_y", "e_phi")
POSE_SIGNALS = ("x", "y", "phi")  # of the plant role
REFERENCE_SIGNALS = ("x_d", "y_d", "phi_d")  # of the trajectory role, by our components' names


def reference_signals(model_name: str | None) -> tuple[str, ...]:
    """The trajectory role's outputs the indices compare with the pose: x_d, y_d, phi_d, or
    for the composed controller (whose x_d ... are its external reference inputs) the
    reference it tracks, x_ref, y_ref, phi_ref."""
    if model_name == CONTROLLER_NAME:
        return tuple(REFERENCE_OUTPUTS[name] for name in REFERENCE_SIGNALS)
    return REFERENCE_SIGNALS


PAPER_TABLES = {
    1: {
        "rmse": {"e_x": 0.0101, "e_y": 0.005403, "e_phi": 0.01001},
        "max": {"e_x": 0.02004, "e_y": 0.01345, "e_phi": 0.01787},
    },
    2: {
        "rmse": {"e_x": 0.01324, "e_y": 0.009465, "e_phi": 0.01001},
        "max": {"e_x": 0.02278, "e_y": 0.02314, "e_phi": 0.04633},
    },
}


def quality_indices(e_x, e_y, e_phi) -> dict:
    """``{"rmse": {...}, "max": {...}, "samples": n}`` over all samples given.

    Parameters
    ----------
    e_x, e_y : array_like
        Position errors x_d - x, y_d - y [m].
    e_phi : array_like
        Heading error phi_d - phi [rad].
    """
    errors = {name: np.asarray(e, dtype=float) for name, e in zip(ERROR_NAMES, (e_x, e_y, e_phi))}
    return {
        "rmse": {name: float(np.sqrt(np.mean(e**2))) for name, e in errors.items()},
        "max": {name: float(np.max(np.abs(e))) for name, e in errors.items()},
        "samples": int(errors["e_x"].size),
    }


def on_common_times(pose_times, pose: dict, reference_times, reference: dict) -> tuple:
    """``(times, pose, reference)`` at the times both the plant and the trajectory logged (all of
    them, unless one of the two runs at its own, slower step)."""
    times, at_pose, at_reference = np.intersect1d(pose_times, reference_times, assume_unique=True, return_indices=True)
    return (
        times,
        {name: np.asarray(values)[at_pose] for name, values in pose.items()},
        {name: np.asarray(values)[at_reference] for name, values in reference.items()},
    )


def tracking_errors(reference: dict, pose: dict) -> tuple:
    """``(e_x, e_y, e_phi)``: the reference (x_d, y_d, phi_d) minus the pose (x, y, phi) [m, m, rad]."""
    return tuple(np.asarray(reference[r]) - np.asarray(pose[p]) for r, p in zip(REFERENCE_SIGNALS, POSE_SIGNALS))


def indices_from_signals(times, reference: dict, pose: dict, start_time: float) -> dict:
    """Indices from logged trajectory outputs (x_d, y_d, phi_d) and plant outputs (x, y, phi).

    Samples are the logged communication points after the start (k = 1..n, as the paper's
    sum over n samples); the start point, where the error is zero by construction, is left out.
    """
    keep = np.asarray(times) > start_time
    return quality_indices(
        *tracking_errors(
            {name: np.asarray(values)[keep] for name, values in reference.items()},
            {name: np.asarray(values)[keep] for name, values in pose.items()},
        )
    )


def format_table(indices: dict, paper_case: int | None = None) -> str:
    """Plain-text table of the six indices, with the paper's row when a case is given."""
    header = f"{'':<14}" + "".join(f"{f'{k} {n}':>14}" for k in ("rmse", "max") for n in ERROR_NAMES)

    def row(label, values):
        return f"{label:<14}" + "".join(f"{values[k][n]:>14.6g}" for k in ("rmse", "max") for n in ERROR_NAMES)

    lines = [header, row("this run", indices)]
    if paper_case in PAPER_TABLES:
        lines.append(row(f"paper case {paper_case}", PAPER_TABLES[paper_case]))
    lines.append(f"({indices['samples']} samples; e_x, e_y in m, e_phi in rad)")
    return "\n".join(lines)
