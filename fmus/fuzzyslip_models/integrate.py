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
    """

    def __init__(self, stiff: Sequence[int]):
        self.stiff = np.asarray(stiff)

    def step(self, f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, h: float) -> np.ndarray:
        """Return ``y`` advanced by ``h``."""
        stiff = self.stiff
        f0 = f(y)
        jac = stiff_jacobian(f, y, f0, stiff)
        gh = GAMMA * h
        w_inv = np.linalg.inv(np.eye(stiff.size) - gh * jac[stiff])
        coupling = gh * jac

        def solve(rhs: np.ndarray) -> np.ndarray:
            # W = I - gh*J with J nonzero only in the stiff columns: block back-substitution.
            k_stiff = w_inv @ rhs[stiff]
            k = rhs + coupling @ k_stiff
            k[stiff] = k_stiff
            return k

        k1 = solve(f0)
        k2 = solve(f(y + h * k1) - 2.0 * k1)
        return y + h * (1.5 * k1 + 0.5 * k2)
