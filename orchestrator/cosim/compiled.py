"""The compiled stepping loop: the master's steps in C (``stepper.c``) for the Float64 fast path.

The Python loop of :mod:`.algorithm` costs about 4 us of interpreter work per FMU and step
(closures, ctypes calls, status checks); on the native twins that is more than the FMUs'
own work. :class:`CompiledLoop` runs the same steps in C on the same buffers: the Python
slots' ctypes arrays for the inputs and outputs, the FMUs' C functions, the same order,
times ``t0 + k h`` and checks, so a run gives the same values, bit for bit. Python sees the
run between calls only: at events, at the end of a block of at most :data:`BLOCK_STEPS`
steps (interrupts, progress, the log) and at a failure, which it raises as the Python loop
would (:meth:`CompiledLoop.raise_failure`). The observed outputs of the steps of a block
come back as rows, one per logged point, for the observers to log in one batch.

It applies to systems of co-simulation instances (FMI 2.0 or 3.0) connected by 64-bit floats
whose observed outputs are Float64 scalars (:func:`unsupported`); the library is built on
first use with the machine's C compiler and cached (:func:`stepper_library`). Without a
compiler, or for other systems, the Python loop runs (docs/orchestrator.md).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from .algorithm import Slot, is_float_link, raise_non_finite, raise_status
from .c_build import c_compiler, compile_c

SOURCE = Path(__file__).with_name("stepper.c")
# The steps of one call: a block's log rows are encoded while the next block runs; at 1 ms
# steps on the native twins a block takes about 5 ms of wall time.
BLOCK_STEPS = 1000

_c_double_p = ctypes.POINTER(ctypes.c_double)
_c_vr_p = ctypes.POINTER(ctypes.c_uint)

# Progress.outcome and .call (stepper.c)
RAN, FAILED_STATUS, NOT_FINITE, TERMINATE_REQUESTED, LOOP_NOT_CONVERGED, LOOP_DIVERGED = range(6)
CALL_SET, CALL_STEP, CALL_GET = range(3)


class _Link(ctypes.Structure):
    _fields_ = [
        ("source", _c_double_p),
        ("target", ctypes.c_size_t),
        ("transformed", ctypes.c_int),
        ("factor", ctypes.c_double),
        ("offset", ctypes.c_double),
    ]


class _Slot(ctypes.Structure):
    _fields_ = [
        ("component", ctypes.c_void_p),
        ("fmi3", ctypes.c_int),
        ("ratio", ctypes.c_long),
        ("set_real", ctypes.c_void_p),
        ("get_real", ctypes.c_void_p),
        ("do_step", ctypes.c_void_p),
        ("n_in", ctypes.c_size_t),
        ("in_vrs", _c_vr_p),
        ("in_values", _c_double_p),
        ("n_links", ctypes.c_size_t),
        ("links", ctypes.POINTER(_Link)),
        ("n_out", ctypes.c_size_t),
        ("out_vrs", _c_vr_p),
        ("out_values", _c_double_p),
        ("n_observed", ctypes.c_size_t),
        ("period", ctypes.c_long),
        ("record", _c_double_p),
        ("rows", ctypes.c_size_t),
    ]


class _Progress(ctypes.Structure):
    _fields_ = [
        ("step", ctypes.c_long),
        ("slot", ctypes.c_long),
        ("outcome", ctypes.c_int),
        ("call", ctypes.c_int),
        ("status", ctypes.c_int),
        ("loop", ctypes.c_long),
    ]


class _Loop(ctypes.Structure):
    _fields_ = [
        ("n", ctypes.c_size_t),
        ("target_slot", ctypes.POINTER(ctypes.c_long)),
        ("target", ctypes.POINTER(ctypes.c_size_t)),
        ("source", ctypes.POINTER(_c_double_p)),
        ("transformed", ctypes.POINTER(ctypes.c_int)),
        ("factor", _c_double_p),
        ("offset", _c_double_p),
        ("n_targets", ctypes.c_size_t),
        ("targets", ctypes.POINTER(ctypes.c_long)),
        ("n_sources", ctypes.c_size_t),
        ("sources", ctypes.POINTER(ctypes.c_long)),
        ("period", ctypes.c_long),
        ("solve", ctypes.c_int),
        ("tolerance", ctypes.c_double),
        ("bound", ctypes.c_double),
        ("max_iterations", ctypes.c_long),
        ("has_jacobian", ctypes.c_int),
        ("jacobian", _c_double_p),
        ("work", _c_double_p),
        ("residual", ctypes.c_double),
        ("failed_unknown", ctypes.c_long),
        ("failed_value", ctypes.c_double),
        ("failed_carried", ctypes.c_int),
        ("iterations", ctypes.c_long),
        ("evaluations", ctypes.c_long),
    ]


def _array(ctype, values):
    return (ctype * max(1, len(values)))(*values)


class _CompiledLoops:
    """The :class:`~fuzzyslip.cosim.loop_solver.LoopSolver` s of a run as ``stepper.c``'s table, their
    Jacobians carried over from the Python solvers (initialization may have made them)."""

    def __init__(self, loops, slots):
        position = {id(slot): i for i, slot in enumerate(slots)}
        self.solvers = [solver for solver, _ in loops]
        self.table = (_Loop * max(1, len(loops)))()
        self._keep: list = []  # the arrays the table points into
        for entry, (solver, period) in zip(self.table, loops):
            n, places = solver.n, solver.places
            arrays = [
                _array(ctypes.c_long, [position[id(target)] for target, *_ in places]),
                _array(ctypes.c_size_t, [dst for _, dst, *_ in places]),
                _array(
                    _c_double_p,
                    [
                        ctypes.cast(ctypes.addressof(source.reader.buf) + 8 * src, _c_double_p)
                        for _, _, source, src, _, _ in places
                    ],
                ),
                _array(ctypes.c_int, [int(f != 1.0 or o != 0.0) for *_, f, o in places]),
                _array(ctypes.c_double, [f for *_, f, _ in places]),
                _array(ctypes.c_double, [o for *_, o in places]),
                _array(ctypes.c_long, [position[id(slot)] for slot in solver.targets]),
                _array(ctypes.c_long, [position[id(slot)] for slot in solver.sources]),
                _array(
                    ctypes.c_double, [v for row in solver.jacobian for v in row] if solver.jacobian else [0.0] * n * n
                ),
                (ctypes.c_double * (8 * n + n * n))(),
            ]
            self._keep.append(arrays)
            entry.n = n
            (entry.target_slot, entry.target, entry.source, entry.transformed, entry.factor, entry.offset) = arrays[:6]
            entry.n_targets, entry.targets = len(solver.targets), arrays[6]
            entry.n_sources, entry.sources = len(solver.sources), arrays[7]
            entry.period, entry.solve = period, int(solver.solving)
            entry.tolerance, entry.bound, entry.max_iterations = solver.tolerance, solver.bound, solver.max_iterations
            entry.has_jacobian = int(solver.jacobian is not None)
            entry.jacobian, entry.work = arrays[8], arrays[9]

    def counts(self) -> list:
        """Per loop: the iterations and evaluations ``stepper.c`` did."""
        return [(entry.iterations, entry.evaluations) for entry in self.table[: len(self.solvers)]]

    def raise_failure(self, index: int, outcome: int, time: float) -> None:
        """Raise what the Python solver raises for the loop ``index``'s failure at ``time``."""
        from .loop_solver import LoopFailure, not_converged, out_of_bound

        solver, entry = self.solvers[index], self.table[index]
        if outcome == LOOP_NOT_CONVERGED:
            raise LoopFailure(not_converged(solver, time, entry.residual, entry.max_iterations))
        raise LoopFailure(
            out_of_bound(solver, time, entry.failed_unknown, entry.failed_value, bool(entry.failed_carried))
        )


