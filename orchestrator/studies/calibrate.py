"""Calibration: bounded instance parameters fitted to published quality indices or to a
reference trajectory, with ``scipy.optimize`` (differential evolution, then a bounded
Nelder-Mead polish), every objective evaluation fanned out through the sweep's executors.

A configuration (TOML, docs/calibration.md) names the parameters and their bounds (one
value for every target scenario) and the targets: quality indices of scenarios (the
objective: the weighted mean squared log ratio of our index to the target's) or a
reference trajectory (CSV or MCAP of ``t, x, y, phi``: the mean squared pose error at its
times, heading weighted by ``heading_weight`` metres per radian). The result: the best
parameters, every evaluation in ``history.csv`` (written as it comes), the objective's
history as a figure, a table of fitted against target, each index's sensitivity to each
parameter at the optimum, and each target scenario with the fitted values written in.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.errors import FuzzyslipError
from ..cosim.executors import WorkerLost
from ..cosim.executors import executor as make_executor
from ..cosim.scenario_reader import check_keys, read_toml
from ..paper.indices import ERROR_NAMES, PAPER_TABLES
from ..paper.scenarios import file_named_in, load_scenario

KINDS = ("rmse", "max")
# Sensitivity: the elasticity d ln(index) / d ln(parameter), by central differences of this size
SENSITIVITY_STEP = 0.05
# An evaluation whose run fails scores this (the optimiser then avoids the region)
FAILED_OBJECTIVE = 1e6


@dataclass(frozen=True)
class Target:
    """Quality indices of ``scenario`` to match (``indices[kind][name]``, with ``weights``), or
    a reference trajectory ``reference`` (t, x, y, phi) to follow."""

    scenario: Path
    indices: dict = field(default_factory=dict)
    weights: dict = field(default_factory=dict)
    reference: Path | None = None
    heading_weight: float = 1.0
    # the reference's t, x, y, phi arrays, read once with the configuration
    trajectory: dict | None = field(default=None, compare=False, repr=False)

    def label(self) -> str:
        return self.scenario.stem


@dataclass(frozen=True)
class Calibration:
    source: Path
    name: str
    parameters: dict  # "instance.variable" -> (low, high)
    targets: tuple
    runner: str = "in-process"
    maxiter: int = 8
    popsize: int = 6
    seed: int | None = 1
    polish_evaluations: int = 20
    stop_time: float | None = None


def load_calibration(path: Path | str) -> Calibration:
    path = Path(path)
    return calibration_from_dict(read_toml(path, "calibration"), path)


def _number(value, where: str) -> float:
    """``value`` as a finite float, or a one-line error naming where it stands."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise FuzzyslipError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def calibration_from_dict(data: dict, source: Path | str = Path("calibration.toml")) -> Calibration:
    source = Path(source)
    check_keys(data, ("calibrate", "parameters", "targets"), "the calibration", source)
    settings = data.get("calibrate", {})
    check_keys(
        settings,
        ("name", "runner", "maxiter", "popsize", "seed", "polish_evaluations", "stop_time"),
        "[calibrate]",
        source,
    )
    runner = settings.get("runner", "in-process")
    if runner not in ("fmi", "in-process"):
        raise FuzzyslipError(f"{source}: [calibrate].runner = {runner!r} must be fmi or in-process")
    for key in ("maxiter", "popsize", "polish_evaluations"):
        value = settings.get(key, 1)
        if not isinstance(value, int) or isinstance(value, bool) or value < (0 if key == "polish_evaluations" else 1):
            raise FuzzyslipError(
                f"{source}: [calibrate].{key} must be a whole number >= "
                f"{0 if key == 'polish_evaluations' else 1}, got {value!r}"
            )
    parameters = {}
    for name, bounds in (data.get("parameters") or {}).items():
        where = f'{source}: [parameters]."{name}"'
        if "." not in name:
            raise FuzzyslipError(f"{where}: a parameter is 'instance.variable'")
        check_keys(bounds, ("low", "high"), f'[parameters]."{name}"', source)
        low, high = bounds.get("low"), bounds.get("high")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (low, high)) or not low < high:
            raise FuzzyslipError(f"{where}: needs bounds low < high, got low = {low!r}, high = {high!r}")
        parameters[name] = (float(low), float(high))
    if not parameters:
        raise FuzzyslipError(f"{source}: the calibration has no [parameters] to fit")
    targets = []
    for i, raw in enumerate(data.get("targets") or []):
        where = f"{source}: targets[{i}]"
        check_keys(
            raw, ("scenario", "paper", "rmse", "max", "weights", "reference", "heading_weight"), f"targets[{i}]", source
        )
        if "scenario" not in raw:
            raise FuzzyslipError(f"{where} is missing the key 'scenario'")
        scenario = file_named_in(source, raw["scenario"], f"targets[{i}].scenario")
        try:
            load_scenario(scenario)
        except FuzzyslipError as exc:
            raise FuzzyslipError(f"{where}.scenario: {exc}") from None
        indices = {}
        if "paper" in raw:
            if raw["paper"] not in PAPER_TABLES:
                raise FuzzyslipError(f"{where}.paper = {raw['paper']!r} must be one of {sorted(PAPER_TABLES)}")
            indices = {kind: dict(PAPER_TABLES[raw["paper"]][kind]) for kind in KINDS}
        for kind in KINDS:
            if kind in raw:
                check_keys(raw[kind], ERROR_NAMES, f"targets[{i}].{kind}", source)
                given = {k: _number(v, f"{where}.{kind}.{k}") for k, v in raw[kind].items()}
                indices.setdefault(kind, {}).update(given)
        weights = raw.get("weights", {})
        check_keys(
            weights, tuple(f"{kind}_{name}" for kind in KINDS for name in ERROR_NAMES), f"targets[{i}].weights", source
        )
        for key, value in weights.items():
            _number(value, f"{where}.weights.{key}")
        reference = file_named_in(source, raw["reference"], f"targets[{i}].reference") if "reference" in raw else None
        trajectory = None
        if reference is not None:
            if not reference.is_file():
                raise FuzzyslipError(f"{where}.reference: file not found: {reference}")
            trajectory = reference_trajectory(reference)  # a broken file is refused here, before any run
        if (reference is None) == (not indices):
            raise FuzzyslipError(f"{where}: give either indices (paper, rmse, max) or a reference trajectory")
        targets.append(
            Target(
                scenario,
                indices,
                dict(weights),
                reference,
                _number(raw.get("heading_weight", 1.0), f"{where}.heading_weight"),
                trajectory,
            )
        )
    if not targets:
        raise FuzzyslipError(f"{source}: the calibration has no [[targets]]")
    stop = settings.get("stop_time")
    if stop is not None:
        _number(stop, f"{source}: [calibrate].stop_time")
    if not isinstance(settings.get("seed", 1), int) or isinstance(settings.get("seed", 1), bool):
        raise FuzzyslipError(f"{source}: [calibrate].seed must be a whole number, got {settings['seed']!r}")
    if not isinstance(settings.get("name", ""), str):
        raise FuzzyslipError(f"{source}: [calibrate].name must be a string, got {settings['name']!r}")
    return Calibration(
        source,
        settings.get("name", source.stem),
        parameters,
        tuple(targets),
        runner,
        settings.get("maxiter", 8),
        settings.get("popsize", 6),
        settings.get("seed", 1),
        settings.get("polish_evaluations", 20),
        None if stop is None else float(stop),
    )


