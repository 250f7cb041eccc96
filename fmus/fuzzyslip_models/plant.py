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
_VERTICAL_WEIGHT = 1e8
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
        for name in (
            "wheelbase",
            "track_width",
            "wheel_radius",
            "mass_platform",
            "yaw_inertia",
            "peak_adhesion",
            "peak_slip",
            "slip_velocity_floor",
            "gravity",
        ):
            require(getattr(self, name) > 0.0, name, getattr(self, name), "must be > 0")
        for name in (
            "mass_wheel",
            "mass_belt",
            "cog_height",
            "spin_inertia",
            "lateral_friction_ratio",
            "rolling_resistance",
            "bearing_torque",
        ):
            require(getattr(self, name) >= 0.0, name, getattr(self, name), "must be >= 0")
        require(
            self.side_spin_inertia > 0.0,
            "spin_inertia",
            self.spin_inertia,
            "the side spin inertia must be > 0 (set it, or give the wheels and belts mass)",
        )

    @property
    def mass(self) -> float:
        """Total mass m = m0 + 4 m_w + 2 m_b [kg]."""
        return self.mass_platform + 4.0 * self.mass_wheel + 2.0 * self.mass_belt

    @property
    def side_spin_inertia(self) -> float:
        """I_s [kg m^2]: the parameter, or ``(m_w + m_b) r^2`` when it is 0."""
        if self.spin_inertia > 0.0:
            return self.spin_inertia
        return (self.mass_wheel + self.mass_belt) * self.wheel_radius**2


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
        # the contact model's constants (plant.md section 3)
        self._two_mu_lam = 2.0 * p.peak_adhesion * p.peak_slip
        self._lam2 = p.peak_slip**2
        self._floor = p.slip_velocity_floor
        self._ky = p.lateral_friction_ratio
        self._r = p.wheel_radius
        self._distributions = {}
        # the last velocity state's contact: the outputs after a step and the next step's first
        # derivative are taken at the same state, so each step computes it once for both
        self._last_velocities: tuple | None = None
        self._last_contact: tuple = ()

    def contact(self, vx, vy, om, spin_left, spin_right) -> ContactState:
        """Slips, loads (with exact load-transfer solve) and forces at a velocity state."""
        sx, sy, loads, fx, fy, ax, ay = self._contact(vx, vy, om, spin_left, spin_right)
        return ContactState(sx, sy, loads, fx, fy, ax, ay)

    def _contact(self, vx, vy, om, spin_left, spin_right):
        velocities = (vx, vy, om, spin_left, spin_right)
        if velocities == self._last_velocities:
            return self._last_contact
        self._last_contact = self._contact_at(vx, vy, om, spin_left, spin_right)
        self._last_velocities = velocities
        return self._last_contact

    def _contact_at(self, vx, vy, om, spin_left, spin_right):
        # Scalar code on purpose: this runs ~7 times per step and numpy's per-call
        # overhead on 4-element arrays would dominate.
        two_mu_lam, lam2, floor, ky = self._two_mu_lam, self._lam2, self._floor, self._ky
        rim_left, rim_right = self._r * spin_left, self._r * spin_right
        sx, sy, gx, gy = [], [], [], []
        for rim, wxi, wyi in zip((rim_left, rim_right, rim_left, rim_right), self.wx, self.wy):
            vxi = vx - om * wyi
            vyi = vy + om * wxi
            ref = max(abs(rim), math.sqrt(vxi * vxi + vyi * vyi), floor)
            sxi = (rim - vxi) / ref
            syi = -vyi / ref
            k = two_mu_lam / (lam2 + sxi * sxi + syi * syi)
            sx.append(sxi)
            sy.append(syi)
            gx.append(k * sxi)
            gy.append(ky * k * syi)
        ax, ay, loads = self._load_transfer(gx, gy)
        fx = (loads[0] * gx[0], loads[1] * gx[1], loads[2] * gx[2], loads[3] * gx[3])
        fy = (loads[0] * gy[0], loads[1] * gy[1], loads[2] * gy[2], loads[3] * gy[3])
        return tuple(sx), tuple(sy), loads, fx, fy, ax, ay

    def _load_distribution(self, active: tuple):
        """(N0, c_x, c_y) of ``N = N0 + c_x a_x + c_y a_y`` for the wheels in ``active``.

        The loads are the minimum-norm solution of the vertical force and the pitch and roll
        moment balances over the wheels in contact; with all four in contact this is exactly
        the spec's formula, with three it is the statically determinate split. With two or
        fewer the moments cannot all balance (the robot would tip, outside this planar model):
        the vertical balance is kept (heavily weighted row) and the moments are met in the
        least-squares sense.
        """
        if active not in self._distributions:
            p = self.p
            mask = np.array(active, dtype=float)
            balance = np.vstack([_VERTICAL_WEIGHT * np.ones(4), self.wx, self.wy]) * mask
            pinv = np.linalg.pinv(balance)
            mh = self.m * p.cog_height
            self._distributions[active] = (
                tuple(pinv @ (_VERTICAL_WEIGHT * self.m * p.gravity, 0.0, 0.0)),
                tuple(pinv @ (0.0, -mh, 0.0)),
                tuple(pinv @ (0.0, 0.0, -mh)),
            )
        return self._distributions[active]

    def _load_transfer(self, gx, gy):
        """Solve loads and accelerations together; wheels that would lift carry 0 N."""
        n0, cx, cy = self.n0, self.cx, self.cy
        active = (True, True, True, True)
        while True:
            a11 = self.m - (cx[0] * gx[0] + cx[1] * gx[1] + cx[2] * gx[2] + cx[3] * gx[3])
            a12 = -(cy[0] * gx[0] + cy[1] * gx[1] + cy[2] * gx[2] + cy[3] * gx[3])
            a21 = -(cx[0] * gy[0] + cx[1] * gy[1] + cx[2] * gy[2] + cx[3] * gy[3])
            a22 = self.m - (cy[0] * gy[0] + cy[1] * gy[1] + cy[2] * gy[2] + cy[3] * gy[3])
            b1 = n0[0] * gx[0] + n0[1] * gx[1] + n0[2] * gx[2] + n0[3] * gx[3]
            b2 = n0[0] * gy[0] + n0[1] * gy[1] + n0[2] * gy[2] + n0[3] * gy[3]
            det = a11 * a22 - a12 * a21
            ax = (b1 * a22 - a12 * b2) / det
            ay = (a11 * b2 - a21 * b1) / det
            loads = (
                n0[0] + cx[0] * ax + cy[0] * ay if active[0] else 0.0,
                n0[1] + cx[1] * ax + cy[1] * ay if active[1] else 0.0,
                n0[2] + cx[2] * ax + cy[2] * ay if active[2] else 0.0,
                n0[3] + cx[3] * ax + cy[3] * ay if active[3] else 0.0,
            )
            if min(loads) >= 0.0:
                return ax, ay, loads
            active = tuple(active[i] and loads[i] > 0.0 for i in range(4))
            if not any(active):
                return ax, ay, (0.0, 0.0, 0.0, 0.0)
            n0, cx, cy = self._load_distribution(active)

    def derivatives(self, X, torque_left: float, torque_right: float) -> np.ndarray:
        """``dX/dt`` for the state ``X`` and the total side torques (drive + disturbance)."""
        p = self.p
        _, _, phi, vx, vy, om, spin_left, spin_right, _, _ = X
        _, _, n, fx, fy, ax, ay = self._contact(vx, vy, om, spin_left, spin_right)
        wx, wy = self.wx, self.wy
        yaw_moment = (
            wx[0] * fy[0]
            + wx[1] * fy[1]
            + wx[2] * fy[2]
            + wx[3] * fy[3]
            - wy[0] * fx[0]
            - wy[1] * fx[1]
            - wy[2] * fx[2]
            - wy[3] * fx[3]
        )
        rr = p.rolling_resistance * p.wheel_radius
        t_rr_left = (rr * (n[0] + n[2]) + 2.0 * p.bearing_torque) * math.tanh(spin_left / self.omega_eps)
        t_rr_right = (rr * (n[1] + n[3]) + 2.0 * p.bearing_torque) * math.tanh(spin_right / self.omega_eps)
        cos_phi, sin_phi = math.cos(phi), math.sin(phi)
        return np.array(
            (
                vx * cos_phi - vy * sin_phi,
                vx * sin_phi + vy * cos_phi,
                om,
                ax + om * vy,
                ay - om * vx,
                yaw_moment / p.yaw_inertia,
                (torque_left - p.wheel_radius * (fx[0] + fx[2]) - t_rr_left) / self.i_s,
                (torque_right - p.wheel_radius * (fx[1] + fx[3]) - t_rr_right) / self.i_s,
                spin_left,
                spin_right,
            )
        )


def rhs(t: float, X, u, params: PlantParams) -> np.ndarray:
    """Pure right-hand side ``f(t, X, u, params)`` (python-control style), for references.

    ``u = (tau_left, tau_right, tau_dist_left, tau_dist_right)``.
    """
    return SlipModel(params).derivatives(X, u[0] + u[2], u[1] + u[3])


def odometry(spin_left: float, spin_right: float, p) -> tuple[float, float]:
    """Eq. 8 inverted: (v, omega) from the side spin rates."""
    r = p.wheel_radius
    return r * (spin_left + spin_right) / 2.0, r * (spin_right - spin_left) / p.track_width
