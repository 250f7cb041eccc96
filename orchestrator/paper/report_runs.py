"""A log as the report sees it: :class:`Run`, read from the log in one pass, chunk by chunk.

What the report draws and checks is reduced as the log is read, so a run of hours is held in
a bounded size: every time series as its minimum and maximum per pixel column
(:class:`~fuzzyslip.cosim.streaming.Envelope`), the paths and the visited values of the fuzzy
premise thinned to at most :data:`THINNED_POINTS` points (every k-th, k doubling as needed), and
at full resolution only what the paper's claims measure: the tracking errors and the torques up
to :data:`CLAIMS_END`, plus the largest position error after it.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.log_file import LogFile
from ..cosim.log_reader import incomplete_warning
from ..cosim.signal_codec import TIME_FIELD
from ..cosim.streaming import CommonTimes, Envelope
from .indices import ERROR_NAMES, POSE_SIGNALS, REFERENCE_SIGNALS
from .log_indices import LogIndices, indices_of_file, pose_sources, signal_of
from .summary import paper_case_of_log

# The paper path's phases [s] (controllers.md section 1).
ARC = (6.0, 14.0)
DISTURBANCE = 12.0
PAPER_STOP_TIME = 23.0
CLAIMS_END = 20.0  # the claims measure windows up to here (and the largest error after it)
PIXELS = 2000  # the columns a time series is reduced to
THINNED_POINTS = 200_000  # a path or a histogram's values: at most this many points

# the signals the figures draw, by role (those a log lacks are left out)
TRAJECTORY_SIGNALS = ("x_d", "y_d", "phi_d", "v_d", "omega_d", "omega_wheel_left_d", "omega_wheel_right_d")
PLANT_SIGNALS = ("x", "y", "phi", "v_meas", "omega_meas", "omega_wheel_left", "omega_wheel_right") + tuple(
    f"{kind}_{i}" for kind in ("slip_long", "slip_lat", "normal_force") for i in range(1, 5)
)
FUZZY_SIGNALS = tuple(
    f"{prefix}_{side}" for prefix in ("tau", "tau_fuzzy", "tau_p", "tau_robust") for side in ("left", "right")
) + ("gamma_norm", "gamma_norm_v", "gamma_norm_omega")
THINNED = {"trajectory": ("x_d", "y_d"), "plant": ("x", "y", "v_meas", "omega_meas")}


@dataclass
class Run:
    """One log with the instance names of its roles, reduced for the report."""

    path: Path
    label: str
    paper_case: int | None
    span: tuple[float, float]  # the simulated times the run's samples cover [s]
    scenario: dict
    plant: str
    trajectory: str
    kinematic: str | None
    fuzzy: str | None
    indices: dict
    start_values: dict
    stop_time: float  # the time the log covers: the scenario's, or less for an incomplete log
    incomplete: str | None = None
    plant_model: str = ""  # the plant FMU's modelName
    lines: dict = field(default_factory=dict, repr=False)  # "instance.variable" or error -> (t, values) to draw
    thinned: dict = field(default_factory=dict, repr=False)  # "instance.variable" -> values, every k-th point
    window: dict = field(default_factory=dict, repr=False)  # "time", errors, "instance.variable": up to CLAIMS_END
    position_max_after: float = -np.inf  # the largest position error after CLAIMS_END [m]

    @property
    def title(self) -> str:
        """The label, marked when the log does not cover the whole run (tables)."""
        return f"{self.label} (incomplete)" if self.incomplete else self.label

    @property
    def heading(self) -> str:
        """Figure titles: the label, the paper case, the time covered, and the mark."""
        case = f", paper case {self.paper_case}" if self.paper_case else ""
        return f"{self.title}{case}, t = {self.span[0]:g}..{self.span[1]:g} s"

    def line(self, instance: str | None, name: str):
        """``(t, values)`` of a signal to draw, or None if the log lacks it."""
        return self.lines.get(f"{instance}.{name}")

    def points(self, instance: str | None, name: str):
        """A signal's values thinned (aligned with its instance's other thinned values), or None."""
        return self.thinned.get(f"{instance}.{name}")

    def at_claims(self, instance: str | None, name: str):
        """A signal's values at the window's times (up to CLAIMS_END), or None."""
        return self.window.get(f"{instance}.{name}")


class _Thinned:
    """Every k-th point of an instance's columns, k doubling whenever more than ``limit`` are kept."""

    def __init__(self, limit: int):
        self.limit, self.stride, self.seen = limit, 1, 0
        self.kept: dict[str, list] = {}

    def add(self, columns: dict) -> None:
        n = len(next(iter(columns.values())))
        pick = slice((-self.seen) % self.stride, None, self.stride)
        self.seen += n
        for key, values in columns.items():
            self.kept.setdefault(key, []).append(values[pick])
        if sum(len(v) for v in next(iter(self.kept.values()))) > self.limit:
            self.kept = {k: [np.concatenate(v)[::2]] for k, v in self.kept.items()}
            self.stride *= 2

    def values(self) -> dict:
        return {k: np.concatenate(v) for k, v in self.kept.items()}


def _find_model(scenario: dict, model: str) -> str | None:
    for name, spec in scenario.get("instances", {}).items():
        if spec.get("model") == model:
            return name
    return None


