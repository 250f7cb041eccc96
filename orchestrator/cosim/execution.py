"""Execution: the strict lifecycle of one FMI co-simulation run.

instantiate -> setup experiment -> start values -> enter initialization -> initial output
exchange (in the algorithm's order) -> exit initialization -> fixed steps
``t_k = t0 + k h`` with events before each step and observers after it -> terminate ->
free. Instances are always terminated and freed, the extraction folder is always
removed, and the log is always finished with a record of how the run ended.
"""

from __future__ import annotations

import fnmatch
import math
import os
import queue
import shutil
import signal
import sys
import tempfile
import threading
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .algorithm import ALGORITHMS, OutputReader, TypedReader, make_slots, observed_outputs
from .compiled import BLOCK_STEPS, RAN, CompiledLoop, first_point_at, stepper_library, unsupported
from .errors import FuzzyslipError, RunStopped
from .fmu_info import alias_names, runs_python, value_kind, variable_shape, variable_unit
from .interfaces import Observer
from .manipulators import EventManipulator
from .mcap_log import LiveView, LogLayout, McapLogger, TimeBase
from .pacing import RealTimePacer
from .scenario import Scenario
from .signal_codec import Signal
from .system import build_system

# The log is flushed to disk at least this often (wall time), so a crash loses at most
# this much of the run (docs/orchestrator.md).
FLUSH_INTERVAL_S = 0.5


class StepWatchdog(threading.Thread):
    """Ends the process if one communication step takes longer than ``timeout`` seconds.

    The master only writes the index (``step``) and time of the step it starts; the
    watchdog's thread notices when the index stops changing. A hung FMU call cannot be
    interrupted from Python, so on expiry the watchdog finishes the log (the main thread is
    blocked inside the FMU, not in the logger), removes the extraction folder, prints the
    error and exits with status 3. It fires between ``timeout`` and ``1.5 timeout`` after
    the step began (it looks every ``timeout / 4``, at most every 50 ms).
    """

    EXIT_CODE = 3

    def __init__(self, timeout: float, on_expiry):
        super().__init__(daemon=True, name="fuzzyslip-step-watchdog")
        self.timeout, self.on_expiry = timeout, on_expiry
        self.current = ""
        self.time = 0.0
        self.step: int | None = None  # the step in progress; None before the first
        # what says where the run is: this watchdog's own fields (the Python loop writes them)
        # or the compiled loop's progress, which its C code writes
        self.source: StepWatchdog | CompiledLoop = self
        self._stop_event = threading.Event()

    def stop(self) -> None:
        self._stop_event.set()

    def run(self) -> None:
        seen, since = None, 0.0
        while not self._stop_event.wait(min(0.05, self.timeout / 4)):
            source = self.source
            step, now = source.step, wallclock.monotonic()
            if step is None:
                continue
            if step != seen:
                seen, since = step, now
            elif now - since > self.timeout:
                message = (
                    f"instance '{source.current}' did not finish the step from t = {source.time:g} within "
                    f"the step timeout of {self.timeout:g} s (scenario [run].step_timeout)"
                )
                self.on_expiry(message)
                print(f"error: {message}", file=sys.stderr, flush=True)
                os._exit(self.EXIT_CODE)


class Observers:
    """The run's observers (file log, live view) called as one; each is closed even if another fails."""

    def __init__(self, observers):
        self.observers = list(observers)

    def observe(self, t, name, values, typed=None) -> None:
        for observer in self.observers:
            observer.observe(t, name, values, typed)

    def observe_block(self, block) -> None:
        for observer in self.observers:
            observer.observe_block(block)

    def flush(self) -> None:
        for observer in self.observers:
            observer.flush()

    def close(self, status, message="", steps=0, details=None) -> None:
        errors = []
        for observer in self.observers:
            try:
                observer.close(status, message, steps, details)
            except Exception as exc:  # closing the others first; the first failure is then raised
                errors.append(exc)
        if errors:
            raise errors[0]


