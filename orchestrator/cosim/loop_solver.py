"""The algebraic loop solver: the values on a loop made consistent at a communication point.

A loop's unknowns ``u`` are the inputs its connections write; ``g(u)`` is what the connections
carry when the loop's instances have the inputs ``u``: each input set, each output read again
at the same time (FMI 2.0 and 3.0 allow it for outputs with direct feedthrough), a unit map's
factor and offset applied. The loop is solved when ``u = g(u)``: every residual
``|g_j - u_j| <= tolerance * (1 + |u_j|)``.

The iteration (the same, operation for operation, in ``stepper.c`` for the compiled loop, so
both loops give the same bits):

1. ``u_0``: the inputs as the step left them, ``g(u_0)``: the outputs the step read (a step ends
   with the instances at the new time and these inputs, so no FMU call is needed).
2. Fixed point ``u <- g(u)`` while it contracts by at least :data:`FAST_CONTRACTION` per iteration;
3. else Newton on ``r(u) = g(u) - u`` with a forward-difference Jacobian (one evaluation per
   unknown, step ``sqrt(eps) * max(|u_j|, 1)``), solved by Gaussian elimination with partial
   pivoting, updated by Broyden's rank-one formula after each step and evaluated again where a
   step fails to halve the residual; the Jacobian is kept for the next point, so a smooth loop
   costs one evaluation per point.

A loop that is not solved within ``max_iterations`` iterations, or whose values leave
``[-bound, bound]`` or stop being finite, ends the run (:class:`LoopFailure`, exit 3).
"""

from __future__ import annotations

import math
import sys

from .errors import FuzzyslipError

# a fixed-point iteration that shrinks the residual by less than this per iteration gives way
# to Newton's method
FAST_CONTRACTION = 0.1
# a Newton step that shrinks the residual by less than this has its Jacobian recomputed
NEWTON_PROGRESS = 0.5
_FD_STEP = math.sqrt(sys.float_info.epsilon)


class LoopFailure(FuzzyslipError):
    """An algebraic loop that did not converge or whose values diverged: the run stops (category
    ``"loop"``, exit 3), its log complete up to the point before."""

    def __init__(self, message: str):
        super().__init__(message, category="loop")


def not_converged(solver, time: float, residual: float, iterations: int) -> str:
    """The message of a loop that did not converge at ``time``."""
    return (
        f"{solver.description} did not converge at t = {time:g}: residual {residual:.3g} after "
        f"{iterations} iterations (tolerance {solver.tolerance:g}; [run] loop_tolerance, "
        f'loop_max_iterations, or loops = "delay"); the run stops here (the log holds every point before)'
    )


def out_of_bound(solver, time: float, index: int, value: float, carried: bool) -> str:
    """The message of a loop whose unknown ``index`` (the input, or the value ``carried`` for it)
    left the bound at ``time``."""
    target, dst = solver.places[index][:2]
    what = "the value carried to" if carried else "the input"
    return (
        f"{solver.description} diverges at t = {time:g}: {what} '{target.name}.{target.in_names[dst]}' is "
        f"{value:g}, beyond the bound {solver.bound:g} ([run] loop_bound); the run stops here (the log "
        f"holds every point before)"
    )


def residual_norm(r, u) -> float:
    """``max_j |r_j| / (1 + |u_j|)``: the residual the tolerance is compared with."""
    worst = 0.0
    for rj, uj in zip(r, u):
        scaled = abs(rj) / (1.0 + abs(uj))
        if scaled > worst:
            worst = scaled
    return worst


def newton_step(jacobian, r) -> list | None:
    """``s`` with ``J s = -r`` by Gaussian elimination with partial pivoting (``jacobian`` is
    copied), or None for a singular matrix. The operations are those of ``stepper.c``'s."""
    n = len(r)
    a = [list(row) for row in jacobian]
    b = [-value for value in r]
    for col in range(n):
        pivot = col
        for row in range(col + 1, n):
            if abs(a[row][col]) > abs(a[pivot][col]):
                pivot = row
        if a[pivot][col] == 0.0:
            return None
        if pivot != col:
            a[col], a[pivot] = a[pivot], a[col]
            b[col], b[pivot] = b[pivot], b[col]
        for row in range(col + 1, n):
            factor = a[row][col] / a[col][col]
            for k in range(col, n):
                a[row][k] -= factor * a[col][k]
            b[row] -= factor * b[col]
    s = [0.0] * n
    for row in range(n - 1, -1, -1):
        total = b[row]
        for k in range(row + 1, n):
            total -= a[row][k] * s[k]
        s[row] = total / a[row][row]
    return s


def broyden_update(jacobian, s, dr) -> None:
    """``J += (dr - J s) s^T / (s^T s)`` in place (Broyden's good update)."""
    ss = 0.0
    for value in s:
        ss += value * value
    if ss == 0.0:
        return
    for i, row in enumerate(jacobian):
        js = 0.0
        for k, value in enumerate(s):
            js += row[k] * value
        scale = (dr[i] - js) / ss
        for k, value in enumerate(s):
            row[k] += scale * value