POSE = ("x", "y", "phi")  # the plant outputs a reference trajectory is compared on


def target_scenario(calibration: Calibration, target: Target, values: dict):
    starts = [(*name.split(".", 1), float(value)) for name, value in values.items()]
    return load_scenario(target.scenario).with_overrides(stop_time=calibration.stop_time, start_values=starts)


def reference_trajectory(path: Path) -> dict:
    """``t, x, y, phi`` arrays of a reference: a CSV with those columns, or a log's plant."""
    if path.suffix.lower() == ".mcap":
        from ..cosim.log_reader import read_log, read_log_metadata

        scenario = read_log_metadata(path).get("fuzzyslip.scenario", {})
        plant = json.loads(scenario.get("roles", "{}")).get("plant")
        if plant is None:
            raise FuzzyslipError(f"{path}: the log has no plant-role instance to take x, y, phi from")
        data = read_log(path, [plant], {plant: POSE})  # the pose only, not every signal of the run
        if plant not in data.times or any(f"{plant}.{k}" not in data.signals for k in POSE):
            raise FuzzyslipError(f"{path}: the log holds no x, y, phi of its plant '{plant}'")
        return {"t": data.times[plant], **{k: data.signals[f"{plant}.{k}"] for k in POSE}}
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    missing = [c for c in ("t", "x", "y", "phi") if not rows or c not in rows[0]]
    if missing:
        raise FuzzyslipError(
            f"{path}: a reference trajectory needs the columns t, x, y, phi (missing: {', '.join(missing)})"
        )
    try:
        return {c: np.array([float(r[c]) for r in rows]) for c in ("t", "x", "y", "phi")}
    except ValueError as exc:
        raise FuzzyslipError(f"{path}: a reference trajectory holds numbers only ({exc})") from None


