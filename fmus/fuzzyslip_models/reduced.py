"""The paper's reduced dynamics (eq. 7) closed into a plant (spec plant.md, section 6).

Eq. 7 gives the two side-spin equations only. To close it we add the smallest body model
consistent with its assumptions [decision, docs/model.md]: no lateral slip (pose by eq. 2),
longitudinal body velocity ``v`` and yaw rate ``omega`` driven by the side traction forces
``T_side / r``, with ``a_Rx = v_dot`` and ``a_Ry = v omega``.

State ``X = [x, y, phi, v, omega, Omega_L, Omega_R, theta_L, theta_R]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .plant import PlantParams

VELOCITY_STATES = (3, 4, 5, 6)


@dataclass(frozen=True)
class ReducedConstants:
    """The constants a1..a8 of eq. 7 (a1 [kg m^2], a2, a3, a6 [N m], a4, a5, a7, a8 [kg m])."""

    a1: float
    a2: float
    a3: float
    a4: float
    a5: float
    a6: float
    a7: float
    a8: float


def reduced_constants(p: PlantParams) -> ReducedConstants:
    """a1..a8 from the physical parameters (CoM above R, l1 = L/2)."""
    m, r = p.mass, p.wheel_radius
    l1 = p.wheelbase / 2.0
    static = m * p.gravity * l1 / (2.0 * p.wheelbase)
    pitch = m * p.cog_height / (2.0 * p.wheelbase)
    roll = m * p.cog_height / (2.0 * p.track_width)
    return ReducedConstants(
        a1=p.mass_wheel * r**2 / 2.0 + p.mass_belt * r**2 / 2.0,
        a2=p.bearing_torque,
        a3=p.peak_adhesion * r * static,
        a4=p.peak_adhesion * r * pitch,
        a5=p.peak_adhesion * r * roll,
        a6=p.rolling_resistance * r * static,
        a7=p.rolling_resistance * r * pitch,
        a8=p.rolling_resistance * r * roll,
    )


class ReducedModel:
    """Right-hand side of the reduced plant."""

    def __init__(self, p: PlantParams):
        self.p = p
        self.a = reduced_constants(p)
        self.omega_eps = p.slip_velocity_floor / p.wheel_radius

    def _adhesion_gain(self, spin: float, v_side: float) -> tuple[float, float]:
        """Slip of one side and eq. 7's factor 4 lambda_p lambda / (lambda_p^2 + lambda^2)."""
        p = self.p
        rim = p.wheel_radius * spin
        slip = (rim - v_side) / max(abs(rim), abs(v_side), p.slip_velocity_floor)
        return slip, 4.0 * p.peak_slip * slip / (p.peak_slip**2 + slip**2)

    def side_terms(self, v, om, spin_left, spin_right):
        """Slips, traction torques, a_x, a_y for a velocity state."""
        p, a = self.p, self.a
        half_w = p.track_width / 2.0
        slip_l, g_l = self._adhesion_gain(spin_left, v - om * half_w)
        slip_r, g_r = self._adhesion_gain(spin_right, v + om * half_w)
        ay = v * om
        # m a_x = (T_L + T_R) / r with T depending on a_x: one linear equation.
        ax = (g_l * (a.a3 - a.a5 * ay) + g_r * (a.a3 + a.a5 * ay)) / (p.wheel_radius * p.mass - a.a4 * (g_l + g_r))
        t_l = g_l * (a.a3 + a.a4 * ax - a.a5 * ay)
        t_r = g_r * (a.a3 + a.a4 * ax + a.a5 * ay)
        return slip_l, slip_r, t_l, t_r, ax, ay

    def derivatives(self, X, torque_left: float, torque_right: float) -> np.ndarray:
        p, a = self.p, self.a
        _, _, phi, v, om, spin_left, spin_right, _, _ = X
        _, _, t_l, t_r, ax, ay = self.side_terms(v, om, spin_left, spin_right)
        sig_l = math.tanh(spin_left / self.omega_eps)
        sig_r = math.tanh(spin_right / self.omega_eps)
        resist_l = 2.0 * a.a2 * sig_l + 2.0 * (a.a6 + a.a7 * ax - a.a8 * ay) * sig_l
        resist_r = 2.0 * a.a2 * sig_r + 2.0 * (a.a6 + a.a7 * ax + a.a8 * ay) * sig_r
        return np.array(
            (
                v * math.cos(phi),
                v * math.sin(phi),
                om,
                ax,
                (p.track_width / 2.0) * (t_r - t_l) / p.wheel_radius / p.yaw_inertia,
                (torque_left - t_l - resist_l) / (2.0 * a.a1),
                (torque_right - t_r - resist_r) / (2.0 * a.a1),
                spin_left,
                spin_right,
            )
        )

    def normal_forces(self, ax: float, ay: float) -> tuple[float, float]:
        """Per-wheel normal load of the left and right side implied by eq. 7 [N]."""
        a, p = self.a, self.p
        scale = p.peak_adhesion * p.wheel_radius
        return (a.a3 + a.a4 * ax - a.a5 * ay) / scale, (a.a3 + a.a4 * ax + a.a5 * ay) / scale
