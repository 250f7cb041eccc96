"""Execution: the strict lifecycle of one FMI co-simulation run.

instantiate -> setup experiment -> start values -> enter initialization -> initial output
exchange (in the algorithm's order) -> exit initialization -> fixed steps
``t_k = t0 + k h`` with events before each step and observers after it -> terminate ->
free. Instances are always terminated and freed, the extraction folder is always
removed, and the log is always finished with a record of how the run ended.
"""

from __future__ import annotations

import fnmatch
import json
import math
import shutil
import sys
import tempfile
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .algorithm import ALGORITHMS, OutputReader, TypedReader, make_slots, observed_outputs
from .compiled import BLOCK_STEPS, RAN, CompiledLoop, first_point_at, stepper_library, unsupported
from .coupling import coupling_of, loop_plan
from .errors import FuzzyslipError, RunStopped
from .fmu_info import alias_names, runs_python, value_kind, variable_shape, variable_unit
from .guards import InterruptGuard, StepWatchdog
from .interfaces import Observer
from .manipulators import EventManipulator
from .mcap_log import LiveView, LogLayout, McapLogger, TimeBase
from .observers import FLUSH_INTERVAL_S, BlockObserver, Observers, ObserverThread
from .pacing import RealTimePacer
from .scenario import Scenario
from .signal_codec import Signal
from .system import build_system


@dataclass
class RunOutcome:
    """How a run went: the log written (if any), the steps done, the FMUs that ran."""

    scenario: Scenario
    log_path: Path | None
    steps: int
    wall_time: float
    fmus: dict = field(default_factory=dict)  # instance -> {"path", "guid", "modelName", "generationTool"}
    notes: tuple = ()  # what a model substitution left out
    realtime: dict | None = None  # paced runs: {"realtime_factor", "overruns", "worst_lag_s", "achieved_factor"}
    loop: str = ""  # the stepping loop that ran: "compiled", or "python (why not the compiled one)"
    algebraic_loops: tuple = ()  # each loop of the feedthrough graph, described (coupling.AlgebraicLoop)


@dataclass(frozen=True)
class RunOptions:
    """How :func:`run_system` runs and logs a scenario (what it computes is the scenario's).

    Parameters
    ----------
    log_path : Path or None
        The MCAP log; None: ``out/<scenario name>.mcap``.
    logging : bool
        False runs without any observer (for benchmarks): no log.
    variable_maps : dict or None
        Instance -> {scenario name: VariableMap}, an instance's variables under other names and
        units (:func:`~fuzzyslip.cosim.system.build_system`).
    always_logged : tuple of str
        ``"instance.variable"`` names logged whatever ``[logging].variables`` selects, always in
        double precision (the caller computes from them).
    poses : dict or None
        Instance -> (x, y, heading) output names for Foxglove pose channels.
    progress : callable or None
        ``progress(k, n)``, called now and then.
    argv : list of str or None
        The command line, recorded in the log's metadata.
    log_time : str
        ``"wall"`` or ``"sim"``: the messages' log time base (docs/orchestrator.md).
    live : int or None
        A TCP port to serve the channels on over the Foxglove WebSocket protocol while the run
        goes (0 picks a free port).
    on_live : callable or None
        ``on_live(url)`` is told where the live view is, before the first step.
    live_wait : float or None
        With ``live``: wait up to this many wall seconds for a client to subscribe to a
        channel before the run starts (then it starts anyway, with a warning on stderr).
    realtime : float or None
        Pace the run to the wall clock, ``realtime`` simulated seconds per wall second (1: real
        time); the steps that fell behind and the worst lag are in the outcome and the log.
    compiled : bool
        Step in C (:mod:`~fuzzyslip.cosim.compiled`) where the system allows it; False: always the
        Python loop (the same values and log messages, slower).
    frames : dict or None
        Instance -> (frames, shapes) of :mod:`~fuzzyslip.cosim.frames` for Foxglove's 3D view.
    """

    log_path: Path | None = None
    logging: bool = True
    variable_maps: dict | None = None
    always_logged: tuple = ()
    poses: dict | None = None
    progress: Callable[[int, int], None] | None = None
    argv: list | None = None
    log_time: str = "wall"
    live: int | None = None
    on_live: Callable[[str], None] | None = None
    live_wait: float | None = None
    realtime: float | None = None
    compiled: bool = True
    frames: dict | None = None


