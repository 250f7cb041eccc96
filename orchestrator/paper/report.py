"""``fuzzyslip report``: the paper's tables and claim checks from MCAP logs, with the figures.

Everything is computed from the logs (and the scenario text they carry), never from a
live run: each log is read once, chunk by chunk, into a :class:`~fuzzyslip.paper.report_runs.Run`
(:func:`~fuzzyslip.paper.report_runs.load_run`), and the figures are drawn from it
(:mod:`fuzzyslip.paper.report_figures`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..cosim.errors import FuzzyslipError
from .indices import ERROR_NAMES, PAPER_TABLES
from .report_figures import FIGURES, adapts, figure_errors
from .report_runs import ARC, CLAIMS_END, PAPER_STOP_TIME, Run, load_run

__all__ = ["claim_checks", "load_run", "write_report", "update_document", "case_comparison"]


def _window(t, a, b):
    return (t > a) & (t <= b)


HOLDS, FAILS, NOT_APPLICABLE = "holds", "does not hold", "n/a"
# A fall (or rise) counts only when it exceeds this fraction of the earlier value.
CHANGE_MARGIN = 0.02


def _falls(early: float, late: float) -> bool:
    return late < (1.0 - CHANGE_MARGIN) * early


def claim_checks(run: Run) -> list[tuple[str, str, str]]:
    """The qualitative claims of the paper's section 6, measured on one run.

    Each is ``(claim, verdict, evidence)`` with verdict ``holds``, ``does not hold`` or
    ``n/a`` (the claim is about adaptation and the run does not adapt). A fall counts
    only beyond :data:`CHANGE_MARGIN`. The claims refer to the paper path's phases (arc
    6-14 s, disturbance at 12 s, braking from 20.5 s): a run that ends before 20 s is too
    short to measure them, and gets none.
    """
    if run.span[1] < CLAIMS_END:
        return []
    t = run.window["time"]
    e_x, e_y, e_phi = (run.window[name] for name in ERROR_NAMES)
    position = np.hypot(e_x, e_y)
    arc, straight = _window(t, *ARC), ~_window(t, *ARC) & (t > 0)
    learning = adapts(run)
    checks = []
    on_arc, off_arc = position[arc].max(), max(position[straight].max(), run.position_max_after)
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
        tau_l, tau_r = run.at_claims(run.fuzzy, "tau_left"), run.at_claims(run.fuzzy, "tau_right")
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
        fuzzy = np.abs(run.at_claims(run.fuzzy, "tau_fuzzy_left")[span]) + np.abs(
            run.at_claims(run.fuzzy, "tau_fuzzy_right")[span]
        )
        rest = (
            np.abs(run.at_claims(run.fuzzy, "tau_p_left")[span])
            + np.abs(run.at_claims(run.fuzzy, "tau_p_right")[span])
            + np.abs(run.at_claims(run.fuzzy, "tau_robust_left")[span])
            + np.abs(run.at_claims(run.fuzzy, "tau_robust_right")[span])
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
    trajectory and differ from the base run of their case in the same settings, and run the same
    plant (case 1 and case 2 as the paper compares them)."""
    bases = base_runs(runs)

    def setting(change: str) -> str:  # a plant swap is compared with the same plant only
        return change if change.startswith("plant = ") else change.split(" = ")[0]

    changed = {id(run): {setting(c) for c in _settings_changed(run, bases[run.paper_case])} for run in runs}
    pairs, refused = [], []
    for one in (r for r in runs if r.paper_case == 1):
        for two in (r for r in runs if r.paper_case == 2):
            if one.span != two.span:
                refused.append(
                    f"- `{one.label}` and `{two.label}` are not compared: they cover t = "
                    f"{one.span[0]:g}..{one.span[1]:g} s and {two.span[0]:g}..{two.span[1]:g} s"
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


def plant_table(runs: list[Run]) -> str:
    """Both cases on every plant the runs hold with nothing else changed: the indices side by
    side and on how many of the six case 1 is better ("" unless two plants are there)."""
    bases = base_runs(runs)
    by_plant: dict[str, dict[int, Run]] = {}
    for run in runs:
        if run.paper_case in (1, 2) and run.span == bases[run.paper_case].span:
            changed = _settings_changed(run, bases[run.paper_case])
            if all(c.startswith("plant = ") for c in changed):
                by_plant.setdefault(run.plant_model, {}).setdefault(run.paper_case, run)
    complete = {plant: cases for plant, cases in by_plant.items() if len(cases) == 2}
    if len(complete) < 2:
        return ""
    names = [f"{k} {n}" for k in ("RMSE", "max") for n in ERROR_NAMES]
    rows = ["| plant | case | " + " | ".join(names) + " | case 1 better on |", "|" + "---|" * 9]
    for plant, cases in complete.items():
        one, two = cases[1], cases[2]
        better = sum(1 for r in _ratio_cells(two.indices, one.indices) if r > 1.0)
        for case, run in ((1, one), (2, two)):
            cells = " | ".join(f"{run.indices[k][n]:.4g}" for k in ("rmse", "max") for n in ERROR_NAMES)
            rows.append(
                f"| {plant} | {case} (`{run.label}`) | {cells} | " + (f"{better} of 6 |" if case == 1 else " |")
            )
    return "\n".join(rows)


def write_report(
    logs, out: Path, strict: bool = False, title: str | None = None, progress=None, draw_figures: bool = True
) -> Path:
    """Draw every figure for every log and write ``report.md`` (tables, ratios, claims, figures).

    ``strict``: refuse an incomplete log instead of marking it. ``title``: the report's
    title (default: the logs' names). ``progress(line)`` is told what is being drawn.
    ``draw_figures=False``: the tables, ratios and claims only (a minute less for 13 runs).
    """
    out = Path(out)
    runs = [load_run(Path(p), strict) for p in logs]
    out.mkdir(parents=True, exist_ok=True)
    figures = []  # (path, caption)
    for run in runs if draw_figures else ():
        if progress:
            progress(f"report: drawing the figures of {run.path}")
        for draw, caption in FIGURES:
            path = draw(run, out)
            if path is not None:
                figures.append((path, f"{run.heading}: {caption}"))
    for one, two in compared_pairs(runs)[0] if draw_figures else ():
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
    table = plant_table(runs)
    if table:
        lines += [
            "## The controllers on other plants",
            "",
            "Both cases, unchanged but for the plant: the slip model they were designed on (RobotPlant or its "
            "native twin), the robot in the MuJoCo physics engine (MujocoPlant: rigid bodies, Coulomb friction "
            "cones, soft contacts) and the plant without slip (IdealPlant).",
            "",
            table,
            "",
        ]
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
    lines += ["## Figures", ""] + ([] if draw_figures else ["(not drawn: `--no-figures`)", ""])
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