def run_target(calibration: Calibration, target: Target, values: dict) -> tuple[dict, dict]:
    """The run of one target at ``values``: (indices, the plant's t, x, y, phi)."""
    from ..paper.inprocess import run_in_process

    scenario = target_scenario(calibration, target, values)
    if calibration.runner == "in-process":
        result = run_in_process(scenario)
        plant = scenario.role("plant")
        pose = {"t": result.times, **{k: result.signals[f"{plant}.{k}"] for k in ("x", "y", "phi")}}
        return result.indices, pose
    import tempfile

    from ..cosim.log_reader import read_log
    from ..paper.run import run_fmi

    with tempfile.TemporaryDirectory(prefix="fuzzyslip_calibrate_") as tmp:
        result = run_fmi(scenario, Path(tmp) / "run.mcap")
        plant = scenario.role("plant")
        data = read_log(result.log_path, [plant], {plant: POSE})
        pose = {"t": data.times[plant], **{k: data.signals[f"{plant}.{k}"] for k in POSE}}
    return result.indices, pose


def target_error(target: Target, indices: dict, pose: dict) -> float:
    """One target's share of the objective."""
    if target.trajectory is not None:
        # the reference's samples inside the run only: a longer reference (the whole run of
        # another plant, with stop_time cutting ours) is not compared with our last pose
        inside = (target.trajectory["t"] >= pose["t"][0]) & (target.trajectory["t"] <= pose["t"][-1])
        if not inside.any():
            span = f"{pose['t'][0]:g}..{pose['t'][-1]:g} s"
            raise FuzzyslipError(f"{target.reference}: no sample of the reference inside the run's t = {span}")
        reference = {k: values[inside] for k, values in target.trajectory.items()}
        at = {k: np.interp(reference["t"], pose["t"], pose[k]) for k in ("x", "y", "phi")}
        squared = (
            (at["x"] - reference["x"]) ** 2
            + (at["y"] - reference["y"]) ** 2
            + (target.heading_weight * (at["phi"] - reference["phi"])) ** 2
        )
        return float(np.mean(squared))
    total, weight_sum = 0.0, 0.0
    for kind, names in target.indices.items():
        for name, wanted in names.items():
            weight = float(target.weights.get(f"{kind}_{name}", 1.0))
            total += weight * math.log(indices[kind][name] / wanted) ** 2
            weight_sum += weight
    return total / weight_sum


def evaluate(task) -> dict:
    """One objective evaluation (in a worker): every target run at the parameter vector."""
    calibration, x = task
    values = dict(zip(calibration.parameters, map(float, x)))
    row = {"values": values, "indices": [], "status": "ok"}
    try:
        errors = []
        for target in calibration.targets:
            indices, pose = run_target(calibration, target, values)
            row["indices"].append(indices)
            errors.append(target_error(target, indices, pose))
        row["objective"] = float(np.mean(errors))
    except FuzzyslipError as exc:
        row["status"], row["objective"] = str(exc), FAILED_OBJECTIVE
    return row


