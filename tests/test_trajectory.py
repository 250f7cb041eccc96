"""Reference trajectories: the paper path's check values and the other shapes."""

import math

import numpy as np
import pytest

from fuzzyslip_models.components import ReferenceTrajectory
from fuzzyslip_models.trajectory import (
    KNOT_SPACING,
    KNOT_WINDOW,
    TABLES_KEPT,
    TrajectoryParams,
    desired_wheel_speeds,
    make_path,
)

CHECKS = [  # controllers.md section 1
    (2.5, 0.375, 0.0, 0.0),
    (6.0, 1.425, 0.0, 0.0),
    (6.5, 1.57496, -0.00233, -0.05236),
    (12.0, 2.83725, -0.91944, -1.20428),
    (14.0, 2.93276, -1.50776, -math.pi / 2),
    (23.0, 2.93276, -3.83276, -math.pi / 2),
]


@pytest.mark.parametrize("t, x, y, phi", CHECKS)
def test_paper_path_check_values(t, x, y, phi):
    xd, yd, phid, _, _ = make_path(TrajectoryParams()).sample(t)
    assert (xd, yd, phid) == pytest.approx((x, y, phi), abs=1e-4)


def test_paper_path_length_and_wheel_speeds():
    path = make_path(TrajectoryParams())
    t = np.linspace(0, 23, 23001)
    assert np.trapezoid(path.v(t), t) == pytest.approx(6.15, abs=5e-3)
    assert desired_wheel_speeds(0.3, 0.0, 0.386, 0.0965)[0] == pytest.approx(3.109, abs=1e-3)
    left, right = desired_wheel_speeds(0.3, -math.pi / 15, 0.386, 0.0965)
    assert (left, right) == pytest.approx((3.528, 2.690), abs=1e-3)


def test_position_is_the_integral_of_eq4():
    """x_d, y_d from quadrature agree with a fine trapezoid integration of v cos(phi)."""
    path = make_path(TrajectoryParams())
    t = np.linspace(0, 23, 230001)
    v, phi = path.v(t), path.phi(t)
    x = np.trapezoid(v * np.cos(phi), t)
    y = np.trapezoid(v * np.sin(phi), t)
    assert path.position(23.0) == pytest.approx((x, y), abs=1e-8)


@pytest.mark.parametrize("shape", ["paper", "straight", "circle", "figure_eight"])
def test_the_tabulated_increments_equal_the_quadrature_to_rounding(shape):
    """Between knots the position comes from each interval's Chebyshev table: at every 1 ms
    sample (and between samples) it equals the Gauss-Legendre quadrature from the knot."""
    path = make_path(TrajectoryParams(shape=shape))
    times = np.concatenate([np.arange(23001) * 0.001, np.linspace(0.0, 23.0, 4001) + 1.234e-4])
    worst = 0.0
    for t in times.tolist():
        x, y = path.position(t)
        k = int(t / KNOT_SPACING)
        dx, dy = path._xy_increments(k * KNOT_SPACING, np.array([t]))
        xa, ya = path._knot(k)
        worst = max(worst, abs(x - (xa + dx[0])), abs(y - (ya + dy[0])))
    assert worst < 1e-14
    assert len(path._tables) <= TABLES_KEPT  # the tables of the latest intervals only


def test_a_long_path_keeps_a_window_of_knots_and_a_rollback_gives_the_same_bits():
    """500 s of figure eight (10 000 knots, past twice the window): memory stays at the window
    of knots; a time before the window (a rollback of minutes) integrates the knots again from
    the start, to the same bits."""
    params = TrajectoryParams(shape="figure_eight", brake_start=499.0)
    path = make_path(params)
    times = [0.5, 100.0, 300.0, 450.0, 500.0 - 1e-3]
    forward = [path.position(t) for t in times]
    assert len(path._knots) <= 2 * KNOT_WINDOW and path._first > 0
    assert path.position(0.5) == forward[0]  # before the window: again from the start
    assert path._first == 0
    fresh = make_path(params)
    assert [fresh.position(t) for t in reversed(times)][::-1] == forward


def test_heading_rate_is_omega():
    path = make_path(TrajectoryParams())
    t = np.linspace(5.9, 14.1, 821)
    numeric = np.gradient(path.phi(t), t)
    assert np.max(np.abs(numeric - path.omega(t))) < 1e-3


def test_figure_eight_is_two_opposite_full_turns():
    lap = 2 * math.pi / (math.pi / 15) + 0.5
    p = TrajectoryParams(shape="figure_eight", brake_start=2.5 + 2 * lap)
    path = make_path(p)
    radius = p.speed / p.yaw_rate
    _, _, phi_mid, _, _ = path.sample(2.5 + lap)
    _, y_top, _, _, _ = path.sample(2.5 + lap / 2)
    _, y_bottom, _, _, _ = path.sample(2.5 + 1.5 * lap)
    assert phi_mid == pytest.approx(2 * math.pi, abs=1e-12)
    assert path.sample(p.brake_start)[2] == pytest.approx(0.0, abs=1e-12)
    assert y_top == pytest.approx(2 * radius, abs=0.01)
    assert y_bottom == pytest.approx(-2 * radius, abs=0.01)
    x0, y0 = path.position(p.accel_time)
    x1, y1 = path.position(p.brake_start)
    # each of the two ramp pairs shifts the crossing by speed * ramp_time along x
    assert math.hypot(x1 - x0, y1 - y0) == pytest.approx(2 * p.speed * p.ramp_time, abs=1e-3)
    assert path.sample(p.brake_start + p.brake_time + 1)[3] == 0.0


