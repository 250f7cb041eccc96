"""``fuzzyslip report``: the paper's figures, tables and claim checks from MCAP logs.

Everything is computed from the logs (and the scenario text they carry), never from a
live run. Figures are drawn headless: matplotlib Figure objects saved to PNG, without pyplot,
so that drawing a report never changes the backend of the program it runs in (a notebook's).
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from fuzzyslip_models.components import FuzzySettings
from fuzzyslip_models.fuzzy import MembershipGrid

from ..cosim.errors import FuzzyslipError
from ..cosim.log_reader import incomplete_warning, read_log
from .indices import ERROR_NAMES, PAPER_TABLES, POSE_SIGNALS, REFERENCE_SIGNALS, tracking_errors
from .log_indices import indices_of
from .scenarios import paper_case_of_log

# The paper path's phases [s] (controllers.md section 1).
ARC = (6.0, 14.0)
DISTURBANCE = 12.0
PAPER_STOP_TIME = 23.0


@dataclass
class Run:
    """One log with the instance names of its roles."""

    path: Path
    label: str
    paper_case: int | None
    times: np.ndarray
    signals: dict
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

    @property
    def title(self) -> str:
        """The label, marked when the log does not cover the whole run (tables)."""
        return f"{self.label} (incomplete)" if self.incomplete else self.label

    @property
    def heading(self) -> str:
        """Figure titles: the label, the paper case, the time covered, and the mark."""
        case = f", paper case {self.paper_case}" if self.paper_case else ""
        return f"{self.title}{case}, t = {self.times[0]:g}..{self.times[-1]:g} s"

    def s(self, instance: str | None, name: str):
        return self.signals.get(f"{instance}.{name}")


def _find_model(scenario: dict, model: str) -> str | None:
    for name, spec in scenario.get("instances", {}).items():
        if spec.get("model") == model:
            return name
    return None


def load_run(path: Path, strict: bool = False) -> Run:
    """One log as a run; an incomplete log is said on stderr (or, with ``strict``, refused)."""
    data = read_log(path)
    incomplete_warning(path, data, "marked in the report", strict)
    meta = data.metadata["fuzzyslip.scenario"]
    roles = json.loads(meta["roles"])
    if "plant" not in roles or "trajectory" not in roles:
        raise FuzzyslipError(f"{path}: the report needs a log with plant and trajectory roles")
    try:
        scenario = tomllib.loads(meta.get("text", ""))
    except tomllib.TOMLDecodeError:  # logs of SSP runs carry the SSD (XML), not a scenario file
        scenario = {}
    case = paper_case_of_log(meta)
    # The effective start values (file plus overrides); logs of 0.1 carry the file's only.
    start_values = (
        json.loads(meta["start_values"])
        if "start_values" in meta
        else {name: spec.get("start", {}) for name, spec in scenario.get("instances", {}).items()}
    )
    indices = indices_of(data, path)
    times = data.times[roles["plant"]]
    n = indices["samples"] + 1  # the indices' samples plus the start point: the channels' common length
    stop_time = float(meta["stop_time"]) if not data.incomplete else float(times[n - 1])
    return Run(
        Path(path),
        Path(path).stem,
        case,
        times[:n],
        {k: v[:n] for k, v in data.signals.items()},
        scenario,
        roles["plant"],
        roles["trajectory"],
        _find_model(scenario, "KinematicController"),
        _find_model(scenario, "AdaptiveFuzzyController"),
        indices,
        start_values,
        stop_time,
        data.incomplete,
        json.loads(data.metadata.get("fuzzyslip.fmus", {}).get(roles["plant"], "{}")).get("modelName", ""),
    )


def errors(run: Run):
    """World errors at the logged points: e_x, e_y [m], e_phi [rad]."""
    return tracking_errors(
        {name: run.s(run.trajectory, name) for name in REFERENCE_SIGNALS},
        {name: run.s(run.plant, name) for name in POSE_SIGNALS},
    )


def _window(t, a, b):
    return (t > a) & (t <= b)


HOLDS, FAILS, NOT_APPLICABLE = "holds", "does not hold", "n/a"
# A fall (or rise) counts only when it exceeds this fraction of the earlier value.
CHANGE_MARGIN = 0.02


def _falls(early: float, late: float) -> bool:
    return late < (1.0 - CHANGE_MARGIN) * early


def adapts(run: Run) -> bool:
    """Whether the run's fuzzy controller adapts (compensation on)."""
    return run.fuzzy is not None and bool(membership_settings(run).compensation)