def variable_matcher(patterns, names=()):
    """``(instance, variable) -> bool``: whether ``"instance.variable"`` is one of ``names``
    or matches one of the ``patterns`` (wildcards ``*`` and ``?``)."""
    names = set(names)

    def matches(instance: str, variable: str) -> bool:
        key = f"{instance}.{variable}"
        return key in names or any(fnmatch.fnmatchcase(key, p) for p in patterns)

    return matches


def logging_selection(scenario: Scenario, always=()):
    """The ``[logging].variables`` patterns as a predicate, or None for every output;
    the ``always`` names (``"instance.variable"``, the FMU's own names) are logged regardless."""
    patterns = scenario.logging.variables
    return variable_matcher(patterns, always) if patterns else None


def default_log_path(scenario: Scenario) -> Path:
    return Path("out") / f"{scenario.name}.mcap"


def numbered_log_path(default: Path) -> Path:
    """``default`` if no file is there, else the first free ``<stem>-2.mcap``, ``-3`` ...: a
    new run never replaces an earlier run's log unasked."""
    n = 2
    candidate = default
    while candidate.exists():
        candidate = default.with_name(f"{default.stem}-{n}.mcap")
        n += 1
    return candidate


def run_system(scenario: Scenario, paths: dict, options: RunOptions | None = None) -> RunOutcome:
    """Run ``scenario`` with the FMU files ``paths`` (instance -> file, see
    :func:`~fuzzyslip.cosim.system.resolve_fmu_paths`) as an FMI co-simulation logged to MCAP,
    as ``options`` say (:class:`RunOptions`; default: logged to ``out/<scenario name>.mcap``)."""
    options = options or RunOptions()
    logged = options.logging
    log_path = Path(options.log_path) if options.log_path is not None else default_log_path(scenario)
    extract_root = Path(tempfile.mkdtemp(prefix="fuzzyslip_run_"))
    try:
        system = build_system(scenario, extract_root, paths, options.variable_maps)
        fmus, notes = fmu_records(system), tuple(system.notes)
        try:
            coupling = coupling_of(system, scenario.loops)
            steps, wall, pacing, loop = _execute(
                system, coupling, fmus, log_path if logged else None, options, extract_root
            )
        finally:
            system.close()
    finally:
        shutil.rmtree(extract_root, ignore_errors=True)
    return RunOutcome(
        scenario, log_path if logged else None, steps, wall, fmus, notes, pacing, loop, tuple(coupling.describe())
    )


def fmu_records(system) -> dict:
    """Instance -> the FMU's path, GUID, model name, FMI version and generation tool (log metadata, run results)."""
    return {
        name: {
            "path": str(inst.path),
            "guid": inst.model_description.guid,
            "modelName": inst.model_description.modelName,
            "fmiVersion": inst.model_description.fmiVersion,
            "generationTool": inst.model_description.generationTool or "",
        }
        for name, inst in system.instances.items()
    }


