"""Backstepping kinematic controller (paper eq. 5-6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .component import require, require_finite


@dataclass(frozen=True)
class KinematicGains:
    """Gains of eq. 6: k_F [1/s], k_L [rad/m^2], k_o [rad/m]."""

    k_F: float = 10.0
    k_L: float = 15.0
    k_o: float = 5.0

    def __post_init__(self):
        require_finite(self)
        for name in ("k_F", "k_L", "k_o"):
            require(getattr(self, name) >= 0.0, name, getattr(self, name), "must be >= 0")


def wrap_angle(angle: float) -> float:
    """Wrap to (-pi, pi]."""
    wrapped = math.fmod(angle + math.pi, 2.0 * math.pi)
    if wrapped <= 0.0:
        wrapped += 2.0 * math.pi
    return wrapped - math.pi


@dataclass(frozen=True)
class TrackingErrors:
    """World errors (eq. 5, e_x, e_y [m], e_phi [rad]) and robot-frame errors (e_F, e_L [m], e_O [rad])."""

    e_x: float
    e_y: float
    e_phi: float
    e_F: float
    e_L: float
    e_O: float


def tracking_errors(pose, desired_pose) -> TrackingErrors:
    """Eq. 5 for ``pose = (x, y, phi)`` and ``desired_pose = (x_d, y_d, phi_d)``."""
    x, y, phi = pose
    x_d, y_d, phi_d = desired_pose
    e_x, e_y, e_phi = x_d - x, y_d - y, phi_d - phi
    c, s = math.cos(phi), math.sin(phi)
    return TrackingErrors(e_x, e_y, e_phi, c * e_x + s * e_y, -s * e_x + c * e_y, wrap_angle(e_phi))


def velocity_command(errors: TrackingErrors, v_d: float, omega_d: float, gains: KinematicGains):
    """Eq. 6: the commanded body velocities (v_s [m/s], omega_s [rad/s])."""
    v_s = gains.k_F * errors.e_F + v_d * math.cos(errors.e_O)
    omega_s = omega_d + gains.k_L * errors.e_L * v_d + gains.k_o * v_d * math.sin(errors.e_O)
    return v_s, omega_s