def claim_checks(run: Run) -> list[tuple[str, str, str]]:
    """The qualitative claims of the paper's section 6, measured on one run.

    Each is ``(claim, verdict, evidence)`` with verdict ``holds``, ``does not hold`` or
    ``n/a`` (the claim is about adaptation and the run does not adapt). A fall counts
    only beyond :data:`CHANGE_MARGIN`. The claims refer to the paper path's phases (arc
    6-14 s, disturbance at 12 s, braking from 20.5 s): a run that ends before 20 s is too
    short to measure them, and gets none.
    """
    t = run.times
    if t[-1] < 20.0:
        return []
    e_x, e_y, e_phi = errors(run)
    position = np.hypot(e_x, e_y)
    arc, straight = _window(t, *ARC), ~_window(t, *ARC) & (t > 0)
    learning = adapts(run)
    checks = []
    on_arc, off_arc = position[arc].max(), position[straight].max()
    checks.append(
        (
            "errors are largest on the arc",
            HOLDS if on_arc > off_arc else FAILS,
            f"max position error {on_arc * 1000:.1f} mm on the arc vs {off_arc * 1000:.1f} mm elsewhere",
        )
    )
    for name, values, unit, scale in (
        ("e_x", e_x, "mm", 1000),
        ("e_y", e_y, "mm", 1000),
        ("e_phi", e_phi, "mrad", 1000),
    ):
        early = float(np.sqrt(np.mean(values[_window(t, 6.5, 9.0)] ** 2)))
        late = float(np.sqrt(np.mean(values[_window(t, 9.0, 12.0)] ** 2)))
        verdict = (HOLDS if _falls(early, late) else FAILS) if learning else NOT_APPLICABLE
        checks.append(
            (
                f"{name} falls on the arc as adaptation proceeds",
                verdict,
                f"RMS {early * scale:.1f} {unit} on 6.5-9 s, {late * scale:.1f} {unit} on 9-12 s"
                + ("" if learning else "; this run does not adapt"),
            )
        )
    before, after = position[_window(t, 8.0, 12.0)].max(), position[_window(t, 12.0, 16.0)].max()
    checks.append(
        (
            "errors stay bounded through the 12 s disturbance",
            HOLDS if after < 2.0 * before + 0.005 else FAILS,
            f"max position error {before * 1000:.1f} mm on 8-12 s, {after * 1000:.1f} mm on 12-16 s",
        )
    )
    if run.fuzzy is not None:
        tau_l, tau_r = run.s(run.fuzzy, "tau_left"), run.s(run.fuzzy, "tau_right")
        pre, post = _window(t, 11.0, 12.0), _window(t, 12.5, 13.5)
        left_pre, left_post = tau_l[pre].mean(), tau_l[post].mean()
        right_pre, right_post = abs(tau_r[pre]).mean(), abs(tau_r[post]).mean()
        rises = left_post > (1.0 + CHANGE_MARGIN) * left_pre if left_pre > 0 else left_post > left_pre
        checks.append(
            (
                "at the disturbance tau_left rises and |tau_right| falls",
                HOLDS if rises and _falls(right_pre, right_post) else FAILS,
                f"mean tau_left {left_pre:.3f} -> {left_post:.3f} N m, mean |tau_right| {right_pre:.3f} -> "
                f"{right_post:.3f} N m (11-12 s -> 12.5-13.5 s)",
            )
        )
        span = _window(t, 8.0, 20.0)
        fuzzy = np.abs(run.s(run.fuzzy, "tau_fuzzy_left")[span]) + np.abs(run.s(run.fuzzy, "tau_fuzzy_right")[span])
        rest = (
            np.abs(run.s(run.fuzzy, "tau_p_left")[span])
            + np.abs(run.s(run.fuzzy, "tau_p_right")[span])
            + np.abs(run.s(run.fuzzy, "tau_robust_left")[span])
            + np.abs(run.s(run.fuzzy, "tau_robust_right")[span])
        )
        claim = "the fuzzy part dominates the torque after adaptation"
        if learning:
            checks.append(
                (
                    claim,
                    HOLDS if fuzzy.mean() > rest.mean() else FAILS,
                    f"mean |fuzzy| {fuzzy.mean():.3f} N m vs mean |P + robust| {rest.mean():.3f} N m over 8-20 s",
                )
            )
        else:
            checks.append((claim, NOT_APPLICABLE, "this run has no fuzzy compensation"))
    return checks