def logged_signals(system, observed: dict, scenario: Scenario, exact=(), typed=None) -> dict:
    """Instance -> the :class:`Signal` (name, unit, description, precision, aliases, type, shape,
    enumeration items) of each observed variable: the Float64 scalars ``observed`` first (float64 if
    ``[logging].precision`` is ``"double"``, if the output matches ``[logging].exact`` or if it is one
    of the ``exact`` names, ``"instance.variable"``; float32 otherwise), then the ``typed`` others
    (each in its own type, exactly)."""
    spec = scenario.logging
    kept_exact = variable_matcher(spec.exact, exact)
    typed = typed or {}

    def precision(instance: str, variable: str) -> str:
        return "double" if spec.precision == "double" or kept_exact(instance, variable) else "single"

    # a variable map's unit for an FMU variable that declares none: what the user said it is
    stated_units = {
        (name, m.theirs): m.their_unit for name, maps in system.variable_maps.items() for m in maps.values()
    }

    def signal(name: str, v, fast: bool) -> Signal:
        items = v.declaredType.items if v.type == "Enumeration" and v.declaredType is not None else ()
        return Signal(
            v.name,
            variable_unit(v) or stated_units.get((name, v.name), ""),
            v.description or "",
            precision(name, v.name) if fast else "double",
            alias_names(system.instances[name].model_description, v),
            value_kind(v),
            variable_shape(v),
            tuple((int(item.value), item.name) for item in items),
        )

    return {
        name: [signal(name, v, True) for v in observed.get(name, ())]
        + [signal(name, v, False) for v in typed.get(name, ())]
        for name in system.instances
        if name in observed or name in typed
    }


def python_loop_reason(system, options: RunOptions, paced: bool, logs_other_types: bool) -> str | None:
    """Why ``system`` steps in the Python loop rather than the compiled one (None: it does not): a
    paced run waits between steps anyway, outputs of other types are read by fmpy's typed getters."""
    if not options.compiled:
        return "not asked for"
    if paced:
        return "a paced run"
    if logs_other_types:
        return "other types logged"
    why = unsupported(system)
    if why is None and stepper_library() is None:
        return "no C compiler"
    return why


def loop_totals(plan, compiled) -> list:
    """Per algebraic loop: its solver's iterations and evaluations over the run (the log's result record)."""
    counts = compiled.loop_counts() if compiled is not None else None
    totals = []
    for i, (solver, _) in enumerate(plan.loops):
        iterations, evaluations = solver.iterations, solver.evaluations
        if counts is not None:
            iterations, evaluations = iterations + counts[i][0], evaluations + counts[i][1]
        totals.append({"loop": solver.description, "iterations": iterations, "evaluations": evaluations})
    return totals


def coupling_record(coupling, scenario: Scenario) -> dict:
    """The log's ``fuzzyslip.coupling`` metadata: the loops, what the run does with them, the
    initialization's order."""
    return {
        "loops": json.dumps(coupling.describe()),
        "mode": scenario.loops,
        "tolerance": repr(scenario.loop_tolerance),
        "max_iterations": str(scenario.loop_max_iterations),
        "bound": repr(scenario.loop_bound),
        "initialization": json.dumps([list(group) for group in coupling.groups]),
    }