class BlockObserver:
    """Gives the compiled loop's blocks to the observers on the stepping thread, between blocks,
    flushing them at least every FLUSH_INTERVAL_S: for systems with an FMU that runs Python in
    this interpreter (:func:`~fuzzyslip.cosim.fmu_info.runs_python`), whose every FMI call
    takes the interpreter lock that an observer thread would hold while the log is written
    (docs/orchestrator.md, "The hot loop"). The same interface as :class:`ObserverThread`."""

    def __init__(self, observers):
        self.observers = observers
        self._last_flush = wallclock.perf_counter()

    def submit(self, block) -> None:
        self.observers.observe_block(block)
        now = wallclock.perf_counter()
        if now - self._last_flush >= FLUSH_INTERVAL_S:
            self.observers.flush()
            self._last_flush = now

    def finish(self) -> None:
        pass


class ObserverThread(threading.Thread):
    """Gives the compiled loop's blocks to the observers on a thread of their own, so that the log
    is encoded and written while the next block steps (the C loop runs without the interpreter
    lock); flushes them at least every FLUSH_INTERVAL_S. At most two blocks wait: a log slower
    than the run holds the run back. A failure of an observer is raised to the run at the next
    :meth:`submit` or at :meth:`finish`."""

    def __init__(self, observers):
        super().__init__(daemon=True, name="fuzzyslip-observers")
        self._observe = BlockObserver(observers).submit  # on this thread: observe, flush when due
        self._blocks: queue.Queue = queue.Queue(maxsize=2)
        self._failure: BaseException | None = None

    def run(self) -> None:
        while (block := self._blocks.get()) is not None:
            if self._failure is not None:
                continue  # after a failure the rest is dropped; the run raises it
            try:
                self._observe(block)
            except BaseException as exc:  # raised again on the run's thread
                self._failure = exc

    def _raise_failure(self) -> None:
        if self._failure is not None:
            raise self._failure

    def submit(self, block) -> None:
        self._raise_failure()
        self._blocks.put(block)

    def finish(self) -> None:
        """Wait until every block submitted is observed; raise an observer's failure."""
        self._blocks.put(None)
        self.join()
        self._raise_failure()


class InterruptGuard:
    """Turns SIGINT/SIGTERM during a run into a stop request checked between steps.

    A signal delivered while an FMU's Python code runs would otherwise raise inside the
    FMU (pythonfmu then reports fmi2Fatal); the master stops at the next communication
    point instead, finishes the log and raises KeyboardInterrupt. Active only in the main
    thread (where Python delivers signals).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested = False
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._request)
        return self

    def _request(self, signum, frame):
        self.requested = True

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False


@dataclass
class RunOutcome:
    """How a run went: the log written (if any), the steps done, the FMUs that ran."""

    scenario: Scenario
    log_path: Path | None
    steps: int
    wall_time: float
    fmus: dict = field(default_factory=dict)  # instance -> {"path", "guid", "modelName", "generationTool"}
    notes: tuple = ()  # what a model substitution left out
    realtime: dict | None = None  # paced runs: {"realtime_factor", "overruns", "worst_lag_s"}
    loop: str = ""  # the stepping loop that ran: "compiled", or "python (why not the compiled one)"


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
            steps, wall, pacing, loop = _execute(system, fmus, log_path if logged else None, options, extract_root)
        finally:
            system.close()
    finally:
        shutil.rmtree(extract_root, ignore_errors=True)
    return RunOutcome(scenario, log_path if logged else None, steps, wall, fmus, notes, pacing, loop)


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

    def signal(name: str, v, fast: bool) -> Signal:
        items = v.declaredType.items if v.type == "Enumeration" and v.declaredType is not None else ()
        return Signal(
            v.name,
            variable_unit(v) or "",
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


def _execute(
    system, fmus: dict, log_path: Path | None, options: RunOptions, extract_root: Path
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
                    log_path, layout, scenario, fmus, time_base, options.argv, system.notes, system.variable_maps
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
            algorithm = ALGORITHMS[scenario.algorithm](slots)
            algorithm.exchange_and_exit_initialization(t0)
            # an instance is logged at the logged points (every decimation-th) that are its own
            # communication points (multi-rate): every lcm(its ratio, decimation) steps
            period = {slot.name: math.lcm(slot.ratio, decimation) for slot in slots}
            if why_python is None:
                logged_periods = {name: period[name] for name in logged}
                loop = CompiledLoop(stepper_library(), slots, scenario.algorithm == "jacobi", t0, h, logged_periods)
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
            logger.close(status, message, k, details)
    return n, wall, pacing, loop_used