def load_run(path: Path, strict: bool = False) -> Run:
    """One log as a run; an incomplete log is said on stderr (or, with ``strict``, refused)."""
    log = LogFile(path)
    plant, trajectory, sources = pose_sources(log)
    read = indices_of_file(log)
    incomplete_warning(path, read, "marked in the report", strict)
    meta = log.metadata["fuzzyslip.scenario"]
    try:
        scenario = tomllib.loads(meta.get("text", ""))
    except tomllib.TOMLDecodeError:  # logs of SSP runs carry the SSD (XML), not a scenario file
        scenario = {}
    # The effective start values (file plus overrides); logs of 0.1 carry the file's only.
    start_values = (
        json.loads(meta["start_values"])
        if "start_values" in meta
        else {name: spec.get("start", {}) for name, spec in scenario.get("instances", {}).items()}
    )
    fuzzy = _find_model(scenario, "AdaptiveFuzzyController")
    run = Run(
        Path(path),
        Path(path).stem,
        paper_case_of_log(meta),
        (float(meta["start_time"]), float(meta["stop_time"])),
        scenario,
        plant,
        trajectory,
        _find_model(scenario, "KinematicController"),
        fuzzy,
        read.indices,
        start_values,
        float(meta["stop_time"]),
        read.incomplete,
        json.loads(log.metadata.get("fuzzyslip.fmus", {}).get(plant, "{}")).get("modelName", ""),
    )
    _reduce(log, run, read, sources)
    return run


def _reduce(log: LogFile, run: Run, read: LogIndices, sources: dict) -> None:
    """The pass over the log that fills the run's lines, thinned values and claim window."""
    wanted = {
        run.trajectory: TRAJECTORY_SIGNALS,
        run.plant: PLANT_SIGNALS,
        **({run.fuzzy: FUZZY_SIGNALS} if run.fuzzy else {}),
    }
    reference_names = [name for name, (instance, _, _, _) in sources.items() if instance == run.trajectory]
    found: dict[tuple[str, str], tuple] = {}
    for instance, names in wanted.items():
        for name in names:
            source = log.source(instance, name)
            if source is not None:
                found[instance, name] = source
    for ours in reference_names:  # the reference the indices compare with (a composed controller's own names)
        instance, field_name, factor, offset = sources[ours]
        found.setdefault((instance, ours), (field_name, factor, offset))
    fields: dict[str, list[str]] = {}
    for (instance, _), (field_name, _, _) in found.items():
        fields.setdefault(instance, []).append(field_name)
    # the samples the indices cover (the run's common times), and up to where the log goes
    last = max(read.last_times.values(), default=run.span[0])
    end = last if run.incomplete else run.span[1]
    envelopes = {f"{i}.{n}": Envelope(run.span[0], end, PIXELS) for i, n in found}
    envelopes.update({name: Envelope(run.span[0], end, PIXELS) for name in ERROR_NAMES})
    thinned = {role: _Thinned(THINNED_POINTS) for role in (run.plant, run.trajectory)}
    window: dict[str, list] = {}
    pairs = CommonTimes(TIME_FIELD)
    covered = [np.inf, -np.inf]

    def errors(times, pose, reference) -> None:
        if not len(times):
            return
        covered[0], covered[1] = min(covered[0], float(times[0])), max(covered[1], float(times[-1]))
        values = {
            e: signal_of(reference, sources[r]) - signal_of(pose, sources[p])
            for e, r, p in zip(ERROR_NAMES, REFERENCE_SIGNALS, POSE_SIGNALS)
        }
        for name, v in values.items():
            envelopes[name].add(times, v)
        early = times <= CLAIMS_END
        for name, v in (("time", times), *values.items()):
            window.setdefault(name, []).append(v[early])
        if not early.all():
            position = np.hypot(values["e_x"][~early], values["e_y"][~early])
            run.position_max_after = max(run.position_max_after, float(position.max()))

    for batch in log.batches(fields):
        for (instance, name), (field_name, factor, offset) in found.items():
            columns = batch.get(instance)
            if columns is None or not len(columns[TIME_FIELD]):
                continue
            values = signal_of(columns, (instance, field_name, factor, offset))
            envelopes[f"{instance}.{name}"].add(columns[TIME_FIELD], values)
            if instance == run.fuzzy:
                early = columns[TIME_FIELD] <= CLAIMS_END
                window.setdefault(f"{instance}.{name}", []).append(values[early])
        for role, names in ((run.plant, THINNED["plant"]), (run.trajectory, THINNED["trajectory"])):
            columns = batch.get(role)
            keys = [n for n in names if (role, n) in found]
            if columns is not None and len(columns[TIME_FIELD]) and keys:
                thinned[role].add({n: columns[found[role, n][0]] for n in keys})
        errors(*pairs.feed(batch.get(run.plant), batch.get(run.trajectory)))
    errors(*pairs.finish())
    # (a common sample after the start exists: indices_of_file refused the log otherwise)
    run.span = (covered[0], covered[1])
    if run.incomplete:
        run.stop_time = covered[1]
    run.lines = {name: envelope.line() for name, envelope in envelopes.items() if envelope.line()[0].size}
    for role, kept in thinned.items():
        for name, values in kept.values().items():
            run.thinned[f"{role}.{name}"] = values
    run.window = {name: np.concatenate(parts) for name, parts in window.items()}