# --------------------------------------------------------------------------- figures
def _phases(a, t) -> None:
    """The arc (shaded) and the f_r step (dotted) where they fall inside the run's time span."""
    start, end = float(t[0]), float(t[-1])
    if ARC[0] < end and ARC[1] > start:
        a.axvspan(max(ARC[0], start), min(ARC[1], end), color="orange", alpha=0.08)
    if start <= DISTURBANCE <= end:
        a.axvline(DISTURBANCE, color="grey", ls=":", lw=1)


def _plot(a, x, y, *args, **kwargs) -> None:
    """Plot ``y`` over ``x`` if the log has it (a swapped-in plant may lack optional outputs)."""
    if x is not None and y is not None:
        a.plot(x, y, *args, **kwargs)


def _finish(a, legend: bool = True) -> None:
    a.grid(True, alpha=0.3)
    if legend and a.get_legend_handles_labels()[0]:
        a.legend(fontsize=8)


def _path_axes(a) -> None:
    # equal scales, but the limits follow the data: a short run's path stays readable
    a.set_aspect("equal", adjustable="datalim")


def _save(fig, out: Path, name: str) -> Path:
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def new_figure(rows: int = 1, columns: int = 1, figsize=None, **subplots):
    """A figure and its axes (as ``pyplot.subplots`` gives them), outside pyplot: nothing global changes."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(rows, columns, **subplots)


def figure_desired(run: Run, out: Path) -> Path:
    """Fig. 7: desired kinematics, wheel speeds and path."""
    t = run.times
    fig, ax = new_figure(2, 2, figsize=(11, 7))
    _plot(ax[0, 0], t, run.s(run.trajectory, "x_d"), label="x_d [m]")
    _plot(ax[0, 0], t, run.s(run.trajectory, "y_d"), label="y_d [m]")
    _plot(ax[0, 0], t, run.s(run.trajectory, "phi_d"), label="phi_d [rad]")
    ax[0, 0].set(title="a) desired pose of R", xlabel="t [s]", ylabel="x_d, y_d [m]; phi_d [rad]")
    _plot(ax[0, 1], t, run.s(run.trajectory, "v_d"), label="v_d [m/s]")
    _plot(ax[0, 1], t, run.s(run.trajectory, "omega_d"), label="omega_d [rad/s]")
    ax[0, 1].set(title="b) desired velocities", xlabel="t [s]", ylabel="v_d [m/s], omega_d [rad/s]")
    for side in ("left", "right"):
        _plot(ax[1, 0], t, run.s(run.trajectory, f"omega_wheel_{side}_d"), label=f"desired {side}")
        _plot(ax[1, 0], t, run.s(run.plant, f"omega_wheel_{side}"), "--", label=f"actual {side}")
    ax[1, 0].set(title="c) wheel spin rates", xlabel="t [s]", ylabel="rad/s")
    _plot(ax[1, 1], run.s(run.trajectory, "x_d"), run.s(run.trajectory, "y_d"), label="desired path")
    ax[1, 1].set(title="d) desired path of R", xlabel="x [m]", ylabel="y [m]")
    _path_axes(ax[1, 1])
    for a in ax.flat:
        _finish(a)
    fig.suptitle(f"{run.heading}: desired motion (paper Fig. 7)")
    return _save(fig, out, f"fig7_desired_{run.label}.png")


def figure_torques(run: Run, out: Path) -> Path | None:
    """Fig. 8: torques and their fuzzy, P and robust parts."""
    if run.fuzzy is None:
        return None
    t = run.times
    fig, ax = new_figure(2, 2, figsize=(11, 7), sharex=True)
    parts = [
        ("tau", "a) total torque"),
        ("tau_fuzzy", "b) fuzzy compensation"),
        ("tau_p", "c) P term"),
        ("tau_robust", "d) robust term"),
    ]
    for a, (prefix, title) in zip(ax.flat, parts):
        for side in ("left", "right"):
            _plot(a, t, run.s(run.fuzzy, f"{prefix}_{side}"), label=f"{prefix}_{side}")
        _phases(a, t)
        a.set(title=title, xlabel="t [s]", ylabel="N m")
        _finish(a)
    fig.suptitle(f"{run.heading}: control signals (paper Fig. 8; dotted: f_r step)")
    return _save(fig, out, f"fig8_torques_{run.label}.png")


PAPER_ERROR_FIGURE = {1: 9, 2: 10}  # the paper's figure of each case's tracking errors


def figure_errors(runs: list[Run], out: Path, name: str, title: str) -> Path:
    """Fig. 9 / Fig. 10: tracking errors and desired vs actual path, of one run or several
    runs overlaid on shared axes (case 1 against case 2)."""
    fig, ax = new_figure(2, 2, figsize=(11, 7))
    for run in runs:
        label = run.title if len(runs) > 1 else None
        for a, values in zip(ax.flat[:3], errors(run)):
            a.plot(run.times, values, label=label)
    for a, error, unit in zip(ax.flat[:3], ERROR_NAMES, ("m", "m", "rad")):
        _phases(a, runs[0].times)
        a.set(title=error, xlabel="t [s]", ylabel=f"{error} [{unit}]")
        _finish(a)
    a = ax[1, 1]
    a.plot(
        runs[0].s(runs[0].trajectory, "x_d"),
        runs[0].s(runs[0].trajectory, "y_d"),
        color="black",
        lw=1,
        label="desired path",
    )
    for run in runs:
        a.plot(
            run.s(run.plant, "x"),
            run.s(run.plant, "y"),
            "--",
            label="actual path" + (f" ({run.title})" if len(runs) > 1 else ""),
        )
    a.set(title="desired and actual path", xlabel="x [m]", ylabel="y [m]")
    _path_axes(a)
    _finish(a)
    fig.suptitle(f"{title} (shaded: arc, dotted: f_r step)")
    return _save(fig, out, name)


def figure_run_errors(run: Run, out: Path) -> Path:
    number = PAPER_ERROR_FIGURE.get(run.paper_case)
    paper = f" (paper Fig. {number})" if number else ""
    name = f"fig{number}_errors_{run.label}.png" if number else f"errors_{run.label}.png"
    return figure_errors([run], out, name, f"{run.heading}: tracking errors{paper}")


def membership_settings(run: Run) -> FuzzySettings:
    start = run.start_values.get(run.fuzzy, {})
    known = {f.name for f in fields(FuzzySettings)}
    return FuzzySettings(**{k: v for k, v in start.items() if k in known})


def figure_memberships(run: Run, out: Path) -> Path | None:
    """Fig. 6 analogue: the Gaussian memberships and where the premise actually was."""
    if run.fuzzy is None:
        return None
    grid: MembershipGrid = membership_settings(run).law().grid
    fig, ax = new_figure(1, 2, figsize=(11, 3.8))
    for a, centres, widths, signal, label in zip(
        ax, grid.centres, grid.widths, ("v_meas", "omega_meas"), ("v_R [m/s]", "omega [rad/s]")
    ):
        visited = run.s(run.plant, signal)
        lo = min(min(centres) - 2 * max(widths), float(np.min(visited)))
        hi = max(max(centres) + 2 * max(widths), float(np.max(visited)))
        x = np.linspace(lo, hi, 400)
        for c, w in zip(centres, widths):
            a.plot(x, np.exp(-(((x - c) / w) ** 2)), label=f"c = {c:g}")
        a.set(xlabel=label, ylabel="membership", ylim=(0, 1.05))
        # the visited density on its own axis, so that no bar is cut off
        density = a.twinx()
        density.hist(visited, bins=60, density=True, alpha=0.25, color="grey", label="visited")
        density.set(ylabel="density of visited values")
        handles = a.get_legend_handles_labels()[0] + density.get_legend_handles_labels()[0]
        a.legend(handles=handles, fontsize=8)
        a.grid(True, alpha=0.3)
    fig.suptitle(f"{run.heading}: memberships along v_R and omega (paper Fig. 6)")
    return _save(fig, out, f"fig6_memberships_{run.label}.png")


def figure_adaptation(run: Run, out: Path) -> Path | None:
    if not adapts(run) or run.s(run.fuzzy, "gamma_norm") is None:
        return None
    t = run.times
    fig, ax = new_figure(figsize=(8, 3.6))
    for name in ("gamma_norm", "gamma_norm_v", "gamma_norm_omega"):
        _plot(ax, t, run.s(run.fuzzy, name), label=name)
    _phases(ax, t)
    ax.set(title=f"{run.heading}: adaptation of Gamma_hat", xlabel="t [s]", ylabel="norm [N m]")
    _finish(ax)
    return _save(fig, out, f"gamma_{run.label}.png")


WHEELS = {
    1: ("FL", "tab:blue", "-"),
    2: ("FR", "tab:red", "-"),
    3: ("RL", "tab:blue", "--"),
    4: ("RR", "tab:red", "--"),
}  # left blue, right red; front solid, rear dashed


def figure_contact(run: Run, out: Path) -> Path | None:
    kinds = ("slip_long", "slip_lat", "normal_force")
    if any(run.s(run.plant, f"{kind}_{i}") is None for kind in kinds for i in WHEELS):
        return None
    t = run.times
    fig, ax = new_figure(3, 1, figsize=(9, 8), sharex=True)
    for a, kind in zip(ax, kinds):
        for i, (label, color, style) in WHEELS.items():
            a.plot(t, run.s(run.plant, f"{kind}_{i}"), ls=style, color=color, lw=1, label=label)
        _phases(a, t)
    ax[0].set(title="longitudinal slip", ylabel="slip (dimensionless)")
    ax[1].set(title="lateral slip", ylabel="slip (dimensionless)")
    ax[2].set(title="normal loads", ylabel="N", xlabel="t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, ncol=4)
    fig.suptitle(f"{run.heading}: wheel slips and loads (dotted: f_r step)")
    return _save(fig, out, f"contact_{run.label}.png")


# ---------------------------------------------------------------------------- report
def indices_table(runs: list[Run]) -> str:
    head = (
        "| run | "
        + " | ".join(f"RMSE {n}" for n in ERROR_NAMES)
        + " | "
        + " | ".join(f"max {n}" for n in ERROR_NAMES)
        + " |"
    )
    lines = [head, "|" + "---|" * 7]
    shown = set()
    for run in runs:
        if run.paper_case in PAPER_TABLES and run.paper_case not in shown and _full_length(run):
            shown.add(run.paper_case)
            p = PAPER_TABLES[run.paper_case]
            lines.append(
                f"| paper case {run.paper_case} | "
                + " | ".join(f"{p[k][n]:.4g}" for k in ("rmse", "max") for n in ERROR_NAMES)
                + " |"
            )
        lines.append(
            f"| {run.title} | "
            + " | ".join(f"{run.indices[k][n]:.4g}" for k in ("rmse", "max") for n in ERROR_NAMES)
            + " |"
        )
    return "\n".join(lines)


def _settings_changed(run: Run, base: Run) -> list[str]:
    """``plant = MODEL`` if the plants differ, and ``instance.variable = value`` for every start
    value in which ``run`` differs from ``base``."""
    changed = [f"plant = {run.plant_model}"] if run.plant_model != base.plant_model else []
    for inst in sorted(set(run.start_values) | set(base.start_values)):
        ours, theirs = run.start_values.get(inst, {}), base.start_values.get(inst, {})
        for var in sorted(set(ours) | set(theirs)):
            if ours.get(var) != theirs.get(var):
                changed.append(f"{inst}.{var} = {ours.get(var, '(default)')}")
    return changed


def _ratio_cells(numerator: dict, denominator: dict) -> list[float]:
    return [numerator[k][n] / denominator[k][n] for k in ("rmse", "max") for n in ERROR_NAMES]


def _ratio_row(label: str, ratios: list[float]) -> str:
    return f"| {label} | " + " | ".join(f"{r:.2f}" for r in ratios) + f" | {min(ratios):.2f}-{max(ratios):.2f} |"


RATIO_HEAD = (
    "| "
    + " | ".join(["{}"] + [f"{k} {n}" for k in ("RMSE", "max") for n in ERROR_NAMES] + ["range"])
    + " |\n|"
    + "---|" * 8
)


def paper_ratio_table(runs: list[Run]) -> str:
    """Ours / the paper's table, per index, for every full-length run of a paper case."""
    rows = [
        _ratio_row(f"{r.label} / paper Table {r.paper_case}", _ratio_cells(r.indices, PAPER_TABLES[r.paper_case]))
        for r in runs
        if r.paper_case in PAPER_TABLES and _full_length(r)
    ]
    return "\n".join([RATIO_HEAD.format("ratio")] + rows) if rows else ""


