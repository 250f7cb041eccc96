"""``fuzzyslip report``: the paper's figures, tables and claim checks from MCAP logs.

Everything is computed from the logs (and the scenario text they carry), never from a
live run. Figures are drawn headless with matplotlib's Agg backend.
"""
from __future__ import annotations

import json
import re
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from fuzzyslip_models.components import FuzzySettings  # noqa: E402
from fuzzyslip_models.fuzzy import MembershipGrid  # noqa: E402

from .errors import FuzzyslipError  # noqa: E402
from .log_reader import incomplete_warning, indices_of, read_log  # noqa: E402
from .metrics import ERROR_NAMES, PAPER_TABLES  # noqa: E402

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
    stop_time: float            # the time the log covers: the scenario's, or less for an incomplete log
    incomplete: str | None = None

    @property
    def title(self) -> str:
        """The label, marked when the log does not cover the whole run (tables, figure titles)."""
        return f"{self.label} (incomplete)" if self.incomplete else self.label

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
    case = int(meta["paper_case"]) if meta.get("paper_case") else None
    # The effective start values (file plus overrides); logs of 0.1 carry the file's only.
    start_values = json.loads(meta["start_values"]) if "start_values" in meta else {
        name: spec.get("start", {}) for name, spec in scenario.get("instances", {}).items()}
    indices = indices_of(data, path)
    times = data.times[roles["plant"]]
    n = indices["samples"] + 1  # the indices' samples plus the start point: the channels' common length
    stop_time = float(meta["stop_time"]) if not data.incomplete else float(times[n - 1])
    return Run(Path(path), Path(path).stem, case, times[:n], {k: v[:n] for k, v in data.signals.items()}, scenario,
               roles["plant"], roles["trajectory"], _find_model(scenario, "KinematicController"),
               _find_model(scenario, "AdaptiveFuzzyController"), indices, start_values, stop_time,
               data.incomplete)


def errors(run: Run):
    """World errors at the logged points: e_x, e_y [m], e_phi [rad]."""
    return (run.s(run.trajectory, "x_d") - run.s(run.plant, "x"),
            run.s(run.trajectory, "y_d") - run.s(run.plant, "y"),
            run.s(run.trajectory, "phi_d") - run.s(run.plant, "phi"))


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
    checks.append(("errors are largest on the arc", HOLDS if on_arc > off_arc else FAILS,
                   f"max position error {on_arc * 1000:.1f} mm on the arc vs {off_arc * 1000:.1f} mm elsewhere"))
    for name, values, unit, scale in (("e_x", e_x, "mm", 1000), ("e_y", e_y, "mm", 1000),
                                      ("e_phi", e_phi, "mrad", 1000)):
        early = float(np.sqrt(np.mean(values[_window(t, 6.5, 9.0)] ** 2)))
        late = float(np.sqrt(np.mean(values[_window(t, 9.0, 12.0)] ** 2)))
        verdict = (HOLDS if _falls(early, late) else FAILS) if learning else NOT_APPLICABLE
        checks.append((f"{name} falls on the arc as adaptation proceeds", verdict,
                       f"RMS {early * scale:.1f} {unit} on 6.5-9 s, {late * scale:.1f} {unit} on 9-12 s"
                       + ("" if learning else "; this run does not adapt")))
    before, after = position[_window(t, 8.0, 12.0)].max(), position[_window(t, 12.0, 16.0)].max()
    checks.append(("errors stay bounded through the 12 s disturbance",
                   HOLDS if after < 2.0 * before + 0.005 else FAILS,
                   f"max position error {before * 1000:.1f} mm on 8-12 s, {after * 1000:.1f} mm on 12-16 s"))
    if run.fuzzy is not None:
        tau_l, tau_r = run.s(run.fuzzy, "tau_left"), run.s(run.fuzzy, "tau_right")
        pre, post = _window(t, 11.0, 12.0), _window(t, 12.5, 13.5)
        left_pre, left_post = tau_l[pre].mean(), tau_l[post].mean()
        right_pre, right_post = abs(tau_r[pre]).mean(), abs(tau_r[post]).mean()
        rises = left_post > (1.0 + CHANGE_MARGIN) * left_pre if left_pre > 0 else left_post > left_pre
        checks.append(("at the disturbance tau_left rises and |tau_right| falls",
                       HOLDS if rises and _falls(right_pre, right_post) else FAILS,
                       f"mean tau_left {left_pre:.3f} -> {left_post:.3f} N m, mean |tau_right| {right_pre:.3f} -> "
                       f"{right_post:.3f} N m (11-12 s -> 12.5-13.5 s)"))
        span = _window(t, 8.0, 20.0)
        fuzzy = np.abs(run.s(run.fuzzy, "tau_fuzzy_left")[span]) + np.abs(run.s(run.fuzzy, "tau_fuzzy_right")[span])
        rest = (np.abs(run.s(run.fuzzy, "tau_p_left")[span]) + np.abs(run.s(run.fuzzy, "tau_p_right")[span])
                + np.abs(run.s(run.fuzzy, "tau_robust_left")[span])
                + np.abs(run.s(run.fuzzy, "tau_robust_right")[span]))
        claim = "the fuzzy part dominates the torque after adaptation"
        if learning:
            checks.append((claim, HOLDS if fuzzy.mean() > rest.mean() else FAILS,
                           f"mean |fuzzy| {fuzzy.mean():.3f} N m vs mean |P + robust| {rest.mean():.3f} N m "
                           f"over 8-20 s"))
        else:
            checks.append((claim, NOT_APPLICABLE, "this run has no fuzzy compensation"))
    return checks