class LoopSolver:
    """Solves one loop (or an initialization group) at the points :meth:`solve` is called at.

    Parameters
    ----------
    description : str
        The loop as messages name it (``algebraic loop 1 (a.y -> b.u, b.y -> a.u)``).
    places : list of tuple
        Per unknown: ``(target slot, index in its input buffer, source slot, index in its output
        buffer, factor, offset)`` (:attr:`~fuzzyslip.cosim.algorithm.Slot.link_places`).
    tolerance, max_iterations, bound : float, int, float
        ``[run] loop_tolerance``, ``loop_max_iterations``, ``loop_bound``.
    solve : bool
        False (``loops = "delay"``): only the bound is checked.
    """

    def __init__(self, description, places, tolerance, max_iterations, bound, solve=True):
        self.description = description
        self.places = places
        self.n = len(places)
        targets, sources = [], []
        for target, _, source, _, _, _ in places:
            if target not in targets:
                targets.append(target)
            if source not in sources:
                sources.append(source)
        self.targets, self.sources = targets, sources
        self.tolerance, self.max_iterations, self.bound, self.solving = tolerance, max_iterations, bound, solve
        self.jacobian: list | None = None
        self.iterations = 0  # over the run: the solver's iterations, and its evaluations of g
        self.evaluations = 0

    def inputs(self) -> list:
        return [target.in_buf[dst] for target, dst, _, _, _, _ in self.places]

    def carried(self) -> list:
        """``g``: what the connections carry from the outputs read last."""
        return [
            source.reader.values[src]
            if factor == 1.0 and offset == 0.0
            else factor * source.reader.values[src] + offset
            for _, _, source, src, factor, offset in self.places
        ]

    def _check_bound(self, values, time: float, carried: bool) -> None:
        for index, value in enumerate(values):
            if not (abs(value) <= self.bound):  # also NaN
                raise LoopFailure(out_of_bound(self, time, index, value, carried))

    def evaluate(self, u, time: float) -> list:
        """``g(u)``: the inputs ``u`` set, the loop's outputs read again at ``time``."""
        self._check_bound(u, time, False)
        for value, (target, dst, _, _, _, _) in zip(u, self.places):
            target.in_buf[dst] = value
        for target in self.targets:
            target.send_inputs(time)
        for source in self.sources:
            source.read_outputs(time)
        self.evaluations += 1
        g = self.carried()
        self._check_bound(g, time, True)
        return g

    def _jacobian(self, u, r, time: float) -> list:
        """The forward-difference Jacobian of ``r = g - u`` at ``u`` (columns of one evaluation each)."""
        columns = []
        for j in range(self.n):
            shifted = list(u)
            shifted[j] = u[j] + _FD_STEP * max(abs(u[j]), 1.0)
            delta = shifted[j] - u[j]  # the step as the floats took it
            g = self.evaluate(shifted, time)
            columns.append([((g[i] - shifted[i]) - r[i]) / delta for i in range(self.n)])
        return [[columns[j][i] for j in range(self.n)] for i in range(self.n)]

    def solve(self, time: float, evaluate_first: bool = False) -> None:
        """Make the loop consistent at ``time`` (the module docstring), or raise :class:`LoopFailure`.

        ``evaluate_first``: ``g`` of the current inputs is evaluated (in initialization, where no
        step has just read the outputs at these inputs)."""
        u = self.inputs()
        g = self.evaluate(u, time) if evaluate_first else self.carried()
        if not self.solving:
            self._check_bound(g, time, True)
            return
        r = [gj - uj for gj, uj in zip(g, u)]
        norm = residual_norm(r, u)
        newton = self.jacobian is not None
        iterations = 0
        while norm > self.tolerance:
            if iterations == self.max_iterations:
                raise LoopFailure(not_converged(self, time, norm, iterations))
            iterations += 1
            if not newton:
                u_next = g
                g = self.evaluate(u_next, time)
                r_next = [gj - uj for gj, uj in zip(g, u_next)]
                norm_next = residual_norm(r_next, u_next)
                if norm_next > FAST_CONTRACTION * norm:
                    newton, self.jacobian = True, None
            else:
                if self.jacobian is None:
                    self.jacobian = self._jacobian(u, r, time)
                s = newton_step(self.jacobian, r)
                if s is None:  # singular: a fixed-point step, and a new Jacobian after it
                    s, self.jacobian = r, None
                u_next = [uj + sj for uj, sj in zip(u, s)]
                g = self.evaluate(u_next, time)
                r_next = [gj - uj for gj, uj in zip(g, u_next)]
                norm_next = residual_norm(r_next, u_next)
                if self.jacobian is not None:
                    if norm_next > NEWTON_PROGRESS * norm:
                        self.jacobian = None
                    else:
                        broyden_update(self.jacobian, s, [a - b for a, b in zip(r_next, r)])
            u, r, norm = u_next, r_next, norm_next
        self.iterations += iterations
