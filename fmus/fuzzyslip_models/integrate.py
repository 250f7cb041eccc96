"""Linearly implicit integrator for the stiff slip dynamics.

ROS2 (Verwer, Spee, Blom, Hundsdorfer 1999) is a two-stage, L-stable Rosenbrock
W-method: it keeps order 2 for *any* approximation ``J`` of the Jacobian. We exploit
that twice: the Jacobian is a finite-difference one over the stiff (velocity) states
only, so the pose and wheel angles are integrated explicitly inside the same scheme,
and the linear solve shrinks to the stiff block.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

GAMMA = 1.0 + 1.0 / np.sqrt(2.0)
_FD_STEP = np.sqrt(np.finfo(float).eps)


def stiff_jacobian(f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, f0: np.ndarray,
                   stiff: Sequence[int]) -> np.ndarray:
    """Forward-difference columns ``df/dy[:, stiff]`` (shape ``n x len(stiff)``)."""
    columns = np.empty((y.size, len(stiff)))
    for j, i in enumerate(stiff):
        delta = _FD_STEP * max(1.0, abs(y[i]))
        shifted = y.copy()
        shifted[i] += delta
        columns[:, j] = (f(shifted) - f0) / delta
    return columns


class Ros2:
    """One-step ROS2 integrator for ``y' = f(y)`` with stiff states ``stiff``.

    Parameters
    ----------
    stiff : sequence of int
        Indices of the states whose Jacobian columns are formed (the fast velocities).
    jacobian_interval : int
        Re-form the Jacobian every this many steps (1: every step). Being a W-method,
        ROS2 stays second order with an older Jacobian; only the stability margin
        depends on how current it is. The cached Jacobian is part of the integrator state.
    """

    def __init__(self, stiff: Sequence[int], jacobian_interval: int = 1):
        self.stiff = np.asarray(stiff)
        self.jacobian_interval = jacobian_interval
        self._age = 0
        self._h = None
        self._w_inv = self._coupling = None

    def step(self, f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, h: float) -> np.ndarray:
        """Return ``y`` advanced by ``h``."""
        stiff = self.stiff
        f0 = f(y)
        if self._age % self.jacobian_interval == 0 or h != self._h:
            jac = stiff_jacobian(f, y, f0, stiff)
            gh = GAMMA * h
            self._w_inv = np.linalg.inv(np.eye(stiff.size) - gh * jac[stiff])
            self._coupling = gh * jac
            self._h = h
            self._age = 0
        self._age += 1
        w_inv, coupling = self._w_inv, self._coupling

        def solve(rhs: np.ndarray) -> np.ndarray:
            # W = I - gh*J with J nonzero only in the stiff columns: block back-substitution.
            k_stiff = w_inv @ rhs[stiff]
            k = rhs + coupling @ k_stiff
            k[stiff] = k_stiff
            return k

        k1 = solve(f0)
        k2 = solve(f(y + h * k1) - 2.0 * k1)
        return y + h * (1.5 * k1 + 0.5 * k2)