class _History:
    """Every evaluation, appended to ``history.csv`` and flushed as it comes."""

    def __init__(self, calibration: Calibration, path: Path):
        self.calibration, self.rows = calibration, []
        self.handle = path.open("w", newline="")
        self.writer = csv.writer(self.handle)
        self.writer.writerow(["evaluation", "stage", *calibration.parameters, "objective", "status"])

    def add(self, stage: str, row: dict) -> None:
        self.rows.append((stage, row))
        self.writer.writerow(
            [len(self.rows) - 1, stage, *map(repr, row["values"].values()), repr(row["objective"]), row["status"]]
        )
        self.handle.flush()

    def close(self) -> None:
        self.handle.close()


def run_calibration(
    calibration: Calibration, out: Path, workers: int | None = None, dask: str | None = None, progress=None
) -> dict:
    """Fit the parameters; returns ``{"values", "objective", "indices", "sensitivity", "evaluations"}``
    and writes ``out/`` (docs/calibration.md)."""
    from scipy.optimize import differential_evolution, minimize

    names = list(calibration.parameters)
    for target in calibration.targets:  # the fitted values must have a place: said before the fit
        calibrated_scenario_text(target, dict.fromkeys(names, 0.0), calibration)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bounds = [calibration.parameters[name] for name in names]
    history = _History(calibration, out / "history.csv")
    pool = make_executor(workers, dask)

    def evaluate_all(stage, population):
        rows = [None] * len(population)
        for index, row in pool.map_unordered(evaluate, [(calibration, list(x)) for x in population]):
            if isinstance(row, WorkerLost):  # the evaluation crashed its worker: the worst value, the fit goes on
                row = {
                    "values": dict(zip(names, map(float, population[index]))),
                    "indices": [],
                    "status": row.cause,
                    "objective": FAILED_OBJECTIVE,
                }
            rows[index] = row
        for row in rows:
            history.add(stage, row)
        if progress:
            best = min(r["objective"] for _, r in history.rows)
            progress(f"{stage}: {len(history.rows)} evaluations, best objective {best:.4g}")
        return rows

    def population_map(func, population):  # scipy's workers=: our executor instead of its pool
        return [row["objective"] for row in evaluate_all("global", list(population))]

    try:
        with pool:
            differential_evolution(
                lambda x: 0.0,
                bounds,
                maxiter=calibration.maxiter,
                popsize=calibration.popsize,
                seed=calibration.seed,
                polish=False,
                updating="deferred",
                workers=population_map,
                tol=1e-3,
            )
            best_stage, best = min(history.rows, key=lambda item: item[1]["objective"])
            if calibration.polish_evaluations:

                def polish(x):
                    return evaluate_all("polish", [np.clip(x, *np.transpose(bounds))])[0]["objective"]

                minimize(
                    polish,
                    list(best["values"].values()),
                    method="Nelder-Mead",
                    bounds=bounds,
                    options={"maxfev": calibration.polish_evaluations, "xatol": 1e-3, "fatol": 1e-4},
                )
            best_stage, best = min(history.rows, key=lambda item: item[1]["objective"])
            sensitivity = _sensitivity(calibration, best, lambda xs: evaluate_all("sensitivity", xs))
    finally:
        history.close()
    result = {
        "values": best["values"],
        "objective": best["objective"],
        "indices": best["indices"],
        "sensitivity": sensitivity,
        "evaluations": len(history.rows),
        "status": best["status"],
    }
    _write_outputs(calibration, out, result, history.rows)
    return result


def _sensitivity(calibration: Calibration, best: dict, evaluate_all) -> dict:
    """Parameter -> target index -> "kind_name" -> d ln(index) / d ln(parameter) at the optimum."""
    names = list(calibration.parameters)
    x0 = np.array(list(best["values"].values()))
    points = []
    for i in range(len(names)):
        for sign in (1, -1):
            x = x0.copy()
            x[i] *= 1 + sign * SENSITIVITY_STEP
            points.append(x)
    rows = evaluate_all(points)
    result = {}
    for i, name in enumerate(names):
        up, down = rows[2 * i], rows[2 * i + 1]
        per_target = []
        for t in range(len(calibration.targets)):
            if up["status"] != "ok" or down["status"] != "ok":
                per_target.append({})
                continue
            change = math.log(1 + SENSITIVITY_STEP) - math.log(1 - SENSITIVITY_STEP)
            per_target.append(
                {
                    f"{kind}_{e}": (math.log(up["indices"][t][kind][e]) - math.log(down["indices"][t][kind][e]))
                    / change
                    for kind in KINDS
                    for e in ERROR_NAMES
                }
            )
        result[name] = per_target
    return result