def _full_length(run: Run) -> bool:
    return run.stop_time >= PAPER_STOP_TIME


def base_runs(runs: list[Run]) -> dict:
    """Per paper case, the first run given for it: the one the others are compared with."""
    bases = {}
    for run in runs:
        bases.setdefault(run.paper_case, run)
    return bases


def variant_table(runs: list[Run]) -> str:
    """Every run against the base run of its case: ratio per index and what differs."""
    bases = base_runs(runs)
    rows = []
    for run in runs:
        base = bases[run.paper_case]
        if run is base or run.stop_time != base.stop_time:
            continue
        changed = ", ".join(_settings_changed(run, base)) or "nothing in the plant or the start values"
        rows.append(_ratio_row(f"{run.label} / {base.label} ({changed})", _ratio_cells(run.indices, base.indices)))
    return "\n".join([RATIO_HEAD.format("ratio (what differs)")] + rows) if rows else ""


def _settings_text(start: dict | None) -> str:
    return ", ".join(f"{key} = {value}" for key, value in (start or {}).items()) or "its defaults"


def compared_pairs(runs: list[Run]) -> tuple[list[tuple[Run, Run]], list[str]]:
    """The (case 1, case 2) pairs that may be compared, and a line for each pair that may not.

    A pair is compared when both runs cover the same time span, follow the same reference
    trajectory and differ from the base run of their case in the same settings (case 1 and
    case 2 as the paper compares them)."""
    bases = base_runs(runs)
    changed = {id(run): {c.split(" = ")[0] for c in _settings_changed(run, bases[run.paper_case])} for run in runs}
    pairs, refused = [], []
    for one in (r for r in runs if r.paper_case == 1):
        for two in (r for r in runs if r.paper_case == 2):
            if (one.times[0], one.times[-1]) != (two.times[0], two.times[-1]):
                refused.append(
                    f"- `{one.label}` and `{two.label}` are not compared: they cover t = "
                    f"{one.times[0]:g}..{one.times[-1]:g} s and {two.times[0]:g}..{two.times[-1]:g} s"
                )
            elif one.start_values.get(one.trajectory) != two.start_values.get(two.trajectory):
                refused.append(
                    f"- `{one.label}` and `{two.label}` are not compared: they follow different "
                    f"reference trajectories ({_settings_text(one.start_values.get(one.trajectory))} and "
                    f"{_settings_text(two.start_values.get(two.trajectory))})"
                )
            elif changed[id(one)] != changed[id(two)]:
                continue  # variants of different settings: each is compared with its own counterpart
            else:
                pairs.append((one, two))
    return pairs, refused


