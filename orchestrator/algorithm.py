"""Master algorithms: how the system steps (Gauss-Seidel or Jacobi), with lean FMI calls.

Value references and ctypes buffers are resolved once; each step calls the raw fmi2
functions (fmpy's helpers build new arrays per call) and checks every status. Real
connections go through this fast path; connections of other types use fmpy's helpers.
"""
from __future__ import annotations

import math

from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

from .errors import FuzzyslipError
from .fmu import STATUS_LABELS
from .system import System

_WARNING = 1


def check_finite(values, names, instance: str, time: float) -> None:
    """Stop on a NaN or infinite output: it would spread through every connection."""
    if math.isfinite(sum(values)):
        return
    for name, value in zip(names, values):
        if not math.isfinite(value):
            raise FuzzyslipError(f"instance '{instance}': output '{name}' is {value} at t = {time:g}; the run "
                                 f"stops here (the log holds every step before)")


class Slot:
    """One instance in the stepping order with its resolved buffers."""

    def __init__(self, instance):
        self.instance = instance
        self.name = instance.name
        functions = instance.slave._functions
        self.component = instance.slave.component
        self.get_real = functions["fmi2GetReal"]
        self.set_real = functions["fmi2SetReal"]
        self.do_step = functions["fmi2DoStep"]
        self.exit_initialization = functions["fmi2ExitInitializationMode"]
        # Real outputs read for connections: filled by read_outputs()
        self.out_vrs: list[int] = []
        self.out_names: list[str] = []
        self.out_buf = None
        self.out_index: dict[int, int] = {}
        # Real inputs: one SetReal per exchange
        self.in_vrs: list[int] = []
        self.in_buf = None
        self.copy_plan: list[tuple] = []          # (source slot, source index, target index)
        self.transformed_plan: list[tuple] = []   # (source slot, source index, target index, factor, offset)
        self.other_links: list = []               # non-Real links: (Link)

    def finish(self) -> None:
        self.n_out, self.n_in = len(self.out_vrs), len(self.in_vrs)
        self.out_vr_array = (fmi2ValueReference * self.n_out)(*self.out_vrs)
        self.out_buf = (fmi2Real * self.n_out)()
        self.in_vr_array = (fmi2ValueReference * self.n_in)(*self.in_vrs)
        self.in_buf = (fmi2Real * self.n_in)()

    def check(self, status: int, function: str, time) -> None:
        if status > _WARNING:
            label = STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)
            if label == "fatal":
                self.instance.fatal = True
            raise self.instance.failure(function, label, time)

    # The three calls below run for every instance at every step: statuses are compared
    # inline and the raw ctypes functions (argtypes set by fmpy) take Python floats.
    def read_outputs(self, time) -> None:
        if self.n_out:
            status = self.get_real(self.component, self.out_vr_array, self.n_out, self.out_buf)
            if status > _WARNING:
                self.check(status, "fmi2GetReal", time)
            check_finite(self.out_buf, self.out_names, self.name, time)

    def write_inputs(self, time) -> None:
        buf = self.in_buf
        for source, src_index, dst_index in self.copy_plan:
            buf[dst_index] = source.out_buf[src_index]
        for source, src_index, dst_index, factor, offset in self.transformed_plan:
            buf[dst_index] = factor * source.out_buf[src_index] + offset
        if self.n_in:
            status = self.set_real(self.component, self.in_vr_array, self.n_in, buf)
            if status > _WARNING:
                self.check(status, "fmi2SetReal", time)
        for link in self.other_links:
            link.target.set_value(link.target_variable.name, link.source.get_value(link.source_variable.name, time),
                                  time)

    def step(self, t: float, h: float, watchdog=None) -> None:
        if watchdog is not None:
            watchdog.current = self.name
        status = self.do_step(self.component, t, h, fmi2True)
        if status > _WARNING:
            self.check(status, "fmi2DoStep", t)


def make_slots(system: System) -> list[Slot]:
    slots = {name: Slot(inst) for name, inst in system.instances.items()}
    for link in system.links:
        src, dst = slots[link.source.name], slots[link.target.name]
        if link.source_variable.type != "Real":
            dst.other_links.append(link)
            continue
        vr = link.source_variable.valueReference
        if vr not in src.out_index:
            src.out_index[vr] = len(src.out_vrs)
            src.out_vrs.append(vr)
            src.out_names.append(link.source_variable.name)
        if link.factor != 1.0 or link.offset != 0.0:
            dst.transformed_plan.append((src, src.out_index[vr], len(dst.in_vrs), link.factor, link.offset))
        else:
            dst.copy_plan.append((src, src.out_index[vr], len(dst.in_vrs)))
        dst.in_vrs.append(link.target_variable.valueReference)
    for slot in slots.values():
        slot.finish()
    return [slots[name] for name in system.scenario.order]


class _Algorithm:
    def __init__(self, slots):
        self.slots = slots

    def read_all(self, t: float) -> None:
        for slot in self.slots:
            slot.read_outputs(t)


class GaussSeidel(_Algorithm):
    """Each instance reads its sources right before its own step (interfaces.md order)."""

    def exchange_and_exit_initialization(self, t0):
        self.read_all(t0)
        for slot in self.slots:
            slot.write_inputs(t0)
            slot.check(slot.exit_initialization(slot.component), "fmi2ExitInitializationMode", t0)
            slot.read_outputs(t0)

    def step(self, t: float, h: float, watchdog=None) -> None:
        for slot in self.slots:
            slot.write_inputs(t)
            slot.step(t, h, watchdog)
            slot.read_outputs(t + h)


class Jacobi(_Algorithm):
    """All instances read the outputs of the previous communication point, then all step."""

    def exchange_and_exit_initialization(self, t0):
        self.read_all(t0)
        for slot in self.slots:
            slot.write_inputs(t0)
        for slot in self.slots:
            slot.check(slot.exit_initialization(slot.component), "fmi2ExitInitializationMode", t0)
        self.read_all(t0)

    def step(self, t: float, h: float, watchdog=None) -> None:
        for slot in self.slots:
            slot.write_inputs(t)
        for slot in self.slots:
            slot.step(t, h, watchdog)
        self.read_all(t + h)


ALGORITHMS = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}


def read_all_outputs_plan(system: System, selected=None) -> dict:
    """Per instance: (names, vr array, buffer) of the Real outputs to observe.

    ``selected(instance, variable) -> bool`` filters them (default: all); instances left
    with none are not observed.
    """
    plan = {}
    for name, instance in system.instances.items():
        outs = [v for v in instance.model_description.modelVariables if v.causality == "output" and v.type == "Real"
                and (selected is None or selected(name, v.name))]
        if not outs:
            continue
        plan[name] = ([v.name for v in outs], (fmi2ValueReference * len(outs))(*[v.valueReference for v in outs]),
                      (fmi2Real * len(outs))())
    return plan