# --------------------------------------------------------------------------- figures
def _save(fig, out: Path, name: str) -> Path:
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_desired(run: Run, out: Path) -> Path:
    """Fig. 7: desired kinematics, wheel speeds and path."""
    t = run.times
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    ax[0, 0].plot(t, run.s(run.trajectory, "x_d"), label="x_d")
    ax[0, 0].plot(t, run.s(run.trajectory, "y_d"), label="y_d")
    ax[0, 0].plot(t, run.s(run.trajectory, "phi_d"), label="phi_d [rad]")
    ax[0, 0].set(title="a) desired pose of R", xlabel="t [s]", ylabel="x_d, y_d [m]; phi_d [rad]")
    ax[0, 1].plot(t, run.s(run.trajectory, "v_d"), label="v_d [m/s]")
    ax[0, 1].plot(t, run.s(run.trajectory, "omega_d"), label="omega_d [rad/s]")
    ax[0, 1].set(title="b) desired velocities", xlabel="t [s]", ylabel="v_d [m/s], omega_d [rad/s]")
    for side in ("left", "right"):
        desired = run.s(run.trajectory, f"omega_wheel_{side}_d")
        if desired is not None:
            ax[1, 0].plot(t, desired, label=f"desired {side}")
        ax[1, 0].plot(t, run.s(run.plant, f"omega_wheel_{side}"), "--", label=f"actual {side}")
    ax[1, 0].set(title="c) wheel spin rates", xlabel="t [s]", ylabel="rad/s")
    ax[1, 1].plot(run.s(run.trajectory, "x_d"), run.s(run.trajectory, "y_d"), label="desired path")
    ax[1, 1].set(title="d) desired path of R", xlabel="x [m]", ylabel="y [m]", aspect="equal")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{run.title}: desired motion (paper Fig. 7)")
    return _save(fig, out, f"fig7_desired_{run.label}.png")


def figure_torques(run: Run, out: Path) -> Path | None:
    """Fig. 8: torques and their fuzzy, P and robust parts."""
    if run.fuzzy is None:
        return None
    t = run.times
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    parts = [("tau", "a) total torque"), ("tau_fuzzy", "b) fuzzy compensation"), ("tau_p", "c) P term"),
             ("tau_robust", "d) robust term")]
    for a, (prefix, title) in zip(ax.flat, parts):
        for side in ("left", "right"):
            a.plot(t, run.s(run.fuzzy, f"{prefix}_{side}"), label=f"{prefix}_{side}")
        a.axvline(DISTURBANCE, color="grey", ls=":", lw=1)
        a.set(title=title, xlabel="t [s]", ylabel="N m")
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{run.title}: control signals (paper Fig. 8; dotted: f_r step)")
    return _save(fig, out, f"fig8_torques_{run.label}.png")


def figure_errors(run: Run, out: Path, number: int) -> Path:
    """Fig. 9 / Fig. 10: tracking errors and desired vs actual path."""
    t = run.times
    e = errors(run)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for a, values, name, unit in zip(ax.flat[:3], e, ERROR_NAMES, ("m", "m", "rad")):
        a.plot(t, values)
        a.axvline(DISTURBANCE, color="grey", ls=":", lw=1)
        a.axvspan(*ARC, color="orange", alpha=0.08)
        a.set(title=name, xlabel="t [s]", ylabel=f"{name} [{unit}]")
        a.grid(True, alpha=0.3)
    a = ax[1, 1]
    a.plot(run.s(run.trajectory, "x_d"), run.s(run.trajectory, "y_d"), label="trajd")
    a.plot(run.s(run.plant, "x"), run.s(run.plant, "y"), "--", label="traj")
    a.set(title="desired and actual path", xlabel="x [m]", ylabel="y [m]", aspect="equal")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    fig.suptitle(f"{run.title}: tracking errors (paper Fig. {number}; shaded: arc, dotted: f_r step)")
    return _save(fig, out, f"fig{number}_errors_{run.label}.png")