def case_comparison(runs: list[Run]) -> list[str]:
    """Case 2 / case 1 for every pair that may be compared; why not, for the others."""
    names = [f"{k} {n}" for k in ("RMSE", "max") for n in ERROR_NAMES]
    pairs, refused = compared_pairs(runs)
    lines = []
    for one, two in pairs:
        ratios = _ratio_cells(two.indices, one.indices)
        better = sum(1 for r in ratios if r > 1.0)
        lines.append(
            f"- `{one.label}` is better than `{two.label}` on {better} of 6 indices; "
            f"`{two.label}` / `{one.label}`: {min(ratios):.2f}-{max(ratios):.2f} ("
            + ", ".join(f"{name} {r:.2f}" for name, r in zip(names, ratios))
            + ")"
        )
    return lines + refused


FIGURES = (  # (figure, caption) for every run
    (figure_desired, "desired pose, velocities, wheel spin rates (desired and actual), path"),
    (figure_torques, "drive torques and their fuzzy, P and robust parts"),
    (figure_run_errors, "tracking errors e_x, e_y, e_phi and the paths"),
    (figure_memberships, "membership functions along v_R and omega, and where the run was"),
    (figure_adaptation, "norms of the adapted parameters Gamma_hat"),
    (figure_contact, "longitudinal and lateral slips and normal loads of the four wheels"),
)


