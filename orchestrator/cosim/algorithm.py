"""Master algorithms: how the system steps (Gauss-Seidel or Jacobi), with lean FMI calls.

Value references and ctypes buffers are resolved once; each step calls the raw FMI
functions (fmpy's helpers build new arrays per call) and checks every status. Connections
of 64-bit floats (FMI 2.0 Real, FMI 3.0 Float64, in any mix) go through this fast path;
connections of other types use fmpy's typed helpers.

Multi-rate: an instance whose own step is ``r`` run steps steps only at the communication
points ``t_k`` with ``k % r == 0``, from ``t_k`` over ``r h``. Its inputs are sampled there
(what it is given between its points is never seen) and its outputs, read after its step,
hold until its next step (sample-and-hold at both ends). Gauss-Seidel keeps the stepping
order among the instances stepping at a point; Jacobi gives them all the outputs held at
the point.
"""

from __future__ import annotations

import ctypes
import math
from abc import ABC, abstractmethod

from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

from .errors import FuzzyslipError
from .fmu import STATUS_LABELS, accessor_kind
from .fmu_info import distinct_variables, is_float64, variable_shape
from .system import System

_WARNING = 1


def unconverted(function):
    """``function`` (an fmpy-loaded FMI function returning a status) without argument types.

    ctypes converts every argument by its declared type at every call (half the cost of a
    GetReal); the fast paths instead pass objects already of the C types: the instance as a
    ``c_void_p``, arrays, ``c_size_t`` counts, ``c_double`` times, an int Boolean.
    """
    address = ctypes.cast(function, ctypes.c_void_p).value
    if address is None:
        raise FuzzyslipError(f"{function}: a NULL FMI function pointer", category="fmu")
    return ctypes.CFUNCTYPE(ctypes.c_int)(address)


def raise_non_finite(values, names, instance: str, time: float) -> None:
    """Stop on the NaN or infinite output among ``values`` (whose sum is not finite): it would
    spread through every connection."""
    for name, value in zip(names, values):
        if not math.isfinite(value):
            raise FuzzyslipError(
                f"instance '{instance}': output '{name}' is {value} at t = {time:g}; the run "
                f"stops here (the log holds every step before)",
                category="fmu",
            )


def raise_status(instance, status: int, function: str, time) -> None:
    """The error for a status worse than warning (and no further calls after fmi2Fatal)."""
    label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)
    raise instance.failure(function, label, time)


class OutputReader:
    """Reads a fixed set of Real outputs of one instance with one fmi2GetReal into a buffer.

    Used for the connected (and, when every step is logged, the observed) outputs of every
    instance at every step, and for the observed outputs at every logged step; the status
    and the finiteness of the values are checked. ``values`` is the buffer as a float
    memoryview, which Python sums and indexes several times faster than the ctypes array.
    """

    def __init__(self, instance, names, vrs):
        self.instance, self.names, self.count = instance, list(names), len(vrs)
        self.vrs = (fmi2ValueReference * self.count)(*vrs)
        self.buf = (fmi2Real * self.count)()
        self.values = memoryview(self.buf).cast("B").cast("d")
        self.function = instance.function_name("getReal" if not instance.fmi3 else "getFloat64")
        self.component = ctypes.c_void_p(instance.slave.component)
        self.n = ctypes.c_size_t(self.count)
        get_real = unconverted(instance.raw_function("fmi2GetReal", "fmi3GetFloat64"))
        if instance.fmi3:  # fmi3GetFloat64 also takes the number of values
            self.get_real = lambda component, vrs, n, buf: get_real(component, vrs, n, buf, n)
        else:
            self.get_real = get_real

    # Runs for every instance at every step: the status is compared inline and the raw
    # C function is called without ctypes' argument conversion (:func:`unconverted`).
    def read(self, time):
        if self.count:
            status = self.get_real(self.component, self.vrs, self.n, self.buf)
            if status > _WARNING:
                raise_status(self.instance, status, self.function, time)
            if not math.isfinite(sum(self.values)):
                raise_non_finite(self.values, self.names, self.instance.name, time)
        return self.values


class TypedReader:
    """Reads the observed outputs that are not Float64 scalars (the other types, FMI 3.0 arrays)
    with fmpy's typed getters, one call per accessor type and logged step (statuses checked);
    :meth:`read` gives their values in the order of ``variables``, arrays flat (row-major)."""

    def __init__(self, instance, variables):
        self.instance, self.count = instance, len(variables)
        groups: dict = {}
        for index, v in enumerate(variables):
            kind = accessor_kind(v, instance.fmi3)
            groups.setdefault(kind, []).append(
                (index, v.valueReference, math.prod(variable_shape(v)), bool(v.dimensions))
            )
        # per accessor: its value references, their number of values, and where each variable's go
        self.plan = [
            (kind, [vr for _, vr, _, _ in group], sum(n for _, _, n, _ in group), group)
            for kind, group in groups.items()
        ]

    def read(self, time) -> list:
        out: list = [None] * self.count
        for kind, vrs, total, group in self.plan:
            values = self.instance.get_values(kind, vrs, total, time)
            at = 0
            for index, _, n, array in group:
                out[index] = values[at : at + n] if array else values[at]
                at += n
        return out


