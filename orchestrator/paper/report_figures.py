"""The report's figures (the paper's Fig. 6 to 10 and the slips), drawn from a :class:`Run`.

Figures are drawn headless: matplotlib Figure objects saved to PNG, without pyplot, so that
drawing a report never changes the backend of the program it runs in (a notebook's). Time
series come from the run's per-pixel envelopes, paths and histograms from its thinned values
(:mod:`fuzzyslip.paper.report_runs`): a figure of an hour's run takes as long as one of seconds.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from fuzzyslip_models.components import FuzzySettings
from fuzzyslip_models.fuzzy import MembershipGrid

from .indices import ERROR_NAMES
from .report_runs import ARC, DISTURBANCE, Run


def _phases(a, run: Run) -> None:
    """The arc (shaded) and the f_r step (dotted) where they fall inside the run's time span."""
    start, end = run.span
    if ARC[0] < end and ARC[1] > start:
        a.axvspan(max(ARC[0], start), min(ARC[1], end), color="orange", alpha=0.08)
    if start <= DISTURBANCE <= end:
        a.axvline(DISTURBANCE, color="grey", ls=":", lw=1)


def _plot(a, line, *args, **kwargs) -> None:
    """Plot ``line`` (``(x, y)``) if the log has it (a swapped-in plant may lack optional outputs)."""
    if line is not None:
        a.plot(*line, *args, **kwargs)


def _path(run: Run, instance: str | None, x: str, y: str):
    """A path's thinned ``(x, y)``, or None."""
    xs, ys = run.points(instance, x), run.points(instance, y)
    return None if xs is None or ys is None else (xs, ys)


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
    fig, ax = new_figure(2, 2, figsize=(11, 7))
    _plot(ax[0, 0], run.line(run.trajectory, "x_d"), label="x_d [m]")
    _plot(ax[0, 0], run.line(run.trajectory, "y_d"), label="y_d [m]")
    _plot(ax[0, 0], run.line(run.trajectory, "phi_d"), label="phi_d [rad]")
    ax[0, 0].set(title="a) desired pose of R", xlabel="t [s]", ylabel="x_d, y_d [m]; phi_d [rad]")
    _plot(ax[0, 1], run.line(run.trajectory, "v_d"), label="v_d [m/s]")
    _plot(ax[0, 1], run.line(run.trajectory, "omega_d"), label="omega_d [rad/s]")
    ax[0, 1].set(title="b) desired velocities", xlabel="t [s]", ylabel="v_d [m/s], omega_d [rad/s]")
    for side in ("left", "right"):
        _plot(ax[1, 0], run.line(run.trajectory, f"omega_wheel_{side}_d"), label=f"desired {side}")
        _plot(ax[1, 0], run.line(run.plant, f"omega_wheel_{side}"), "--", label=f"actual {side}")
    ax[1, 0].set(title="c) wheel spin rates", xlabel="t [s]", ylabel="rad/s")
    _plot(ax[1, 1], _path(run, run.trajectory, "x_d", "y_d"), label="desired path")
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
    fig, ax = new_figure(2, 2, figsize=(11, 7), sharex=True)
    parts = [
        ("tau", "a) total torque"),
        ("tau_fuzzy", "b) fuzzy compensation"),
        ("tau_p", "c) P term"),
        ("tau_robust", "d) robust term"),
    ]
    for a, (prefix, title) in zip(ax.flat, parts):
        for side in ("left", "right"):
            _plot(a, run.line(run.fuzzy, f"{prefix}_{side}"), label=f"{prefix}_{side}")
        _phases(a, run)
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
        for a, error in zip(ax.flat[:3], ERROR_NAMES):
            _plot(a, run.lines.get(error), label=label)
    for a, error, unit in zip(ax.flat[:3], ERROR_NAMES, ("m", "m", "rad")):
        _phases(a, runs[0])
        a.set(title=error, xlabel="t [s]", ylabel=f"{error} [{unit}]")
        _finish(a)
    a = ax[1, 1]
    _plot(a, _path(runs[0], runs[0].trajectory, "x_d", "y_d"), color="black", lw=1, label="desired path")
    for run in runs:
        label = "actual path" + (f" ({run.title})" if len(runs) > 1 else "")
        _plot(a, _path(run, run.plant, "x", "y"), "--", label=label)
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
        visited = run.points(run.plant, signal)
        if visited is None:
            visited = np.zeros(0)
        lo = min([min(centres) - 2 * max(widths), *([float(np.min(visited))] if len(visited) else [])])
        hi = max([max(centres) + 2 * max(widths), *([float(np.max(visited))] if len(visited) else [])])
        x = np.linspace(lo, hi, 400)
        for c, w in zip(centres, widths):
            a.plot(x, np.exp(-(((x - c) / w) ** 2)), label=f"c = {c:g}")
        a.set(xlabel=label, ylabel="membership", ylim=(0, 1.05))
        # the visited density on its own axis, so that no bar is cut off
        density = a.twinx()
        if len(visited):
            density.hist(visited, bins=60, density=True, alpha=0.25, color="grey", label="visited")
        density.set(ylabel="density of visited values")
        handles = a.get_legend_handles_labels()[0] + density.get_legend_handles_labels()[0]
        a.legend(handles=handles, fontsize=8)
        a.grid(True, alpha=0.3)
    fig.suptitle(f"{run.heading}: memberships along v_R and omega (paper Fig. 6)")
    return _save(fig, out, f"fig6_memberships_{run.label}.png")


def adapts(run: Run) -> bool:
    """Whether the run's fuzzy controller adapts (compensation on)."""
    return run.fuzzy is not None and bool(membership_settings(run).compensation)


def figure_adaptation(run: Run, out: Path) -> Path | None:
    if not adapts(run) or run.line(run.fuzzy, "gamma_norm") is None:
        return None
    fig, ax = new_figure(figsize=(8, 3.6))
    for name in ("gamma_norm", "gamma_norm_v", "gamma_norm_omega"):
        _plot(ax, run.line(run.fuzzy, name), label=name)
    _phases(ax, run)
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
    if any(run.line(run.plant, f"{kind}_{i}") is None for kind in kinds for i in WHEELS):
        return None
    fig, ax = new_figure(3, 1, figsize=(9, 8), sharex=True)
    for a, kind in zip(ax, kinds):
        for i, (label, color, style) in WHEELS.items():
            _plot(a, run.line(run.plant, f"{kind}_{i}"), ls=style, color=color, lw=1, label=label)
        _phases(a, run)
    ax[0].set(title="longitudinal slip", ylabel="slip (dimensionless)")
    ax[1].set(title="lateral slip", ylabel="slip (dimensionless)")
    ax[2].set(title="normal loads", ylabel="N", xlabel="t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, ncol=4)
    fig.suptitle(f"{run.heading}: wheel slips and loads (dotted: f_r step)")
    return _save(fig, out, f"contact_{run.label}.png")


FIGURES = (  # (figure, caption) for every run
    (figure_desired, "desired pose, velocities, wheel spin rates (desired and actual), path"),
    (figure_torques, "drive torques and their fuzzy, P and robust parts"),
    (figure_run_errors, "tracking errors e_x, e_y, e_phi and the paths"),
    (figure_memberships, "membership functions along v_R and omega, and where the run was"),
    (figure_adaptation, "norms of the adapted parameters Gamma_hat"),
    (figure_contact, "longitudinal and lateral slips and normal loads of the four wheels"),
)