def write_report(logs, out: Path, strict: bool = False, title: str | None = None, progress=None) -> Path:
    """Draw every figure for every log and write ``report.md`` (tables, ratios, claims, figures).

    ``strict``: refuse an incomplete log instead of marking it. ``title``: the report's
    title (default: the logs' names). ``progress(line)`` is told what is being drawn.
    """
    out = Path(out)
    runs = [load_run(Path(p), strict) for p in logs]
    out.mkdir(parents=True, exist_ok=True)
    figures = []  # (path, caption)
    for run in runs:
        if progress:
            progress(f"report: drawing the figures of {run.path}")
        for draw, caption in FIGURES:
            path = draw(run, out)
            if path is not None:
                figures.append((path, f"{run.heading}: {caption}"))
    for one, two in compared_pairs(runs)[0]:
        caption = f"{one.title} and {two.title} on shared axes: tracking errors and paths"
        figures.append((figure_errors([one, two], out, f"cases_{one.label}_vs_{two.label}.png", caption), caption))
    title = title or "Report on " + ", ".join(r.label for r in runs)
    lines = [
        f"# {title}",
        "",
        f"Generated by `fuzzyslip report` from {len(runs)} log(s): "
        + ", ".join(f"`{r.path.name}`" for r in runs)
        + ". Every number below is computed from them.",
        "",
        "## Quality indices",
        "",
        indices_table(runs),
        "",
        "(e_x, e_y in m, e_phi in rad; " + ", ".join(f"{r.label}: {r.indices['samples']} samples" for r in runs) + ".)",
        "",
    ]
    incomplete = [r for r in runs if r.incomplete]
    if incomplete:
        lines += [
            "## Incomplete logs",
            "",
            "These logs do not cover their whole run; their indices, ratios and "
            "figures cover only the logged part, and they are compared with no run of another length.",
            "",
        ]
        lines += [f"- `{r.label}`: {r.incomplete}" for r in incomplete] + [""]
    comparison = case_comparison(runs)
    if comparison:
        lines += ["## Case 1 against case 2", ""] + comparison + [""]
    table = paper_ratio_table(runs)
    if table:
        lines += [
            "## Against the paper's tables",
            "",
            "Ours divided by the paper's value (1.00: equal; below 1: smaller errors than the paper's).",
            "",
            table,
            "",
        ]
    table = variant_table(runs)
    if table:
        lines += [
            "## Variants against their base run",
            "",
            "Each run divided by the first run of its case (below 1: the change reduces the error).",
            "",
            table,
            "",
        ]
    lines += [
        "## The paper's claims, measured",
        "",
        f"A fall or rise counts beyond {CHANGE_MARGIN:.0%} of the earlier value; claims about adaptation "
        "are n/a for a run that does not adapt.",
        "",
    ]
    for run in runs:
        lines.append(f"### {run.label}")
        lines.append("")
        checks = claim_checks(run)
        if not checks:
            lines.append("- not measured: the run ends before 20 s, the paper path's phases are not all in it")
        for claim, verdict, evidence in checks:
            lines.append(f"- {verdict}: {claim} ({evidence})")
        counted = [v for _, v, _ in checks if v != NOT_APPLICABLE]
        if checks:
            lines.append(f"- {counted.count(HOLDS)} of {len(counted)} applicable claims hold")
        lines.append("")
    lines += ["## Figures", ""]
    for path, caption in figures:
        lines += [f"![{caption}]({path.name})", "", f"*{caption}*", ""]
    report = out / "report.md"
    report.write_text("\n".join(lines).rstrip() + "\n")
    return report


