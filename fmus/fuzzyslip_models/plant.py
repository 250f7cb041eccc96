"""Full planar slip model of the four-wheeled skid-steered robot (spec plant.md, 1-5).

State ``X = [x, y, phi, v_x, v_y, omega, Omega_L, Omega_R, theta_L, theta_R]``,
input ``u = [tau_left, tau_right, tau_dist_left, tau_dist_right]``.
Wheels: 1 front-left, 2 front-right, 3 rear-left, 4 rear-right (index 0..3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .component import require, require_finite

WHEEL_X_SIGN = (1.0, 1.0, -1.0, -1.0)
WHEEL_Y_SIGN = (1.0, -1.0, 1.0, -1.0)
LEFT_WHEELS = (0, 2)
RIGHT_WHEELS = (1, 3)
VELOCITY_STATES = (3, 4, 5, 6, 7)
STATE_NAMES = ("x", "y", "phi", "v_x", "v_y", "omega", "Omega_L", "Omega_R", "theta_L", "theta_R")


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the robot (SI units).

    Attributes
    ----------
    wheelbase : float
        L, distance between front and rear axles [m].
    track_width : float
        W, distance between left and right contact points [m].
    wheel_radius : float
        r [m].
    mass_platform, mass_wheel, mass_belt : float
        m0, m_w (each of 4), m_b (each of 2) [kg].
    cog_height : float
        h, centre of mass height above ground [m].
    spin_inertia : float
        I_s, spin inertia of one side (2 wheels + belt) [kg m^2]; 0 selects the
        spec value ``m_w r^2 + m_b r^2``.
    yaw_inertia : float
        I_z [kg m^2].
    peak_adhesion, peak_slip : float
        Kiencke mu_p [1] and lambda_p [1].
    lateral_friction_ratio : float
        k_y [1].
    rolling_resistance : float
        f_r [1].
    bearing_torque : float
        M_b, Coulomb bearing torque per wheel [N m].
    slip_velocity_floor : float
        v_eps, floor of the slip denominator [m/s].
    gravity : float
        g [m/s^2].
    """

    wheelbase: float = 0.35
    track_width: float = 0.386
    wheel_radius: float = 0.0965
    mass_platform: float = 15.02
    mass_wheel: float = 0.66
    mass_belt: float = 0.17
    cog_height: float = 0.12
    spin_inertia: float = 0.0
    yaw_inertia: float = 0.5416
    peak_adhesion: float = 0.8
    peak_slip: float = 0.15
    lateral_friction_ratio: float = 1.0
    rolling_resistance: float = 0.03
    bearing_torque: float = 0.0
    slip_velocity_floor: float = 0.05
    gravity: float = 9.81

    def __post_init__(self):
        require_finite(self)
        for name in ("wheelbase", "track_width", "wheel_radius", "mass_platform", "yaw_inertia",
                     "peak_adhesion", "peak_slip", "slip_velocity_floor", "gravity"):
            require(getattr(self, name) > 0.0, name, getattr(self, name), "must be > 0")
        for name in ("mass_wheel", "mass_belt", "cog_height", "spin_inertia", "lateral_friction_ratio",
                     "rolling_resistance", "bearing_torque"):
            require(getattr(self, name) >= 0.0, name, getattr(self, name), "must be >= 0")
        require(self.side_spin_inertia > 0.0, "spin_inertia", self.spin_inertia,
                "the side spin inertia must be > 0 (set it, or give the wheels and belts mass)")

    @property
    def mass(self) -> float:
        """Total mass m = m0 + 4 m_w + 2 m_b [kg]."""
        return self.mass_platform + 4.0 * self.mass_wheel + 2.0 * self.mass_belt

    @property
    def side_spin_inertia(self) -> float:
        """I_s [kg m^2]: the parameter, or ``(m_w + m_b) r^2`` when it is 0."""
        if self.spin_inertia > 0.0:
            return self.spin_inertia
        return (self.mass_wheel + self.mass_belt) * self.wheel_radius ** 2


@dataclass(frozen=True)
class ContactState:
    """Per-wheel contact quantities (tuples over wheels 1..4) and body accelerations."""

    slip_long: tuple
    slip_lat: tuple
    normal_force: tuple
    force_long: tuple
    force_lat: tuple
    a_x: float
    a_y: float


