"""Linearly implicit, error-controlled integrator for the stiff slip dynamics.

ROS2 (Verwer, Spee, Blom, Hundsdorfer 1999) is a two-stage, L-stable Rosenbrock
W-method: it keeps order 2 for *any* approximation ``J`` of the Jacobian. We exploit
that twice: the Jacobian is a finite-difference one over the stiff (velocity) states
only, so the pose and wheel angles are integrated explicitly inside the same scheme,
and the linear solve shrinks to the stiff block.

Error control: the embedded first-order solution ``y + h k1`` gives the estimate
``h (k1 + k2) / 2``, its stiff block filtered through the stiff block's ``W^-1``
(Shampine's filter, so that stiff states sitting at their quasi-equilibrium are not
over-estimated). A communication step is
covered by equal substeps; a substep whose scaled RMS error exceeds 1 (or that turns
non-finite) is rejected, the Jacobian re-formed and the substep shrunk. Below the floor
``h / max_substeps`` the step fails with :class:`ToleranceError` instead of producing NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
_FD_STEP = math.sqrt(np.finfo(float).eps)
# Step-size controller (order of the embedded estimate: 1, so the exponent is 1/2).
SAFETY = 0.9
MAX_GROWTH = 5.0
MAX_SHRINK = 0.2
# A plan of n equal substeps is only worth one more substep when the proposal is clearly
# smaller than the remaining interval: keeps the default run at one substep per step.
_PLAN_SLACK = 1e-9
# Plant defaults (docs/model.md, "Error control"): one substep per 1 ms on the paper run; an
# atol of 1e-5 made a torque step from rest need ~3 us substeps (all states start at 0, so
# atol alone scales the error there) and failed communication steps of 4 ms and more.
DEFAULT_RTOL = 1e-3
DEFAULT_ATOL = 1e-4


class ToleranceError(ArithmeticError):
    """The integrator could not meet its tolerance within ``max_substeps`` substeps."""


def stiff_jacobian(
    f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, f0: np.ndarray, stiff: Sequence[int]
) -> np.ndarray:
    """Forward-difference columns ``df/dy[:, stiff]`` (shape ``n x len(stiff)``)."""
    columns = np.empty((y.size, len(stiff)))
    for j, i in enumerate(stiff):
        delta = _FD_STEP * max(1.0, abs(y[i]))
        shifted = y.copy()
        shifted[i] += delta
        columns[:, j] = (f(shifted) - f0) / delta
    return columns


def gauss_jordan_inverse(a: np.ndarray) -> np.ndarray:
    """Inverse by Gauss-Jordan elimination with partial pivoting, the algorithm of the C twin.

    Used instead of LAPACK so that NativePlant's ``invert5`` computes the same bits: every
    element goes through the same single multiply and subtract (a row whose factor is 0 is
    left as it is either way). Raises ``ZeroDivisionError`` for a singular matrix.
    """
    n = a.shape[0]
    m = np.hstack([a, np.eye(n)])
    for col in range(n):
        pivot = col + int(np.argmax(np.abs(m[col:, col])))
        if m[pivot, col] == 0.0:
            raise ZeroDivisionError("singular iteration matrix")
        if pivot != col:
            m[[col, pivot]] = m[[pivot, col]]
        m[col] = m[col] / m[col, col]
        factors = m[:, col].copy()
        factors[col] = 0.0
        m -= factors[:, None] * m[col]
    return m[:, n:].copy()


class Ros2:
    """Error-controlled ROS2 integrator for ``y' = f(y)`` with stiff states ``stiff``.

    Parameters
    ----------
    stiff : sequence of int
        Indices of the states whose Jacobian columns are formed (the fast velocities).
    jacobian_interval : int
        Re-form the Jacobian every this many accepted substeps (1: every substep), and
        after every rejected one. Being a W-method, ROS2 stays second order with an older
        Jacobian; only the stability margin depends on how current it is.
    rtol, atol : float
        Relative and absolute tolerance of the scaled RMS error of one substep
        (``atol`` in the units of each state). ``rtol = 0`` and ``atol = inf`` turn the
        control off: fixed substeps, as in version 0.1.
    max_substeps : int
        Floor of the substep, as a count per communication step: a step that would need
        a substep shorter than ``h / max_substeps`` raises :class:`ToleranceError`.

    Notes
    -----
    The cached Jacobian, ``W^-1`` and the proposed substep are the integrator's state
    (they are saved and restored with the FMU state).
    """

    def __init__(
        self,
        stiff: Sequence[int],
        jacobian_interval: int = 1,
        rtol: float = 0.0,
        atol: float = math.inf,
        max_substeps: int = 1000,
    ):
        self.stiff = np.asarray(stiff)
        contiguous = list(stiff) == list(range(stiff[0], stiff[0] + len(stiff)))
        self._stiff_index = slice(stiff[0], stiff[0] + len(stiff)) if contiguous else self.stiff
        self.jacobian_interval = jacobian_interval
        self.rtol, self.atol, self.max_substeps = rtol, atol, max_substeps
        self.settings = (jacobian_interval, rtol, atol, max_substeps)
        self._age = 0
        self._jacobian = None
        self._w_h = None
        self._w_inv = self._coupling = None
        self._proposal = math.inf
        self.rejected = 0

    # -- one substep ------------------------------------------------------------------
    def _prepare(self, f, y, f0, h, fresh: bool) -> None:
        if fresh or self._jacobian is None or self._age % self.jacobian_interval == 0:
            self._jacobian = stiff_jacobian(f, y, f0, self.stiff)
            self._age = 0
            self._w_h = None
        if h != self._w_h:
            gh = GAMMA * h
            self._w_inv = gauss_jordan_inverse(np.eye(self.stiff.size) - gh * self._jacobian[self.stiff])
            self._coupling = gh * self._jacobian
            self._w_h = h

    def _solve(self, rhs: np.ndarray) -> np.ndarray:
        # W = I - gh*J with J nonzero only in the stiff columns: block back-substitution.
        # Row sums in index order (not BLAS, whose order and fused multiply-adds vary), so
        # that the C twin (NativePlant) rounds alike and both give the same bits.
        stiff = self._stiff_index
        k_stiff = (self._w_inv * rhs[stiff]).sum(axis=1)
        k = rhs + (self._coupling * k_stiff).sum(axis=1)
        k[stiff] = k_stiff
        return k

    def _trial(self, f, y, h, fresh: bool) -> tuple[np.ndarray, float]:
        """One ROS2 substep: the new state and its scaled RMS error estimate."""
        f0 = f(y)
        try:
            self._prepare(f, y, f0, h, fresh)
        except ZeroDivisionError:  # singular W: reject the substep (shorter ones are regular)
            return y, math.inf
        k1 = self._solve(f0)
        k2 = self._solve(f(y + h * k1) - 2.0 * k1)
        y_new = y + h * (1.5 * k1 + 0.5 * k2)
        if not math.isfinite(float(y_new.sum())):
            return y_new, math.inf
        if self.atol == math.inf:
            return y_new, 0.0
        scaled = (k1 + k2) * (0.5 * h)
        stiff = self._stiff_index  # the filter matters for the stiff states only
        scaled[stiff] = (self._w_inv * scaled[stiff]).sum(axis=1)
        scaled /= self.atol + self.rtol * np.maximum(np.abs(y), np.abs(y_new))
        squares = 0.0
        for value in scaled.tolist():  # in index order, as the C twin: the same accept decisions
            squares += value * value
        error = math.sqrt(squares / scaled.size)
        return y_new, error if math.isfinite(error) else math.inf

    def step(self, f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, h: float) -> np.ndarray:
        """Return ``y`` advanced by one ROS2 substep of ``h`` (no error control)."""
        y_new, _ = self._trial(f, y, h, fresh=False)
        self._age += 1
        return y_new

    # -- one communication step --------------------------------------------------------
    def advance(
        self, f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, h: float, t: float = 0.0, min_substeps: int = 1
    ) -> np.ndarray:
        """Return ``y`` advanced over ``[t, t + h]`` in at least ``min_substeps`` substeps.

        Raises
        ------
        ToleranceError
            When a substep at the floor ``h / max_substeps`` still misses the tolerance,
            or the step would need more than ``max_substeps`` substeps.
        """
        floor = h / self.max_substeps
        remaining, taken, fresh = h, 0, False
        while remaining > 0.0:
            proposal = min(self._proposal, h / min_substeps)
            count = max(1, math.ceil(remaining / proposal - _PLAN_SLACK))
            sub = remaining / count
            planned = remaining
            for j in range(count):
                # the last substep of a plan closes the interval exactly
                size = planned - sub * (count - 1) if j == count - 1 else sub
                y_new, error = self._trial(f, y, size, fresh)
                if error <= 1.0:
                    y, taken, fresh = y_new, taken + 1, False
                    self._age += 1
                    growth = MAX_GROWTH if error == 0.0 else SAFETY / math.sqrt(error)
                    self._proposal = size * min(MAX_GROWTH, max(MAX_SHRINK, growth))
                    remaining = 0.0 if j == count - 1 else planned - sub * (j + 1)
                    if taken > self.max_substeps:
                        raise self._failure(t, h, taken)
                    continue
                self.rejected += 1
                if size <= floor * (1.0 + 1e-9):
                    raise self._failure(t, h, taken)
                shrink = MAX_SHRINK if error == math.inf else max(MAX_SHRINK, SAFETY / math.sqrt(error))
                self._proposal = max(floor, size * shrink)
                fresh = True
                remaining = planned - sub * j
                break
        return y

    def _failure(self, t: float, h: float, taken: int) -> ToleranceError:
        return ToleranceError(
            f"the plant could not meet its tolerance at t = {t:.6g} s after {taken} accepted substeps "
            f"(rtol = {self.rtol:g}, atol = {self.atol:g}, substep floor {h / self.max_substeps:.3g} s = "
            f"h / max_substeps); loosen rtol/atol, raise max_substeps or shorten the communication step"
        )
