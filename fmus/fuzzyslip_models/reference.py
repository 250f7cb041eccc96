"""Tight-tolerance reference plant for verifying the ROS2 integrator (scipy Radau)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .components import RobotPlant

# 1e-9: a thousand times tighter than the ROS2 run's measured pose error, at two thirds of
# the cost of 1e-10 (the reference run is the test suite's longest part; docs/model.md)
REFERENCE_RTOL = 1e-9
REFERENCE_ATOL = 1e-11


class RadauRobotPlant(RobotPlant):
    """:class:`RobotPlant` whose communication step is solved by Radau IIA (rtol 1e-9).

    Same model, same held torques, same outputs: only the integrator differs, so a run with
    this plant is the reference for the ROS2 run. Slow (about 1 ms per step).
    """

    def _advance(self, f, state: np.ndarray, t: float, h: float) -> np.ndarray:
        solution = solve_ivp(
            lambda t, X: f(X), (0.0, h), state, method="Radau", rtol=REFERENCE_RTOL, atol=REFERENCE_ATOL
        )
        if not solution.success:
            raise FloatingPointError(f"Radau reference failed: {solution.message}")
        return solution.y[:, -1]