class Slot:
    """One instance in the stepping order with its resolved buffers."""

    def __init__(self, instance, ratio: int):
        self.instance = instance
        self.name = instance.name
        self.ratio = ratio  # its own step in run steps (multi-rate)
        self.component = instance.slave.component
        set_real = unconverted(instance.raw_function("fmi2SetReal", "fmi3SetFloat64"))
        self.set_real_name = instance.function_name("setFloat64" if instance.fmi3 else "setReal")
        if instance.fmi3:  # fmi3SetFloat64 also takes the number of values
            self.set_real = lambda component, vrs, n, buf: set_real(component, vrs, n, buf, n)
        else:
            self.set_real = set_real
        self.fmi3 = instance.fmi3
        # a Model Exchange instance steps through its solver (Python), a co-simulation one
        # through its FMU's doStep (FMI 2.0: the raw C function)
        self.python_step = instance.fmi3 or instance.model_exchange
        self.do_step = None if self.python_step else instance.raw_function("fmi2DoStep", "fmi3DoStep")
        self.exit_initialization = (
            instance.exit_initialization
            if instance.model_exchange
            else instance.raw_function("fmi2ExitInitializationMode", "fmi3ExitInitializationMode")
        )
        self.exit_initialization_name = instance.function_name("exitInitializationMode")
        # Real outputs read for connections (reader.values holds them after read_outputs())
        self.out_vrs: list[int] = []
        self.out_names: list[str] = []
        self.out_index: dict[int, int] = {}
        self.reader: OutputReader  # these three are made by finish()
        # Real inputs: one SetReal per exchange
        self.in_vrs: list[int] = []
        self.in_names: list[str] = []
        self.in_buf: ctypes.Array
        # per Float64 link into this slot (by id): (source slot, source index, target index)
        self.link_places: dict[int, tuple] = {}
        self.copy_plan: list[tuple] = []  # (source slot, source index, target index)
        self.transformed_plan: list[tuple] = []  # (source slot, source index, target index, factor, offset)
        self.other_links: list = []  # non-Real links: (Link)
        self.n_observed = 0  # the reader's first outputs are the observed ones
        self.observed_values: memoryview[float]

    def add_output(self, variable) -> int:
        """The index of a Real output in the reader's buffer (added if new)."""
        vr = variable.valueReference
        if vr not in self.out_index:
            self.out_index[vr] = len(self.out_vrs)
            self.out_vrs.append(vr)
            self.out_names.append(variable.name)
        return self.out_index[vr]

    def finish(self) -> None:
        """Allocate the buffers (the readers of every slot exist before :meth:`compile`)."""
        self.reader = OutputReader(self.instance, self.out_names, self.out_vrs)
        self.observed_values = self.reader.values[: self.n_observed]
        self.n_in = len(self.in_vrs)
        self.in_vr_array = (fmi2ValueReference * self.n_in)(*self.in_vrs)
        self.in_buf = (fmi2Real * self.n_in)()

    def check(self, status: int, function: str, time) -> None:
        if status > _WARNING:
            raise_status(self.instance, status, function, time)

    def read_outputs(self, time) -> None:
        self.reader.read(time)

    # write_inputs and step run for every instance at every step: they are closures over
    # their buffers and the FMU's C functions (called without conversion), statuses compared inline,
    # built once here (a closure's local lookups cost a fraction of attribute lookups).
    def compile(self) -> None:
        """Build :attr:`write_inputs` (None when the instance has no inputs), :attr:`send_inputs`
        (set the Float64 inputs to the values in ``in_buf``, for the loop solver) and :attr:`step`."""
        copies = [(source.reader.values, src, dst) for source, src, dst in self.copy_plan]
        transformed = [
            (source.reader.values, src, dst, factor, offset)
            for source, src, dst, factor, offset in self.transformed_plan
        ]
        buf, n, vrs, set_real = self.in_buf, self.n_in, self.in_vr_array, self.set_real
        component, count = ctypes.c_void_p(self.component), ctypes.c_size_t(self.n_in)
        others, check, set_real_name = self.other_links, self.check, self.set_real_name

        def write_inputs(time) -> None:
            for values, src, dst in copies:
                buf[dst] = values[src]
            for values, src, dst, factor, offset in transformed:
                buf[dst] = factor * values[src] + offset
            if n:
                status = set_real(component, vrs, count, buf)
                if status > _WARNING:
                    check(status, set_real_name, time)
            for link in others:
                value = link.source.get_value(link.source_variable.name, time)
                if link.factor != 1.0 or link.offset != 0.0:  # floats only (build_system checks)
                    value = link.factor * value + link.offset
                link.target.set_value(link.target_variable.name, value, time)

        def send_inputs(time) -> None:  # the loop solver's: in_buf as it is, one SetReal
            if n:
                status = set_real(component, vrs, count, buf)
                if status > _WARNING:
                    check(status, set_real_name, time)

        self.write_inputs = write_inputs if (n or others) else None
        self.send_inputs = send_inputs
        name, instance = self.name, self.instance
        c_double = ctypes.c_double

        # FMI 3.0's doStep has out-arguments (a request to terminate among them); a Model
        # Exchange instance integrates
        if self.python_step:

            def step(t: float, h: float, watchdog=None) -> None:
                if watchdog is not None:
                    watchdog.current = name
                instance.do_step(t, h)
        else:
            do_step = unconverted(self.do_step)

            def step(t: float, h: float, watchdog=None) -> None:
                if watchdog is not None:
                    watchdog.current = name
                status = do_step(component, c_double(t), c_double(h), fmi2True)
                if status > _WARNING:
                    check(status, "fmi2DoStep", t)

        self.step = step

    def write_all_inputs(self, time) -> None:
        if self.write_inputs is not None:
            self.write_inputs(time)


