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


def _floats(values) -> list:
    """A right-hand side's or state's values as a list of Python floats."""
    return values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values]


def stiff_jacobian(f: Callable, y: list, f0: list, stiff: Sequence[int]) -> list:
    """Forward-difference columns ``df/dy[:, stiff]``: ``len(y)`` rows of ``len(stiff)`` floats."""
    columns = []
    for i in stiff:
        delta = _FD_STEP * max(1.0, abs(y[i]))
        shifted = list(y)
        shifted[i] += delta
        columns.append([(a - b) / delta for a, b in zip(_floats(f(shifted)), f0)])
    return [list(row) for row in zip(*columns)]


def gauss_jordan_inverse(a) -> list:
    """Inverse (rows of floats) by Gauss-Jordan elimination with partial pivoting, the algorithm
    of the C twin.

    Used instead of LAPACK so that NativePlant's ``invert5`` computes the same bits: every
    element goes through the same single multiply and subtract, a row whose factor is 0 left
    as it is. Raises ``ZeroDivisionError`` for a singular matrix.
    """
    n = len(a)
    m = [[float(x) for x in row] + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(a)]
    for col in range(n):
        pivot = col
        for i in range(col + 1, n):  # the first of the largest, as the C twin
            if abs(m[i][col]) > abs(m[pivot][col]):
                pivot = i
        if m[pivot][col] == 0.0:
            raise ZeroDivisionError("singular iteration matrix")
        if pivot != col:
            m[col], m[pivot] = m[pivot], m[col]
        d = m[col][col]
        m[col] = [x / d for x in m[col]]
        row = m[col]
        for i in range(n):
            factor = m[i][col]
            if i != col and factor != 0.0:
                m[i] = [x - factor * y for x, y in zip(m[i], row)]
    return [r[n:] for r in m]


def _row_products(matrix, vector) -> list:
    """``matrix @ vector`` with each row's products summed in index order from 0 (as numpy's row
    sums of small arrays and the C twin do: the same bits)."""
    if len(vector) == 5:  # the full plant's five stiff states: written out, twice as fast as the loop
        v0, v1, v2, v3, v4 = vector
        return [((((0.0 + a0 * v0) + a1 * v1) + a2 * v2) + a3 * v3) + a4 * v4 for a0, a1, a2, a3, a4 in matrix]
    out = []
    for row in matrix:
        total = 0.0
        for a, b in zip(row, vector):
            total += a * b
        out.append(total)
    return out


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
        self.stiff = tuple(int(i) for i in stiff)
        self.jacobian_interval = jacobian_interval
        self.rtol, self.atol, self.max_substeps = rtol, atol, max_substeps
        self.settings = (jacobian_interval, rtol, atol, max_substeps)
        self._age = 0
        self._jacobian: list | None = None
        self._w_h: float | None = None
        self._w_inv: list = []
        self._coupling: list = []
        self._others: list = []  # the states that are not stiff
        self._proposal = math.inf
        self.rejected = 0

    # -- one substep ------------------------------------------------------------------
    # Plain floats in lists, not numpy: on ten states numpy's per-call cost was most of the
    # integrator's time. Every operation is the one the numpy version (and the C twin) did,
    # in the same order, so the results are the same bits.
    def _prepare(self, f, y: list, f0: list, h: float, fresh: bool) -> None:
        if fresh or self._jacobian is None or self._age % self.jacobian_interval == 0:
            self._jacobian = stiff_jacobian(f, y, f0, self.stiff)
            self._age = 0
            self._w_h = None
        if h != self._w_h:
            gh = GAMMA * h
            jacobian = self._jacobian
            w = [
                [(1.0 if a == b else 0.0) - gh * jacobian[i][b] for b in range(len(self.stiff))]
                for a, i in enumerate(self.stiff)
            ]
            self._w_inv = gauss_jordan_inverse(w)
            # the coupling of the other states to the stiff ones (the stiff rows' would be
            # overwritten by the stiff block's solution)
            self._others = [i for i in range(len(jacobian)) if i not in self.stiff]
            self._coupling = [[gh * x for x in jacobian[i]] for i in self._others]
            self._w_h = h

    def _solve(self, rhs: list) -> list:
        # W = I - gh*J with J nonzero only in the stiff columns: block back-substitution,
        # each sum in index order (the C twin rounds alike)
        k_stiff = _row_products(self._w_inv, [rhs[i] for i in self.stiff])
        k = list(rhs)
        for i, value in zip(self._others, _row_products(self._coupling, k_stiff)):
            k[i] += value
        for i, value in zip(self.stiff, k_stiff):
            k[i] = value
        return k

    def _trial(self, f, y: list, h: float, fresh: bool) -> tuple[list, float]:
        """One ROS2 substep: the new state and its scaled RMS error estimate."""
        f0 = _floats(f(y))
        try:
            self._prepare(f, y, f0, h, fresh)
        except ZeroDivisionError:  # singular W: reject the substep (shorter ones are regular)
            return y, math.inf
        k1 = self._solve(f0)
        f1 = _floats(f([a + h * b for a, b in zip(y, k1)]))
        k2 = self._solve([a - 2.0 * b for a, b in zip(f1, k1)])
        y_new = [a + h * (1.5 * b + 0.5 * c) for a, b, c in zip(y, k1, k2)]
        total = 0.0
        for value in y_new:
            total += value
        if not math.isfinite(total):
            return y_new, math.inf
        if self.atol == math.inf:
            return y_new, 0.0
        half_h = 0.5 * h
        scaled = [(a + b) * half_h for a, b in zip(k1, k2)]
        # the filter matters for the stiff states only
        for i, value in zip(self.stiff, _row_products(self._w_inv, [scaled[i] for i in self.stiff])):
            scaled[i] = value
        atol, rtol = self.atol, self.rtol
        squares = 0.0
        for e, a, b in zip(scaled, y, y_new):  # in index order, as the C twin: the same accept decisions
            e /= atol + rtol * max(abs(a), abs(b))
            squares += e * e
        error = math.sqrt(squares / len(scaled))
        return y_new, error if math.isfinite(error) else math.inf

    def step(self, f: Callable[[np.ndarray], np.ndarray], y: np.ndarray, h: float) -> np.ndarray:
        """Return ``y`` advanced by one ROS2 substep of ``h`` (no error control)."""
        y_new, _ = self._trial(f, _floats(y), h, fresh=False)
        self._age += 1
        return np.array(y_new)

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
        y = _floats(y)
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
        return np.array(y)

    def _failure(self, t: float, h: float, taken: int) -> ToleranceError:
        return ToleranceError(
            f"the plant could not meet its tolerance at t = {t:.6g} s after {taken} accepted substeps "
            f"(rtol = {self.rtol:g}, atol = {self.atol:g}, substep floor {h / self.max_substeps:.3g} s = "
            f"h / max_substeps); loosen rtol/atol, raise max_substeps or shorten the communication step"
        )