def test_circle_has_constant_radius():
    p = TrajectoryParams(shape="circle", clockwise=False, brake_start=40.0)
    path = make_path(p)
    pts = np.array([path.position(t) for t in np.linspace(5, 35, 61)])
    centre = pts.mean(axis=0)
    radii = np.hypot(*(pts - centre).T)
    assert radii.std() < 0.02 * radii.mean()
    assert radii.mean() == pytest.approx(p.speed / p.yaw_rate, rel=0.05)


def test_straight_line_keeps_heading():
    path = make_path(TrajectoryParams(shape="straight", phi0=0.3))
    x, y, phi, v, om = path.sample(10.0)
    assert phi == 0.3 and om == 0.0
    assert math.atan2(y, x) == pytest.approx(0.3, abs=1e-12)


def test_csv_path(tmp_path):
    t = np.linspace(0, 10, 101)
    rows = ["t,x,y"] + [f"{ti},{0.2 * ti},{0.5 * math.sin(0.3 * ti)}" for ti in t]
    csv_file = tmp_path / "path.csv"
    csv_file.write_text("\n".join(rows))
    traj = ReferenceTrajectory()
    traj.set("shape", "csv")
    traj.set("csv_file", str(csv_file))
    traj.enter_initialization(0.0)
    traj.do_step(4.999, 0.001)
    assert traj.x_d == pytest.approx(1.0, abs=1e-9)
    assert traj.y_d == pytest.approx(0.5 * math.sin(1.5), abs=1e-5)
    expected_v = math.hypot(0.2, 0.15 * math.cos(1.5))
    assert traj.v_d == pytest.approx(expected_v, rel=1e-3)


def test_csv_errors_name_the_parameter(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    traj = ReferenceTrajectory()
    traj.set("shape", "csv")
    traj.set("csv_file", str(bad))
    with pytest.raises(ValueError, match="csv_file.*columns t, x, y"):
        traj.enter_initialization(0.0)


def test_trajectory_outputs_follow_fmi_step_semantics():
    traj = ReferenceTrajectory()
    traj.enter_initialization(0.0)
    assert traj.x_d == 0.0
    traj.do_step(5.999, 0.001)
    assert traj.x_d == pytest.approx(1.425, abs=1e-9)


def test_the_native_twin_past_its_window_of_knots_follows_the_python_path(fmu_dir):
    """NativeReferenceTrajectory keeps the latest 4096 knots (205 s): over 500 s, past it, its
    positions stay the Python path's (the cache that ended at 819 s used to make every later
    step integrate from its last knot: the time per step grew without bound)."""
    from fmpy import simulate_fmu

    result = simulate_fmu(
        str(fmu_dir / "NativeReferenceTrajectory.fmu"),
        stop_time=500.0,
        step_size=0.05,
        output_interval=0.05,
        start_values={"shape": "figure_eight", "brake_start": 499.0},
        output=["x_d", "y_d"],
    )
    path = make_path(TrajectoryParams(shape="figure_eight", brake_start=499.0))
    picks = np.arange(0, len(result), 97)
    expected = np.array([path.position(float(result["time"][i])) for i in picks])
    np.testing.assert_allclose(result["x_d"][picks], expected[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(result["y_d"][picks], expected[:, 1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("t_end", [12.0, 14.0])
def test_the_paper_path_against_its_closed_form(t_end):
    """An oracle of its own (controllers.md section 1), not our quadrature: a straight to t = 6 s
    (x = V0 T_a B(1) + V0 (6 - T_a)), the ramp-in [6, 6.5] by scipy's adaptive quad of the spec's
    heading, the arc [6.5, 13.5] in closed form (radius R = V0 / Omega about a fixed centre), and the
    ramp-out [13.5, 14] by quad again."""
    from scipy.integrate import quad

    v0, ta, omega, tw = 0.3, 2.5, math.pi / 15.0, 0.5

    def big_b(s):
        s = min(max(s, 0.0), 1.0)
        return (s - math.sin(math.pi * s) / math.pi) / 2.0

    def heading(t):  # the spec's closed-form integral of omega_d
        if t <= 6.0:
            return 0.0
        if t <= 6.5:
            return -omega * tw * big_b((t - 6.0) / tw)
        if t <= 13.5:
            return -omega * tw * big_b(1.0) - omega * (t - 6.5)
        return heading(13.5) - omega * (t - 13.5) + omega * tw * big_b((t - 13.5) / tw)

    def ramp(a, b):
        dx = quad(lambda s: v0 * math.cos(heading(s)), a, b, epsabs=1e-14, epsrel=1e-14)[0]
        dy = quad(lambda s: v0 * math.sin(heading(s)), a, b, epsabs=1e-14, epsrel=1e-14)[0]
        return dx, dy

    x, y = v0 * ta * big_b(1.0) + v0 * (6.0 - ta), 0.0
    dx, dy = ramp(6.0, 6.5)
    x, y = x + dx, y + dy
    radius, start, end = v0 / omega, heading(6.5), heading(min(t_end, 13.5))
    # dphi/dt = -Omega: x' = V0 cos(phi), y' = V0 sin(phi) integrate to sines and cosines of phi
    x, y = x + radius * (math.sin(start) - math.sin(end)), y + radius * (math.cos(end) - math.cos(start))
    if t_end > 13.5:
        dx, dy = ramp(13.5, t_end)
        x, y = x + dx, y + dy
    xd, yd, phid, vd, omd = make_path(TrajectoryParams()).sample(t_end)
    assert (xd, yd, phid) == pytest.approx((x, y, heading(t_end)), abs=1e-12)
    assert vd == pytest.approx(v0, abs=1e-15)
    assert omd == pytest.approx(-omega if t_end < 13.5 else 0.0, abs=1e-15)