def is_float_link(link) -> bool:
    """A connection of 64-bit floats at both ends (FMI 2.0 Real, FMI 3.0 Float64): the fast path's;
    the others go through fmpy's typed helpers."""
    return is_float64(link.source_variable) and is_float64(link.target_variable)


def make_slots(system: System, observed: dict | None = None) -> list[Slot]:
    """The instances in stepping order with their buffers.

    ``observed`` (instance -> Real output variables): outputs to read after every step
    along with the connected ones, first in each reader's buffer
    (``slot.observed_values``), so that logging every step costs no extra fmi2GetReal.
    """
    scenario = system.scenario
    slots = {name: Slot(inst, scenario.step_ratio(name)) for name, inst in system.instances.items()}
    for name, variables in (observed or {}).items():
        for variable in variables:
            slots[name].add_output(variable)
        slots[name].n_observed = len(slots[name].out_vrs)
    for link in system.links:
        src, dst = slots[link.source.name], slots[link.target.name]
        if not is_float_link(link):
            dst.other_links.append(link)
            continue
        index = src.add_output(link.source_variable)
        dst.link_places[id(link)] = (src, index, len(dst.in_vrs))
        if link.factor != 1.0 or link.offset != 0.0:
            dst.transformed_plan.append((src, index, len(dst.in_vrs), link.factor, link.offset))
        else:
            dst.copy_plan.append((src, index, len(dst.in_vrs)))
        dst.in_vrs.append(link.target_variable.valueReference)
        dst.in_names.append(link.target_variable.name)
    for slot in slots.values():
        slot.finish()
    for slot in slots.values():
        slot.compile()
    return [slots[name] for name in scenario.order]