class SlipModel:
    """Right-hand side of the slip model with parameter-derived constants cached."""

    def __init__(self, p: PlantParams):
        self.p = p
        m = p.mass
        self.m = m
        self.wx = tuple(s * p.wheelbase / 2.0 for s in WHEEL_X_SIGN)
        self.wy = tuple(s * p.track_width / 2.0 for s in WHEEL_Y_SIGN)
        # CoM above R (l1 = l2 = L/2): static load m g / 4 on each wheel.
        self.n0 = (m * p.gravity / 4.0,) * 4
        self.cx = tuple(-s * m * p.cog_height / (2.0 * p.wheelbase) for s in WHEEL_X_SIGN)
        self.cy = tuple(-s * m * p.cog_height / (2.0 * p.track_width) for s in WHEEL_Y_SIGN)
        self.omega_eps = p.slip_velocity_floor / p.wheel_radius
        self.i_s = p.side_spin_inertia

    def contact(self, vx, vy, om, spin_left, spin_right) -> ContactState:
        """Slips, loads (with exact load-transfer solve) and forces at a velocity state."""
        p = self.p
        two_mu_lam = 2.0 * p.peak_adhesion * p.peak_slip
        lam2 = p.peak_slip ** 2
        rim_left, rim_right = p.wheel_radius * spin_left, p.wheel_radius * spin_right
        rims = (rim_left, rim_right, rim_left, rim_right)
        sx, sy, gx, gy = [0.0] * 4, [0.0] * 4, [0.0] * 4, [0.0] * 4
        for i in range(4):
            u = rims[i]
            vxi = vx - om * self.wy[i]
            vyi = vy + om * self.wx[i]
            ref = max(abs(u), math.hypot(vxi, vyi), p.slip_velocity_floor)
            sx[i] = (u - vxi) / ref
            sy[i] = -vyi / ref
            k = two_mu_lam / (lam2 + sx[i] * sx[i] + sy[i] * sy[i])
            gx[i] = k * sx[i]
            gy[i] = p.lateral_friction_ratio * k * sy[i]
        ax, ay, loads = self._load_transfer(gx, gy)
        fx = tuple(loads[i] * gx[i] for i in range(4))
        fy = tuple(loads[i] * gy[i] for i in range(4))
        return ContactState(tuple(sx), tuple(sy), loads, fx, fy, ax, ay)

    def _load_transfer(self, gx, gy):
        """Solve loads and accelerations together; wheels that would lift carry 0 N."""
        active = [True] * 4
        while True:
            n0 = [self.n0[i] if active[i] else 0.0 for i in range(4)]
            cx = [self.cx[i] if active[i] else 0.0 for i in range(4)]
            cy = [self.cy[i] if active[i] else 0.0 for i in range(4)]
            a11 = self.m - sum(cx[i] * gx[i] for i in range(4))
            a12 = -sum(cy[i] * gx[i] for i in range(4))
            a21 = -sum(cx[i] * gy[i] for i in range(4))
            a22 = self.m - sum(cy[i] * gy[i] for i in range(4))
            b1 = sum(n0[i] * gx[i] for i in range(4))
            b2 = sum(n0[i] * gy[i] for i in range(4))
            det = a11 * a22 - a12 * a21
            ax = (b1 * a22 - a12 * b2) / det
            ay = (a11 * b2 - a21 * b1) / det
            loads = tuple(n0[i] + cx[i] * ax + cy[i] * ay for i in range(4))
            lifted = [i for i in range(4) if active[i] and loads[i] < 0.0]
            if not lifted:
                return ax, ay, tuple(max(n, 0.0) for n in loads)
            for i in lifted:
                active[i] = False

    def derivatives(self, X, torque_left: float, torque_right: float) -> np.ndarray:
        """``dX/dt`` for the state ``X`` and the total side torques (drive + disturbance)."""
        p = self.p
        _, _, phi, vx, vy, om, spin_left, spin_right, _, _ = X
        c = self.contact(vx, vy, om, spin_left, spin_right)
        fx, fy, n = c.force_long, c.force_lat, c.normal_force
        yaw_moment = sum(self.wx[i] * fy[i] - self.wy[i] * fx[i] for i in range(4))
        rr = p.rolling_resistance * p.wheel_radius
        t_rr_left = (rr * (n[0] + n[2]) + 2.0 * p.bearing_torque) * math.tanh(spin_left / self.omega_eps)
        t_rr_right = (rr * (n[1] + n[3]) + 2.0 * p.bearing_torque) * math.tanh(spin_right / self.omega_eps)
        cos_phi, sin_phi = math.cos(phi), math.sin(phi)
        return np.array((
            vx * cos_phi - vy * sin_phi,
            vx * sin_phi + vy * cos_phi,
            om,
            c.a_x + om * vy,
            c.a_y - om * vx,
            yaw_moment / p.yaw_inertia,
            (torque_left - p.wheel_radius * (fx[0] + fx[2]) - t_rr_left) / self.i_s,
            (torque_right - p.wheel_radius * (fx[1] + fx[3]) - t_rr_right) / self.i_s,
            spin_left,
            spin_right,
        ))


def rhs(t: float, X, u, params: PlantParams) -> np.ndarray:
    """Pure right-hand side ``f(t, X, u, params)`` (python-control style), for references.

    ``u = (tau_left, tau_right, tau_dist_left, tau_dist_right)``.
    """
    return SlipModel(params).derivatives(X, u[0] + u[2], u[1] + u[3])


def odometry(spin_left: float, spin_right: float, p) -> tuple[float, float]:
    """Eq. 8 inverted: (v, omega) from the side spin rates."""
    r = p.wheel_radius
    return r * (spin_left + spin_right) / 2.0, r * (spin_right - spin_left) / p.track_width
