"""Kinematic controller (eq. 5-6) and adaptive fuzzy controller (eq. 12-35)."""

import math

import numpy as np
import pytest

from fuzzyslip_models.components import AdaptiveFuzzyController, KinematicController
from fuzzyslip_models.fuzzy import MembershipGrid, generalised_to_torque
from fuzzyslip_models.kinematic import KinematicGains, tracking_errors, velocity_command, wrap_angle


def test_zero_error_returns_the_desired_velocities():
    e = tracking_errors((1.0, 2.0, 0.7), (1.0, 2.0, 0.7))
    assert velocity_command(e, 0.3, -0.2, KinematicGains()) == (0.3, -0.2)


def test_robot_frame_errors_rotate_world_errors():
    e = tracking_errors((0.0, 0.0, math.pi / 2), (0.0, 1.0, math.pi / 2))
    assert (e.e_F, e.e_L) == pytest.approx((1.0, 0.0), abs=1e-15)
    assert wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_eq6_gains():
    e = tracking_errors((0.0, 0.0, 0.0), (0.01, 0.02, 0.05))
    v, om = velocity_command(e, 0.3, 0.1, KinematicGains(10, 15, 5))
    assert v == pytest.approx(10 * 0.01 + 0.3 * math.cos(0.05))
    assert om == pytest.approx(0.1 + 15 * 0.02 * 0.3 + 5 * 0.3 * math.sin(0.05))


def test_kinematic_component_derivative_output():
    k = KinematicController()
    k.enter_initialization(0.0)
    k.v_d = 0.3
    k.exit_initialization()
    assert k.v_cmd == 0.3 and k.v_cmd_dot == 0.0
    k.v_d = 0.31
    k.do_step(0.0, 0.001)
    assert k.v_cmd_dot == pytest.approx(10.0)


def test_fuzzy_basis_functions_are_a_partition_of_unity():
    grid = MembershipGrid(((0.0, 0.2, 0.4), (-0.4, 0.0, 0.4)), ((0.2,) * 3, (0.4,) * 3))
    rng = np.random.default_rng(0)
    for x in rng.uniform([-1, -2], [1, 2], size=(200, 2)):
        p = grid.basis(x)
        assert p.shape == (9,)
        assert p.sum() == pytest.approx(1.0, abs=1e-14)
        assert np.all(p >= 0)
    far = grid.basis((50.0, -80.0))
    assert far.sum() == pytest.approx(1.0) and np.all(np.isfinite(far))


def test_basis_peaks_at_the_rule_centre():
    grid = MembershipGrid(((0.0, 0.2, 0.4), (-0.4, 0.0, 0.4)), ((0.2,) * 3, (0.4,) * 3))
    for j, centre in enumerate(grid.rule_centres()):
        assert int(np.argmax(grid.basis(centre))) == j


def test_consistent_mapping_inverts_j_transpose():
    r, w = 0.0965, 0.386
    tl, tr = generalised_to_torque(2.0, 0.3, "consistent", r, w)
    assert (tl + tr) / r == pytest.approx(2.0)
    assert (w / 2) * (tr - tl) / r == pytest.approx(0.3)


def make_controller(**settings):
    c = AdaptiveFuzzyController()
    for k, v in settings.items():
        c.set(k, v)
    c.enter_initialization(0.0)
    c.exit_initialization()
    return c


def test_torque_is_the_sum_of_its_parts():
    c = make_controller()
    c.v_cmd, c.omega_cmd, c.v_meas, c.omega_meas = 0.3, -0.2, 0.25, -0.1
    for k in range(50):
        c.do_step(k * 1e-3, 1e-3)
    assert c.tau_left == pytest.approx(c.tau_fuzzy_left + c.tau_p_left + c.tau_robust_left)
    assert c.tau_right == pytest.approx(c.tau_fuzzy_right + c.tau_p_right + c.tau_robust_right)
    assert c.tau_p_left == pytest.approx(20 * 0.05)
    assert c.gamma_norm > 0


def test_switches_remove_their_parts():
    c = make_controller(compensation=False, robust=False)
    c.v_cmd, c.v_meas = 0.3, 0.2
    for k in range(20):
        c.do_step(k * 1e-3, 1e-3)
    assert c.tau_fuzzy_left == 0.0 and c.tau_robust_left == 0.0 and c.gamma_norm == 0.0
    assert c.tau_left == pytest.approx(20 * 0.1)


def test_robust_term_has_a_boundary_layer():
    c = make_controller(compensation=False)
    c.v_cmd, c.v_meas = 0.001, 0.0
    c.do_step(0.0, 1e-3)
    assert c.tau_robust_left == pytest.approx(0.1 * 0.001 / 0.01)
    c.v_cmd = 1.0
    c.do_step(1e-3, 1e-3)
    assert c.tau_robust_left == pytest.approx(0.1)


def test_adaptation_reduces_velocity_error_under_unknown_load():
    """First-order velocity plant M u' = tau - f_load: the fuzzy part learns f_load."""

    def run(compensation):
        c = make_controller(compensation=compensation, robust=False)
        u, h, mass, load = 0.0, 1e-3, 0.5, 1.5
        errors = []
        for k in range(8000):
            c.v_cmd, c.v_meas = 0.3, u
            c.do_step(k * h, h)
            u += h * (c.tau_left - load) / mass
            errors.append(abs(0.3 - u))
        return np.mean(errors[-2000:])

    adaptive, proportional = run(True), run(False)
    assert proportional == pytest.approx(1.5 / 20, rel=0.02)  # P leaves e = load / k_p
    assert adaptive < 0.1 * proportional


def test_gamma_hat_survives_state_round_trip():
    c = make_controller()
    c.v_cmd, c.omega_cmd, c.v_meas, c.omega_meas = 0.3, -0.2, 0.25, -0.1
    for k in range(30):
        c.do_step(k * 1e-3, 1e-3)
    saved = c.get_state()
    first = []
    for k in range(30, 60):
        c.do_step(k * 1e-3, 1e-3)
        first.append((c.tau_left, c.tau_right, c.gamma_norm))
    c.set_state(saved)
    second = []
    for k in range(30, 60):
        c.do_step(k * 1e-3, 1e-3)
        second.append((c.tau_left, c.tau_right, c.gamma_norm))
    assert first == second
    assert not np.shares_memory(saved["_law"].gamma_hat, c._law.gamma_hat)


@pytest.mark.parametrize(
    "name, value, fragment",
    [
        ("centres_v", "", "centres_v"),
        ("widths_v", "0.2 0.2", "widths_v"),
        ("widths_omega", "0.4 0 0.4", "widths_omega"),
        ("torque_mapping", "diagonal", "torque_mapping"),
        ("boundary_layer", 0.0, "boundary_layer"),
        ("k_p_v", -1.0, "k_p_v"),
        ("gamma_v", float("nan"), "gamma_v"),
        ("centres_omega", "a b", "centres_omega"),
    ],
)
def test_invalid_fuzzy_parameters_name_the_parameter(name, value, fragment):
    c = AdaptiveFuzzyController()
    c.set(name, value)
    with pytest.raises(ValueError, match=fragment):
        c.enter_initialization(0.0)


def test_premise_with_command_derivative_has_81_rules():
    c = make_controller(use_command_derivative=True)
    assert c._law.gamma_hat.shape == (81, 2)
