"""The paper's quality indices (fuzzyslip.paper.indices) on their own, against sums worked out by
hand, and the paper's table as the spec prints it."""

import math

import numpy as np

from fuzzyslip.models.controller_names import NAME as CONTROLLER_NAME
from fuzzyslip.paper.indices import (
    PAPER_TABLES,
    format_table,
    indices_from_signals,
    on_common_times,
    quality_indices,
    reference_signals,
    tracking_errors,
)


def test_rms_and_maxima_by_hand():
    indices = quality_indices([3.0, -4.0], [1.0, 1.0], [0.0, -2.0])
    assert indices == {
        "rmse": {"e_x": math.sqrt(12.5), "e_y": 1.0, "e_phi": math.sqrt(2.0)},
        "max": {"e_x": 4.0, "e_y": 1.0, "e_phi": 2.0},
        "samples": 2,
    }


def test_tracking_errors_are_reference_minus_pose():
    e_x, e_y, e_phi = tracking_errors(
        {"x_d": [1.0], "y_d": [2.0], "phi_d": [0.5]}, {"x": [0.5], "y": [3.0], "phi": [0.0]}
    )
    assert (e_x.tolist(), e_y.tolist(), e_phi.tolist()) == ([0.5], [-1.0], [0.5])


def test_the_start_point_is_left_out():
    times = [0.0, 0.1, 0.2]
    reference = {"x_d": [9.0, 1.0, 2.0], "y_d": [9.0, 0.0, 0.0], "phi_d": [9.0, 0.0, 0.0]}
    pose = {"x": [0.0, 0.0, 0.0], "y": [0.0, 0.0, 0.0], "phi": [0.0, 0.0, 0.0]}
    indices = indices_from_signals(times, reference, pose, 0.0)
    assert indices["samples"] == 2 and indices["max"]["e_x"] == 2.0
    assert indices["rmse"]["e_x"] == math.sqrt(2.5)
    later = indices_from_signals(times, reference, pose, 0.1)  # a run that starts at 0.1
    assert later["samples"] == 1 and later["max"]["e_x"] == 2.0


def test_common_times_pair_the_points_both_logged():
    times, pose, reference = on_common_times(
        [0.0, 0.1, 0.2, 0.3], {"x": [0.0, 1.0, 2.0, 3.0]}, [0.0, 0.2, 0.4], {"x_d": [5.0, 6.0, 7.0]}
    )
    assert times.tolist() == [0.0, 0.2]
    assert pose["x"].tolist() == [0.0, 2.0] and reference["x_d"].tolist() == [5.0, 6.0]


def test_the_composed_controller_tracks_its_own_reference_outputs():
    assert reference_signals("RobotPlant") == ("x_d", "y_d", "phi_d")
    assert reference_signals(None) == ("x_d", "y_d", "phi_d")
    assert reference_signals(CONTROLLER_NAME) == ("x_ref", "y_ref", "phi_ref")


def test_the_papers_table_is_the_specs():
    """controllers.md, "The paper's values to compare against"."""
    assert PAPER_TABLES == {
        1: {
            "rmse": {"e_x": 0.0101, "e_y": 0.005403, "e_phi": 0.01001},
            "max": {"e_x": 0.02004, "e_y": 0.01345, "e_phi": 0.01787},
        },
        2: {
            "rmse": {"e_x": 0.01324, "e_y": 0.009465, "e_phi": 0.01001},
            "max": {"e_x": 0.02278, "e_y": 0.02314, "e_phi": 0.04633},
        },
    }


def test_the_table_prints_this_run_and_the_papers_row():
    indices = quality_indices(np.array([0.01, -0.02]), np.array([0.001, 0.002]), np.array([0.5, 0.25]))
    text = format_table(indices, 1).splitlines()
    assert text[0].split() == [
        "rmse",
        "e_x",
        "rmse",
        "e_y",
        "rmse",
        "e_phi",
        "max",
        "e_x",
        "max",
        "e_y",
        "max",
        "e_phi",
    ]
    assert text[1].split() == [
        "this",
        "run",
        *(f"{indices[k][n]:.6g}" for k in ("rmse", "max") for n in ("e_x", "e_y", "e_phi")),
    ]
    assert text[2].split() == ["paper", "case", "1", "0.0101", "0.005403", "0.01001", "0.02004", "0.01345", "0.01787"]
    assert text[3] == "(2 samples; e_x, e_y in m, e_phi in rad)"
    assert len(format_table(indices).splitlines()) == 3  # without a case, no paper row
    assert len(format_table(indices, 7).splitlines()) == 3