def cache_dir() -> Path:
    """Where the built library is kept: ``$XDG_CACHE_HOME/fuzzyslip/stepper`` (``~/.cache/...``)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "fuzzyslip" / "stepper"


@functools.cache
def stepper_library():
    """``fuzzyslip_steps`` from the library built from :data:`SOURCE` (once per source digest,
    into :func:`cache_dir`), or None without a C compiler (the Python loop runs then)."""
    if c_compiler() is None:
        return None
    source = SOURCE.read_bytes()
    digest = hashlib.sha256(source).hexdigest()[:16]
    library = cache_dir() / f"stepper-{digest}{'.dll' if sys.platform == 'win32' else '.so'}"
    if not library.exists():
        library.parent.mkdir(parents=True, exist_ok=True)
        # built beside its final name and renamed: runs starting together never load half a file
        with tempfile.TemporaryDirectory(dir=library.parent) as folder:
            built = compile_c(SOURCE, Path(folder) / library.name, "the compiled stepping loop", ("-shared", "-fPIC"))
            os.replace(built, library)
    steps = ctypes.CDLL(str(library)).fuzzyslip_steps
    steps.argtypes = [
        ctypes.POINTER(_Slot),
        ctypes.c_size_t,
        ctypes.POINTER(_Loop),
        ctypes.c_size_t,
        ctypes.c_int,
        ctypes.c_double,
        ctypes.c_double,
        ctypes.c_long,
        ctypes.c_long,
        ctypes.POINTER(_Progress),
    ]
    steps.restype = ctypes.c_int
    return steps


def unsupported(system) -> str | None:
    """Why the compiled loop cannot run ``system`` (None: it can)."""
    for name, instance in system.instances.items():
        if instance.model_exchange:
            return f"instance '{name}' is integrated by the master (Model Exchange)"
    for link in system.links:
        if not is_float_link(link):
            return f"instance '{link.target.name}' has inputs connected that are not 64-bit floats"
    return None


def first_point_at(time: float, k: int, t0: float, h: float) -> int:
    """The first communication point after ``k`` at or past ``time`` (``t0 + j h >= time``, ``j > k``):
    where a block must end for an event at ``time`` to be written before its step."""
    if time == math.inf:
        return sys.maxsize
    j = k + 1  # also for a ramp in progress (time -inf): it writes at every point
    if t0 + j * h >= time:
        return j
    j = max(j, math.ceil((time - t0) / h) - 1)
    while t0 + j * h < time:
        j += 1
    while j > k + 1 and t0 + (j - 1) * h >= time:
        j -= 1
    return j


def _address(function) -> int | None:
    return ctypes.cast(function, ctypes.c_void_p).value


class CompiledLoop:
    """The steps of a run in C on the slots' buffers (the module docstring).

    Parameters
    ----------
    steps : ctypes function
        ``fuzzyslip_steps`` (:func:`stepper_library`).
    slots : list of Slot
        The algorithm's slots in stepping order, their readers' first ``n_observed`` outputs
        the observed ones.
    jacobi : bool
        Jacobi (all write, all step, all read) rather than Gauss-Seidel.
    t0, h : float
        The run's start and communication step.
    periods : dict
        Slot name -> its logging period in steps (its outputs are recorded at the points ``k``
        with ``k % period == 0``), in the order the observers get them; slots not in it record
        nothing.
    """

    def __init__(self, steps, slots: list[Slot], jacobi: bool, t0: float, h: float, periods: dict, loops=()):
        self._steps, self.slots, self._jacobi, self.t0, self.h = steps, slots, int(jacobi), t0, h
        self._loops = _CompiledLoops(loops, slots)
        self._n_loops = len(loops)
        observing = {slot.name for slot in slots if slot.n_observed}
        self.periods = {name: period for name, period in periods.items() if name in observing}
        self._table = (_Slot * len(slots))()
        self._links = []  # kept alive: the table points into them
        for entry, slot in zip(self._table, slots):
            plan = [(source, src, dst, 0, 1.0, 0.0) for source, src, dst in slot.copy_plan]
            plan += [(source, src, dst, 1, f, o) for source, src, dst, f, o in slot.transformed_plan]
            links = (_Link * len(plan))(
                *(
                    _Link(ctypes.cast(ctypes.addressof(source.reader.buf) + 8 * src, _c_double_p), dst, kind, f, o)
                    for source, src, dst, kind, f, o in plan
                )
            )
            self._links.append(links)
            instance = slot.instance
            entry.component = slot.component
            entry.fmi3 = int(slot.fmi3)
            entry.ratio = slot.ratio
            entry.set_real = _address(instance.raw_function("fmi2SetReal", "fmi3SetFloat64"))
            entry.get_real = _address(instance.raw_function("fmi2GetReal", "fmi3GetFloat64"))
            entry.do_step = _address(instance.raw_function("fmi2DoStep", "fmi3DoStep"))
            entry.n_in = slot.n_in
            entry.in_vrs = ctypes.cast(slot.in_vr_array, _c_vr_p)
            entry.in_values = ctypes.cast(slot.in_buf, _c_double_p)
            entry.n_links, entry.links = len(plan), links
            entry.n_out = slot.reader.count
            entry.out_vrs = ctypes.cast(slot.reader.vrs, _c_vr_p)
            entry.out_values = ctypes.cast(slot.reader.buf, _c_double_p)
            entry.n_observed = slot.n_observed if slot.name in self.periods else 0
            entry.period = self.periods.get(slot.name, 1)
        self._progress = _Progress()
        self._position = {slot.name: i for i, slot in enumerate(slots)}
        self._records: dict = {}
        self._block_start = 0
        self.step_in_progress: int | None = None

    # what the step watchdog reads while a block runs (its thread runs: ctypes releases the lock)
    @property
    def step(self) -> int | None:
        return self._progress.step if self.step_in_progress is not None else None

    @property
    def current(self) -> str:
        return self.slots[self._progress.slot].name

    @property
    def time(self) -> float:
        return self.t0 + self._progress.step * self.h

    def run(self, k_begin: int, k_end: int) -> tuple[int, list]:
        """Steps ``k_begin .. k_end - 1``: how they ended (:data:`RAN`: all done) and the block
        of their logged points (:meth:`recorded`)."""
        self._records, self._block_start = {}, k_begin
        for entry, slot in zip(self._table, self.slots):
            if entry.n_observed:
                period = entry.period
                self._records[slot.name] = np.empty((k_end // period - k_begin // period, entry.n_observed))
                entry.record = self._records[slot.name].ctypes.data_as(_c_double_p)
        self._progress.step = k_begin
        self.step_in_progress = k_begin
        outcome = self._steps(
            self._table,
            len(self.slots),
            self._loops.table,
            self._n_loops,
            self._jacobi,
            self.t0,
            self.h,
            k_begin,
            k_end,
            self._progress,
        )
        self.step_in_progress = None
        return outcome, self.recorded()

    def recorded(self) -> list:
        """The points the last (or the running) :meth:`run` completed as a block for
        :meth:`~fuzzyslip.cosim.interfaces.Observer.observe_block`: per recording slot, in the
        order of ``periods``, ``(name, points, times, rows)``."""
        block, times = [], {}
        for name in self.periods:
            entry = self._table[self._position[name]]
            first = (self._block_start // entry.period + 1) * entry.period
            points = range(first, first + entry.rows * entry.period, entry.period)
            if points not in times:  # t0 + k h as the Python loop computes it (the same float operations)
                times[points] = (self.t0 + np.arange(first, points.stop, entry.period) * self.h).tolist()
            block.append((name, points, times[points], self._records[name][: len(points)]))
        return block

    def loop_counts(self) -> list:
        """Per algebraic loop: the iterations and evaluations its compiled solver did."""
        return self._loops.counts()

    @property
    def failed_step(self) -> int:
        """The step the last :meth:`run` stopped in (after a failure): the points before it are complete."""
        return self._progress.step

    def raise_failure(self, outcome: int) -> None:
        """Raise what the Python loop raises for the failure the last :meth:`run` returned."""
        progress = self._progress
        if outcome in (LOOP_NOT_CONVERGED, LOOP_DIVERGED):
            self._loops.raise_failure(progress.loop, outcome, self.t0 + progress.step * self.h + self.h)
        slot = self.slots[progress.slot]
        instance = slot.instance
        t = self.t0 + progress.step * self.h
        after = t + slot.ratio * self.h
        if progress.loop >= 0:  # an FMU call of a loop's solver: at the point after the step
            t = after = t + self.h
        if outcome == TERMINATE_REQUESTED:
            raise instance.termination_requested(t)
        if outcome == NOT_FINITE:
            raise_non_finite(slot.reader.values, slot.reader.names, slot.name, after)
        function = {CALL_SET: slot.set_real_name, CALL_STEP: instance.function_name("doStep")}.get(
            progress.call, slot.reader.function
        )
        raise_status(instance, progress.status, function, after if progress.call == CALL_GET else t)