def membership_settings(run: Run) -> FuzzySettings:
    start = run.start_values.get(run.fuzzy, {})
    known = {f.name for f in fields(FuzzySettings)}
    return FuzzySettings(**{k: v for k, v in start.items() if k in known})


def figure_memberships(run: Run, out: Path) -> Path | None:
    """Fig. 6 analogue: the Gaussian memberships and where the premise actually was."""
    if run.fuzzy is None:
        return None
    grid: MembershipGrid = membership_settings(run).law().grid
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for a, centres, widths, signal, label in zip(
            ax, grid.centres, grid.widths, ("v_meas", "omega_meas"), ("v_R [m/s]", "omega [rad/s]")):
        visited = run.s(run.plant, signal)
        lo = min(min(centres) - 2 * max(widths), float(np.min(visited)))
        hi = max(max(centres) + 2 * max(widths), float(np.max(visited)))
        x = np.linspace(lo, hi, 400)
        for c, w in zip(centres, widths):
            a.plot(x, np.exp(-((x - c) / w) ** 2), label=f"c = {c:g}")
        a.hist(visited, bins=60, density=True, alpha=0.25, color="grey",
               weights=np.full(visited.shape, 1.0), label="visited (density)")
        a.set(xlabel=label, ylabel="membership", ylim=(0, 1.25))
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"{run.title}: memberships along v_R and omega (paper Fig. 6)")
    return _save(fig, out, f"fig6_memberships_{run.label}.png")