def calibrated_scenario_text(target: Target, values: dict, calibration: Calibration) -> str:
    """The target's scenario file with the fitted start values written into its instances."""
    text = target.scenario.read_text()
    header = (
        f"# Calibrated by `fuzzyslip calibrate {calibration.source.name}`: "
        + ", ".join(f"{name} = {value:.6g}" for name, value in values.items())
        + "\n"
    )
    lines = text.splitlines()
    for name, value in values.items():
        instance, variable = name.split(".", 1)
        table = f"[instances.{instance}]"
        if table not in lines:
            raise FuzzyslipError(f"{target.scenario}: no {table} table to write {name} into")
        position = lines.index(table) + 1
        start_line = next((i for i in range(position, len(lines)) if lines[i].startswith("start = {")), None)
        entry = f"{variable} = {value!r}"
        if start_line is not None and (start_line == position or not lines[position].startswith("[")):
            body = lines[start_line][len("start = {") :].rstrip().rstrip("}").strip()
            lines[start_line] = "start = { " + (f"{body}, " if body else "") + entry + " }"
        else:
            lines.insert(position, "start = { " + entry + " }")
    name_line = next((i for i, line in enumerate(lines) if line.startswith("name = ")), None)
    if name_line is not None:
        lines[name_line] = f'name = "{target.scenario.stem}_calibrated"'
    return header + "\n".join(lines) + "\n"


def _write_outputs(calibration: Calibration, out: Path, result: dict, rows: list) -> None:
    from ..paper.report_figures import new_figure

    objective = [row["objective"] for _, row in rows]
    fig, ax = new_figure(figsize=(7, 4))
    ax.semilogy(objective, ".", color="0.6", label="evaluation")
    ax.semilogy(np.minimum.accumulate(objective), "-", color="C0", label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "objective.png", dpi=110)
    lines = [
        f"# Calibration {calibration.name}",
        "",
        f"`fuzzyslip calibrate {calibration.source}`: {result['evaluations']} evaluations "
        f"(differential evolution, then a Nelder-Mead polish, then the sensitivities); best objective "
        f"{result['objective']:.4g}.",
        "",
        "## Fitted parameters",
        "",
        "| parameter | low | high | fitted |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {name} | {low:g} | {high:g} | {result['values'][name]:.5g} |"
        for name, (low, high) in calibration.parameters.items()
    ]
    for t, target in enumerate(calibration.targets):
        written = out / f"{target.scenario.stem}_calibrated.toml"
        written.write_text(calibrated_scenario_text(target, result["values"], calibration))
        lines += ["", f"## {target.label()}: fitted against target", "", f"Calibrated scenario: `{written.name}`.", ""]
        if target.indices:
            lines += ["| index | target | fitted | ratio |", "|---|---|---|---|"]
            for kind in KINDS:
                for name in ERROR_NAMES:
                    if name in target.indices.get(kind, {}):
                        wanted, got = target.indices[kind][name], result["indices"][t][kind][name]
                        lines.append(f"| {kind.upper()} {name} | {wanted:.4g} | {got:.4g} | {got / wanted:.2f} |")
        lines += [
            "",
            "Sensitivity d ln(index) / d ln(parameter) at the fit:",
            "",
            "| parameter | " + " | ".join(f"{k.upper()} {e}" for k in KINDS for e in ERROR_NAMES) + " |",
            "|---|" + "---|" * 6,
        ]
        for name, per_target in result["sensitivity"].items():
            cells = per_target[t]
            lines.append(
                f"| {name} | "
                + " | ".join(f"{cells[f'{k}_{e}']:.2f}" if cells else "n/a" for k in KINDS for e in ERROR_NAMES)
                + " |"
            )
    lines += ["", "![objective](objective.png)", ""]
    (out / "calibration.md").write_text("\n".join(lines))