class Algorithm(ABC):
    """How a system steps (after libcosim's ``algorithm.hpp``): the master's calls, in order.

    1. ``Algorithm(slots, coupling)``: the instances' slots (:func:`make_slots`) in the scenario's
       order, after every instance is instantiated, its start values set and initialization
       entered; ``coupling`` (a :class:`~fuzzyslip.cosim.coupling.LoopPlan`) says in which order
       the initialization exchanges and which loops are solved.
    2. :meth:`exchange_and_exit_initialization` once, at the start time ``t0``: the initial
       output exchange and every instance's exit from initialization.
    3. :meth:`step` for ``k = 0 .. n - 1`` at ``t = t0 + k h``, after the manipulators' writes at
       ``t`` and before the observers read the point ``k + 1``. Without multi-rate instances the
       master calls :meth:`step_all` instead (the same step, without the choice of who steps).
       A step ends with the algebraic loops solved at the point it reached.

    A step raises :class:`~fuzzyslip.cosim.errors.FuzzyslipError` on a failed FMU call (then
    only freeing follows), :class:`~fuzzyslip.cosim.loop_solver.LoopFailure` for a loop that does
    not converge and :class:`~fuzzyslip.cosim.errors.RunStopped` when an FMU ends the run.
    """

    def __init__(self, slots, coupling):
        self.slots = slots
        self.multi_rate = any(slot.ratio > 1 for slot in slots)
        # per slot, in order: its input writer (None without inputs), its step, its output reader
        # (None without outputs to read)
        self.plan = [(slot.write_inputs, slot.step, slot.reader.read if slot.reader.count else None) for slot in slots]
        self.initialization = coupling.initialization
        self.loops = coupling.loops  # (solver, period)
        self.solvers = [solver for solver, _ in self.loops]

    def read_all(self, t: float) -> None:
        for slot in self.slots:
            slot.read_outputs(t)

    def exchange_and_exit_initialization(self, t0: float) -> None:
        """The initial output exchange at ``t0`` and every instance's exit from initialization,
        both algorithms alike (docs/orchestrator.md): the outputs that depend on no input read,
        then the instances in the coupling's order, each given its inputs, exited and read; a
        group that depends on itself is iterated to consistency in Initialization Mode, exited,
        and iterated again. Then the loops are solved at ``t0``."""

        def exit_initialization(slot) -> None:
            slot.check(slot.exit_initialization(slot.component), slot.exit_initialization_name, t0)

        self.read_all(t0)
        for group, solver in self.initialization:
            if solver is None:
                for slot in group:
                    slot.write_all_inputs(t0)
                    exit_initialization(slot)
                    slot.read_outputs(t0)
                continue
            for slot in group:
                slot.write_all_inputs(t0)
            for slot in group:
                slot.read_outputs(t0)
            solver.solve(t0, evaluate_first=True)
            for slot in group:
                exit_initialization(slot)
            for slot in group:
                slot.read_outputs(t0)
            solver.solve(t0, evaluate_first=True)  # an FMU may compute its outputs as it exits
        for solver in self.solvers:
            if solver.solving:
                solver.solve(t0, evaluate_first=True)

    @abstractmethod
    def step_all(self, t: float, h: float, watchdog=None) -> None:
        """Every instance steps from ``t`` over ``h``, inputs written and outputs read around it."""

    @abstractmethod
    def step_multi_rate(self, stepping, t: float, h: float, watchdog=None) -> None:
        """The ``stepping`` slots step from ``t``, each over its own ``ratio * h``."""

    def step(self, k: int, t: float, h: float, watchdog=None) -> None:
        """The step from communication point ``k`` (at ``t``) to ``k + 1``: the instances whose
        own step starts at ``k`` (all of them without multi-rate)."""
        if self.multi_rate:
            self.step_multi_rate([slot for slot in self.slots if k % slot.ratio == 0], t, h, watchdog)
            point = k + 1
            for solver, period in self.loops:
                if point % period == 0:
                    solver.solve(t + h)
        else:
            self.step_all(t, h, watchdog)


class GaussSeidel(Algorithm):
    """Each instance reads its sources right before its own step (the order of docs/orchestrator.md)."""

    def step_all(self, t: float, h: float, watchdog=None) -> None:
        after = t + h
        for write, step, read in self.plan:
            if write is not None:
                write(t)
            step(t, h, watchdog)
            if read is not None:
                read(after)
        for solver in self.solvers:
            solver.solve(after)

    def step_multi_rate(self, stepping, t: float, h: float, watchdog=None) -> None:
        for slot in stepping:
            slot.write_all_inputs(t)
            slot.step(t, slot.ratio * h, watchdog)
            slot.read_outputs(t + slot.ratio * h)


class Jacobi(Algorithm):
    """All instances read the outputs of the previous communication point, then all step."""

    def step_all(self, t: float, h: float, watchdog=None) -> None:
        for write, _, _ in self.plan:
            if write is not None:
                write(t)
        for _, step, _ in self.plan:
            step(t, h, watchdog)
        after = t + h
        for _, _, read in self.plan:
            if read is not None:
                read(after)
        for solver in self.solvers:
            solver.solve(after)

    def step_multi_rate(self, stepping, t: float, h: float, watchdog=None) -> None:
        for slot in stepping:
            slot.write_all_inputs(t)
        for slot in stepping:
            slot.step(t, slot.ratio * h, watchdog)
        for slot in stepping:
            slot.read_outputs(t + slot.ratio * h)


ALGORITHMS: dict[str, type[GaussSeidel] | type[Jacobi]] = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}


def observed_outputs(system: System, selected=None, fast: bool = True) -> dict:
    """Per instance: the output variables to observe (fmpy ScalarVariables), each once
    whatever its aliases (:func:`distinct_variables`): with ``fast``, the Float64 scalars (read
    into the master's buffers), else all the others (other types, arrays; :class:`TypedReader`).
    Binary outputs are logged too (as bytes); clocks are not values.

    ``selected(instance, variable) -> bool`` filters them (default: all); instances left
    with none are not observed.
    """
    plan = {}
    for name, instance in system.instances.items():
        md = instance.model_description
        # a Model Exchange instance with log_states: its continuous states as well
        states = {u.variable.derivative.name for u in md.derivatives} if instance.logs_states else set()
        outs = [
            v
            for v in distinct_variables(md)
            if (v.causality == "output" or v.name in states)
            and is_float64(v) == fast
            and v.type != "Clock"
            and (selected is None or selected(name, v.name))
        ]
        if outs:
            plan[name] = outs
    return plan