GENERATED_BEGIN = "<!-- generated by `fuzzyslip reproduce --update-docs`: do not edit by hand -->"
GENERATED_END = "<!-- end of generated part -->"


def generated_part(report: Path) -> str:
    """The report's tables, ratios and claims: everything between its title and its figure list."""
    text = Path(report).read_text()
    start = text.index("## Quality indices")
    end = text.index("## Figures")
    return text[start:end].strip()


def update_document(report: Path, document: Path) -> Path:
    """Put the report's generated part into ``document`` between the markers, and refresh the
    figures the document shows (``figures/NAME.png`` beside it) from the report's folder.
    Text outside the markers is kept."""
    document = Path(document)
    if not document.exists():
        raise FuzzyslipError(f"{document}: document to update not found")
    text = document.read_text()
    if GENERATED_BEGIN not in text or GENERATED_END not in text:
        raise FuzzyslipError(
            f"{document}: has no generated part (the markers {GENERATED_BEGIN!r} and "
            f"{GENERATED_END!r}); nothing was changed"
        )
    head, rest = text.split(GENERATED_BEGIN, 1)
    _, tail = rest.split(GENERATED_END, 1)
    document.write_text(f"{head}{GENERATED_BEGIN}\n\n{generated_part(report)}\n\n{GENERATED_END}{tail}")
    figures = document.parent / "figures"
    for name in sorted(set(re.findall(r"\(figures/([\w.-]+\.png)\)", text))):
        image = Path(report).parent / name
        if image.exists():
            figures.mkdir(exist_ok=True)
            (figures / name).write_bytes(image.read_bytes())
    return document
