"""ROS2 at the 1 ms communication step against a scipy Radau reference (rtol 1e-9)."""

import numpy as np
import pytest
from conftest import SCENARIOS

from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.scenarios import load_scenario
from fuzzyslip_models.components import COMPONENTS, RobotPlant
from fuzzyslip_models.integrate import Ros2
from fuzzyslip_models.reference import RadauRobotPlant

POSE_TOLERANCE_M = 1e-4  # measured: about 1e-6 m over the paper run (docs/model.md)


def test_ros2_is_second_order_on_a_stiff_linear_problem():
    a = np.array([[-1000.0, 1.0], [0.0, -0.5]])
    exact = None
    errors = []
    for h in (0.02, 0.01, 0.005):
        y = np.array([1.0, 1.0])
        integ = Ros2((0, 1))
        for _ in range(int(round(1.0 / h))):
            y = integ.step(lambda v: a @ v, y, h)
        if exact is None:
            from scipy.linalg import expm

            exact = expm(a) @ np.array([1.0, 1.0])
        errors.append(abs(y[1] - exact[1]))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.15)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.15)


def test_chatter_free_at_1ms_from_rest():
    """From rest, the slip dynamics are stiffest (tau ~ 40 us): no oscillation of the slip."""
    plant = RobotPlant()
    plant.enter_initialization(0.0)
    plant.tau_left = plant.tau_right = 2.0
    slips = []
    for k in range(300):
        plant.do_step(k * 1e-3, 1e-3)
        slips.append(plant.slip_long_3)
    increments = np.diff(slips)
    significant = increments[np.abs(increments) > 1e-9]
    # One rise, a smooth settle, and one blip where the rim speed crosses v_eps (the kink of
    # the slip denominator); chattering would flip the sign at nearly every step.
    assert np.count_nonzero(np.diff(np.sign(significant))) <= 3
    assert 0.0 < slips[-1] < 0.05


@pytest.fixture(scope="module")
def paper_runs():
    """The paper run's first 15 s (the start from rest, the arc from 6 to 14 s, the rolling
    resistance's step at 12 s): the reference costs a second of Radau per 125 ms simulated, and
    ``fuzzyslip bench`` compares the whole run (docs/model.md)."""
    scenario = load_scenario(SCENARIOS / "paper_case1.toml").with_overrides(stop_time=15.0)
    ros2 = run_in_process(scenario)
    radau = run_in_process(scenario, {**COMPONENTS, "RobotPlant": RadauRobotPlant})
    return ros2, radau


def test_paper_run_pose_matches_radau_reference(paper_runs):
    ros2, radau = paper_runs
    dx = ros2.signals["plant.x"] - radau.signals["plant.x"]
    dy = ros2.signals["plant.y"] - radau.signals["plant.y"]
    position_error = np.hypot(dx, dy)
    heading_error = np.abs(ros2.signals["plant.phi"] - radau.signals["plant.phi"])
    print(
        f"ROS2 vs Radau over the paper run's first 15 s: max position error {position_error.max():.3e} m, "
        f"final {position_error[-1]:.3e} m, max heading error {heading_error.max():.3e} rad"
    )
    assert position_error.max() < POSE_TOLERANCE_M
    assert heading_error.max() < 10 * POSE_TOLERANCE_M
    assert np.max(np.abs(ros2.signals["plant.v_x"] - radau.signals["plant.v_x"])) < 1e-4
