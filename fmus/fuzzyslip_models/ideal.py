"""Ideal no-slip plant: a dynamic unicycle with the robot's mass and inertias.

Without slip the side spin rates are tied to the body motion by eq. 8, so the kinetic
energy of the spinning sides adds to the body's: ``m_eff = m + 2 I_s / r^2`` and
``I_eff = I_z + I_s W^2 / (2 r^2)``. The side torques act as generalised forces
``F = (tau_L + tau_R) / r``, ``M = (W/2)(tau_R - tau_L) / r``; rolling resistance
``r f_r (m g / 2) tanh(Omega / omega_eps)`` opposes each side.

State ``X = [x, y, phi, v, omega, Omega_L, Omega_R, theta_L, theta_R]`` (the spin rates are
carried as states so the plant shares the reduced plant's layout; they stay on eq. 8).
"""

from __future__ import annotations

import math

import numpy as np

from .plant import PlantParams

VELOCITY_STATES = (3, 4)


class NoSlipModel:
    """Right-hand side of the ideal plant."""

    def __init__(self, p: PlantParams):
        self.p = p
        r, w = p.wheel_radius, p.track_width
        self.mass = p.mass + 2.0 * p.side_spin_inertia / r**2
        self.inertia = p.yaw_inertia + p.side_spin_inertia * w**2 / (2.0 * r**2)
        self.omega_eps = p.slip_velocity_floor / r

    def rolling_torques(self, spin_left: float, spin_right: float) -> tuple[float, float]:
        p = self.p
        side = p.rolling_resistance * p.wheel_radius * p.mass * p.gravity / 2.0 + 2.0 * p.bearing_torque
        return (side * math.tanh(spin_left / self.omega_eps), side * math.tanh(spin_right / self.omega_eps))

    def derivatives(self, X, torque_left: float, torque_right: float) -> np.ndarray:
        p = self.p
        r, half_w = p.wheel_radius, p.track_width / 2.0
        _, _, phi, v, om, spin_left, spin_right, _, _ = X
        rr_left, rr_right = self.rolling_torques(spin_left, spin_right)
        left, right = torque_left - rr_left, torque_right - rr_right
        v_dot = (left + right) / r / self.mass
        om_dot = half_w * (right - left) / r / self.inertia
        return np.array(
            (
                v * math.cos(phi),
                v * math.sin(phi),
                om,
                v_dot,
                om_dot,
                (v_dot - om_dot * half_w) / r,
                (v_dot + om_dot * half_w) / r,
                spin_left,
                spin_right,
            )
        )