def figure_adaptation(run: Run, out: Path) -> Path | None:
    if not adapts(run) or run.s(run.fuzzy, "gamma_norm") is None:
        return None
    t = run.times
    fig, ax = plt.subplots(figsize=(8, 3.6))
    for name in ("gamma_norm", "gamma_norm_v", "gamma_norm_omega"):
        ax.plot(t, run.s(run.fuzzy, name), label=name)
    ax.axvline(DISTURBANCE, color="grey", ls=":", lw=1)
    ax.set(title=f"{run.title}: adaptation of Gamma_hat", xlabel="t [s]", ylabel="norm [N m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out, f"gamma_{run.label}.png")


def figure_contact(run: Run, out: Path) -> Path | None:
    if run.s(run.plant, "slip_long_1") is None:
        return None
    t = run.times
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    labels = {1: "FL", 2: "FR", 3: "RL", 4: "RR"}
    for i in range(1, 5):
        ax[0].plot(t, run.s(run.plant, f"slip_long_{i}"), label=labels[i])
        ax[1].plot(t, run.s(run.plant, f"slip_lat_{i}"), label=labels[i])
        ax[2].plot(t, run.s(run.plant, f"normal_force_{i}"), label=labels[i])
    ax[0].set(title="longitudinal slip", ylabel="1")
    ax[1].set(title="lateral slip", ylabel="1")
    ax[2].set(title="normal loads", ylabel="N", xlabel="t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8, ncol=4)
    fig.suptitle(f"{run.title}: wheel slips and loads")
    return _save(fig, out, f"contact_{run.label}.png")


# ---------------------------------------------------------------------------- report
def indices_table(runs: list[Run]) -> str:
    head = "| run | " + " | ".join(f"RMSE {n}" for n in ERROR_NAMES) + " | " + \
        " | ".join(f"max {n}" for n in ERROR_NAMES) + " |"
    lines = [head, "|" + "---|" * 7]
    shown = set()
    for run in runs:
        if run.paper_case in PAPER_TABLES and run.paper_case not in shown:
            shown.add(run.paper_case)
            p = PAPER_TABLES[run.paper_case]
            lines.append(f"| paper case {run.paper_case} | " + " | ".join(
                f"{p[k][n]:.4g}" for k in ("rmse", "max") for n in ERROR_NAMES) + " |")
        lines.append(f"| {run.title} | " + " | ".join(
            f"{run.indices[k][n]:.4g}" for k in ("rmse", "max") for n in ERROR_NAMES) + " |")
    return "\n".join(lines)


def _settings_changed(run: Run, base: Run) -> list[str]:
    """``instance.variable = value`` for every start value in which ``run`` differs from ``base``."""
    changed = []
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


RATIO_HEAD = ("| " + " | ".join(["{}"] + [f"{k} {n}" for k in ("RMSE", "max") for n in ERROR_NAMES] + ["range"])
              + " |\n|" + "---|" * 8)


def paper_ratio_table(runs: list[Run]) -> str:
    """Ours / the paper's table, per index, for every full-length run of a paper case."""
    rows = [_ratio_row(f"{r.label} / paper Table {r.paper_case}", _ratio_cells(r.indices, PAPER_TABLES[r.paper_case]))
            for r in runs if r.paper_case in PAPER_TABLES and _full_length(r)]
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
        changed = ", ".join(_settings_changed(run, base)) or "nothing in the start values"
        rows.append(_ratio_row(f"{run.label} / {base.label} ({changed})", _ratio_cells(run.indices, base.indices)))
    return "\n".join([RATIO_HEAD.format("ratio (what differs)")] + rows) if rows else ""


def case_comparison(runs: list[Run]) -> list[str]:
    """Case 2 / case 1 for every pair of the same length whose settings differ from their bases alike."""
    bases = base_runs(runs)
    changed = {id(run): {c.split(" = ")[0] for c in _settings_changed(run, bases[run.paper_case])} for run in runs}
    names = [f"{k} {n}" for k in ("RMSE", "max") for n in ERROR_NAMES]
    lines = []
    for one in (r for r in runs if r.paper_case == 1):
        for two in (r for r in runs if r.paper_case == 2):
            if one.stop_time != two.stop_time or changed[id(one)] != changed[id(two)]:
                continue
            ratios = _ratio_cells(two.indices, one.indices)
            better = sum(1 for r in ratios if r > 1.0)
            lines.append(f"- `{one.label}` is better than `{two.label}` on {better} of 6 indices; "
                         f"`{two.label}` / `{one.label}`: {min(ratios):.2f}-{max(ratios):.2f} ("
                         + ", ".join(f"{name} {r:.2f}" for name, r in zip(names, ratios)) + ")")
    return lines


def write_report(logs, out: Path, strict: bool = False) -> Path:
    """Draw every figure for every log and write ``report.md`` (tables, ratios, claims, figures).

    ``strict``: refuse an incomplete log instead of marking it.
    """
    out = Path(out)
    runs = [load_run(Path(p), strict) for p in logs]
    out.mkdir(parents=True, exist_ok=True)
    figures = []
    for i, run in enumerate(runs):
        number = 10 if run.paper_case == 2 else 9
        for path in (figure_desired(run, out), figure_torques(run, out), figure_errors(run, out, number),
                     figure_memberships(run, out), figure_adaptation(run, out), figure_contact(run, out)):
            if path is not None:
                figures.append(path)
    lines = ["# Reproduction report", "", f"Generated by `fuzzyslip report` from {len(runs)} log(s): "
             + ", ".join(f"`{r.path.name}`" for r in runs) + ". Every number below is computed from them.",
             "", "## Quality indices", "", indices_table(runs),
             "", "(e_x, e_y in m, e_phi in rad; " + ", ".join(f"{r.label}: {r.indices['samples']} samples"
                                                          for r in runs) + ".)",
             ""]
    incomplete = [r for r in runs if r.incomplete]
    if incomplete:
        lines += ["## Incomplete logs", "", "These logs do not cover their whole run; their indices, ratios and "
                  "figures cover only the logged part, and they are compared with no run of another length.", ""]
        lines += [f"- `{r.label}`: {r.incomplete}" for r in incomplete] + [""]
    comparison = case_comparison(runs)
    if comparison:
        lines += ["## Case 1 against case 2", ""] + comparison + [""]
    table = paper_ratio_table(runs)
    if table:
        lines += ["## Against the paper's tables", "", "Ours divided by the paper's value (1.00: equal; below 1: "
                  "smaller errors than the paper's).", "", table, ""]
    table = variant_table(runs)
    if table:
        lines += ["## Variants against their base run", "",
                  "Each run divided by the first run of its case (below 1: the change reduces the error).", "",
                  table, ""]
    lines += ["## The paper's claims, measured", "",
              f"A fall or rise counts beyond {CHANGE_MARGIN:.0%} of the earlier value; claims about adaptation "
              "are n/a for a run that does not adapt.", ""]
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
    lines += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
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
        raise FuzzyslipError(f"{document}: has no generated part (the markers {GENERATED_BEGIN!r} and "
                             f"{GENERATED_END!r}); nothing was changed")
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
