"""Full slip plant: contact model, load transfer, equations of motion."""

import math

import numpy as np
import pytest

from fuzzyslip_models.components import RobotPlant
from fuzzyslip_models.plant import PlantParams, SlipModel

P = PlantParams()
MODEL = SlipModel(P)


def longitudinal_force_ratio(slip):
    """F_x / N for pure driving slip at 0.3 m/s (all wheels equal, no yaw)."""
    v = 0.3
    spin = v / (1.0 - slip) / P.wheel_radius if slip < 1 else 0.0
    c = MODEL.contact(v, 0.0, 0.0, spin, spin)
    return c.force_long[0] / c.normal_force[0], c.slip_long[0]


def test_kiencke_peak_is_at_peak_slip():
    slips = np.linspace(0.01, 0.6, 400)
    ratios, measured = zip(*(longitudinal_force_ratio(s) for s in slips))
    best = int(np.argmax(ratios))
    assert measured[best] == pytest.approx(P.peak_slip, abs=0.003)
    assert max(ratios) == pytest.approx(P.peak_adhesion, rel=1e-4)


def test_no_force_at_zero_slip():
    spin = 0.3 / P.wheel_radius
    c = MODEL.contact(0.3, 0.0, 0.0, spin, spin)
    assert max(abs(f) for f in c.force_long + c.force_lat) < 1e-12


def random_velocity_states(n, seed=1):
    rng = np.random.default_rng(seed)
    return rng.uniform([-0.5, -0.2, -1.0, -8.0, -8.0], [0.5, 0.2, 1.0, 8.0, 8.0], size=(n, 5))


def test_force_never_exceeds_friction_circle():
    for state in random_velocity_states(500):
        c = MODEL.contact(*state)
        for fx, fy, n in zip(c.force_long, c.force_lat, c.normal_force):
            assert math.hypot(fx, fy) <= P.peak_adhesion * n * (1 + 1e-12) + 1e-12


def test_normal_loads_sum_to_weight_and_are_non_negative():
    for state in random_velocity_states(500, seed=2):
        c = MODEL.contact(*state)
        assert sum(c.normal_force) == pytest.approx(P.mass * P.gravity, rel=1e-12)
        assert min(c.normal_force) >= 0.0


def test_load_transfer_solve_is_consistent():
    """a_x, a_y returned equal sum(F)/m with the loads they imply (the algebraic loop is closed)."""
    for state in random_velocity_states(200, seed=3):
        c = MODEL.contact(*state)
        assert c.a_x == pytest.approx(sum(c.force_long) / P.mass, rel=1e-10, abs=1e-12)
        assert c.a_y == pytest.approx(sum(c.force_lat) / P.mass, rel=1e-10, abs=1e-12)


def test_lifting_wheel_is_clipped_to_zero_load():
    tall = SlipModel(PlantParams(cog_height=2.0))
    c = tall.contact(0.0, 0.0, 0.0, 50.0, 50.0)  # hard launch: strong pitch-up transfer
    assert min(c.normal_force) == 0.0
    assert sum(c.normal_force) == pytest.approx(tall.m * tall.p.gravity, rel=1e-12)


def simulate(torque_left, torque_right, seconds, h=1e-3, **start):
    plant = RobotPlant()
    for k, v in start.items():
        plant.set(k, v)
    plant.enter_initialization(0.0)
    plant.exit_initialization()
    plant.tau_left, plant.tau_right = torque_left, torque_right
    history = []
    for k in range(int(round(seconds / h))):
        plant.do_step(k * h, h)
        history.append((plant.x, plant.y, plant.phi, plant.v_x, plant.omega_wheel_left))
    return np.array(history)


def test_equal_torques_drive_straight_without_yaw():
    hist = simulate(1.0, 1.0, 2.0)
    assert hist[-1, 0] > 0.2
    assert np.max(np.abs(hist[:, 1])) < 1e-12
    assert np.max(np.abs(hist[:, 2])) < 1e-12


def test_zero_torque_coasts_to_a_stop_without_sign_chatter():
    plant = RobotPlant()
    plant.enter_initialization(0.0)
    spin = 0.3 / P.wheel_radius
    plant._state[3] = 0.3
    plant._state[6:8] = spin
    speeds, spins = [], []
    for k in range(4000):
        plant.do_step(k * 1e-3, 1e-3)
        speeds.append(plant.v_x)
        spins.append(plant.omega_wheel_left)
    speeds, spins = np.array(speeds), np.array(spins)
    assert abs(speeds[-1]) < 1e-3
    assert np.all(np.diff(speeds) <= 1e-12), "coasting speed must decrease monotonically"
    assert np.count_nonzero(np.diff(np.sign(spins[np.abs(spins) > 1e-9]))) == 0


def test_invalid_parameters_name_the_parameter():
    plant = RobotPlant()
    plant.set("mass_platform", -1.0)
    with pytest.raises(ValueError, match="mass_platform"):
        plant.enter_initialization(0.0)
    plant = RobotPlant()
    plant.set("track_width", 0.0)
    with pytest.raises(ValueError, match="track_width"):
        plant.enter_initialization(0.0)
    plant = RobotPlant()
    plant.set("substeps", 0)
    with pytest.raises(ValueError, match="substeps"):
        plant.enter_initialization(0.0)