def _execute(
    system, coupling, fmus: dict, log_path: Path | None, options: RunOptions, extract_root: Path
) -> tuple[int, float, dict | None, str]:
    scenario = system.scenario
    progress, live, on_live, always_logged = options.progress, options.live, options.on_live, options.always_logged
    t0, h, n = scenario.start_time, scenario.step, scenario.steps
    observed: dict = {}  # the Float64 scalars, read into the master's buffers
    typed: dict = {}  # the other observed outputs, read by a TypedReader
    if log_path is not None or live is not None:
        selection = logging_selection(scenario, always_logged)
        observed = observed_outputs(system, selection)
        typed = observed_outputs(system, selection, fast=False)
    logged = [name for name in system.instances if name in observed or name in typed]
    time_base = TimeBase(options.log_time, t0)
    layout = LogLayout(
        logged_signals(system, observed, scenario, always_logged, typed),
        options.poses or {},
        {name: h * math.lcm(scenario.step_ratio(name), scenario.logging.decimation) for name in logged},
        t0,
        options.frames,
    )
    observers: list[Observer] = []
    live_view = None
    if live is not None:  # first: a busy port then leaves no log file behind
        live_view = LiveView(layout, time_base, live)
        observers.append(live_view)
    if log_path is not None:
        try:
            observers.append(
                McapLogger(
                    log_path,
                    layout,
                    scenario,
                    fmus,
                    time_base,
                    options.argv,
                    system.notes,
                    system.variable_maps,
                    coupling_record(coupling, scenario),
                )
            )
        except FuzzyslipError:
            for observer in observers:
                observer.close("failed", "the log could not be written", 0)
            raise
    if live_view is not None and on_live is not None:
        on_live(live_view.url)
    if live_view is not None and options.live_wait is not None and not live_view.wait_for_subscriber(options.live_wait):
        print(
            f"warning: no client subscribed to the live view within {options.live_wait:g} s; the run starts "
            f"without one",
            file=sys.stderr,
        )
    pacer = RealTimePacer(options.realtime, h) if options.realtime is not None else None
    logger = observers[0] if len(observers) == 1 else Observers(observers)
    instances = system.instances
    k = 0
    status, message = "failed", ""
    loop_used = ""  # which stepping loop ran: "compiled", or "python (why)"
    start = wallclock.perf_counter()

    loop: CompiledLoop | None = None
    plan = None
    writer: ObserverThread | BlockObserver | None = None

    def expire(text):
        steps = k
        if loop is not None and loop.step_in_progress is not None:  # hung in a block: its points too
            steps = loop.failed_step
            if writer is not None:
                writer.submit(loop.recorded())
        if writer is not None:  # every block submitted is written before the log closes
            writer.finish()
        logger.close("failed", text, steps)
        shutil.rmtree(extract_root, ignore_errors=True)

    watchdog = StepWatchdog(scenario.step_timeout, expire)
    watchdog.start()
    with InterruptGuard() as guard:
        try:
            for inst in instances.values():
                inst.instantiate()
            for name, inst in instances.items():
                inst.setup_experiment(t0, scenario.stop_time)
                for var, value in system.start_values[name]:
                    inst.set_value(var, value, time=t0)
            for inst in instances.values():
                inst.enter_initialization()
            decimation = scenario.logging.decimation
            why_python = python_loop_reason(system, options, pacer is not None, bool(typed))
            # logging every step (or in C, which records the observed outputs at its points): the
            # algorithm's own reads after each step carry the observed outputs
            every_step = decimation == 1 or why_python is None
            slots = make_slots(system, observed if every_step else None)
            plan = loop_plan(coupling, slots, scenario)
            algorithm = ALGORITHMS[scenario.algorithm](slots, plan)
            algorithm.exchange_and_exit_initialization(t0)
            # an instance is logged at the logged points (every decimation-th) that are its own
            # communication points (multi-rate): every lcm(its ratio, decimation) steps
            period = {slot.name: math.lcm(slot.ratio, decimation) for slot in slots}
            if why_python is None:
                logged_periods = {name: period[name] for name in logged}
                loop = CompiledLoop(
                    stepper_library(), slots, scenario.algorithm == "jacobi", t0, h, logged_periods, plan.loops
                )
            loop_used = "compiled" if loop is not None else f"python ({why_python})"
            typed_readers = {name: TypedReader(instances[name], outs) for name, outs in typed.items()}
            if every_step:
                floats = {slot.name: slot.observed_values for slot in slots if slot.n_observed}
                views = [(name, floats.get(name, ()), typed_readers.get(name), period[name]) for name in logged]

                def observe(k1):
                    t = t0 + k1 * h
                    for name, values, others, every in views:
                        if k1 % every == 0:
                            if others is None:
                                logger.observe(t, name, values)
                            else:
                                logger.observe(t, name, values, others.read(t))
            else:
                readers = [
                    (
                        name,
                        OutputReader(instances[name], [v.name for v in outs], [v.valueReference for v in outs])
                        if (outs := observed.get(name))
                        else None,
                        typed_readers.get(name),
                        period[name],
                    )
                    for name in logged
                ]

                def observe(k1):
                    t = t0 + k1 * h
                    for name, reader, others, every in readers:
                        if k1 % every == 0:
                            values = reader.read(t) if reader is not None else ()
                            logger.observe(t, name, values, None if others is None else others.read(t))

            events = EventManipulator(system.events, lambda inst, var: instances[inst].get_value(var))
            observe(0)
            logger.flush()
            last_flush = last_progress = wallclock.perf_counter()
            observing, step_all, multi_rate = bool(logged), algorithm.step_all, algorithm.multi_rate
            if pacer is not None:
                pacer.start()
            if loop is not None:
                if observing and any(runs_python(inst.model_description) for inst in instances.values()):
                    writer = BlockObserver(logger)
                elif observing:
                    writer = ObserverThread(logger)
                    writer.start()
                watchdog.source = loop
                try:
                    while k < n:
                        if guard.requested:
                            raise KeyboardInterrupt
                        t = t0 + k * h
                        if t >= events.next_time:  # the event's FMI calls watched as the Python loop's are
                            watchdog.source, watchdog.time, watchdog.step = watchdog, t, k
                            for inst, var, value in events.writes_at(t):
                                watchdog.current = inst
                                instances[inst].set_value(var, value, time=t)
                            watchdog.source = loop
                        end = min(n, k + BLOCK_STEPS, first_point_at(events.next_time, k, t0, h))
                        outcome, block = loop.run(k, end)
                        if writer is not None:
                            writer.submit(block)
                        if outcome != RAN:
                            k = loop.failed_step
                            loop.raise_failure(outcome)
                        k = end
                        now = wallclock.perf_counter()
                        if progress is not None and now - last_progress >= 0.2:
                            progress(k, n)
                            last_progress = now
                finally:
                    watchdog.source = watchdog
                    if writer is not None:  # every block stepped is observed before the log closes
                        writer.finish()
            else:
                for k in range(n):
                    if guard.requested:
                        raise KeyboardInterrupt
                    t = t0 + k * h
                    watchdog.time, watchdog.step = t, k
                    if t >= events.next_time:
                        for inst, var, value in events.writes_at(t):
                            watchdog.current = inst
                            instances[inst].set_value(var, value, time=t)
                    if multi_rate:
                        algorithm.step(k, t, h, watchdog)
                    else:
                        step_all(t, h, watchdog)
                    if observing and (k + 1) % decimation == 0:
                        observe(k + 1)
                    now = wallclock.perf_counter()
                    if now - last_flush >= FLUSH_INTERVAL_S:
                        logger.flush()
                        last_flush = now
                        if progress is not None and now - last_progress >= 0.2:
                            progress(k + 1, n)
                            last_progress = now
                    if pacer is not None:  # after the flush: a paced run flushes in its idle time
                        pacer.wait(k + 1, wallclock.perf_counter())
            k = n
            status = "completed"
            if progress is not None:
                progress(n, n)
        except KeyboardInterrupt:
            status, message = "interrupted", f"interrupted at t = {t0 + k * h:g}"
            raise
        except RunStopped as exc:  # an FMU ended the run: every point before is complete
            status, message = "stopped", str(exc)
            raise
        except FuzzyslipError as exc:
            message = str(exc)
            raise
        except Exception as exc:  # an unexpected failure must still finish the log
            message = f"{type(exc).__name__}: {exc}"
            raise
        finally:
            watchdog.stop()
            wall = wallclock.perf_counter() - start
            pacing = pacer.record() if pacer is not None else None
            details = {"wall_time_s": wall, **({"loop": loop_used} if loop_used else {}), **(pacing or {})}
            if plan is not None and plan.loops:
                details["loop_solver"] = json.dumps(loop_totals(plan, loop))
            logger.close(status, message, k, details)
    return n, wall, pacing, loop_used
