"""Parameter studies: one scenario run at many points, on local workers or a Dask cluster.

A design (a TOML file, docs/sweeps.md, or the same as a dict) names a scenario, optional
``[run]`` overrides, a mode (``grid``, ``zip``, ``random``), a runner (``fmi``,
``in-process``) and the parameters: ``instance.variable`` start values, ``plant`` (one of our
models or an FMU file), ``scenario`` (other scenario files) and ``events[i].value`` /
``events[i].time``. Every point is a run exactly as ``fuzzyslip run`` with the same
``--set`` (and ``--plant``) makes it; its row (the point, the six quality indices, the
status, the wall time, the log if kept) is appended to ``results.csv`` and flushed as soon as
the run ends, so a killed study loses no finished run and ``--resume`` runs only the others.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import math
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cosim.errors import FuzzyslipError, close_match_hint
from ..cosim.executors import WorkerLost
from ..cosim.executors import executor as make_executor
from ..cosim.scenario_reader import check_keys, read_toml
from ..paper.indices import ERROR_NAMES
from ..paper.scenarios import file_named_in, load_scenario, with_plant

MODES = ("grid", "zip", "random")
RUNNERS = ("fmi", "in-process")
SCALES = ("linear", "log")
INDEX_COLUMNS = tuple(f"{kind}_{name}" for kind in ("rmse", "max") for name in ERROR_NAMES)
_EVENT_KEY = re.compile(r"^events\[(\d+)\]\.(value|time)$")


@dataclass(frozen=True)
class Range:
    """A parameter drawn uniformly (``scale = "log"``: log-uniformly) from [low, high] (random mode)."""

    low: float
    high: float
    scale: str = "linear"

    def draw(self, rng: np.random.Generator) -> float:
        if self.scale == "log":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class Design:
    """A validated study. ``parameters``: name -> list of values or :class:`Range`, in file order."""

    source: Path
    scenario: Path
    parameters: dict
    mode: str = "grid"
    runner: str = "fmi"
    stop_time: float | None = None
    step: float | None = None
    samples: int | None = None
    seed: int | None = None
    name: str = field(default="")

    def points(self) -> list[dict]:
        """Every run's parameter values, in run-id order (run ``i`` is ``points()[i]``)."""
        names = list(self.parameters)
        if self.mode == "grid":
            return [dict(zip(names, values)) for values in itertools.product(*self.parameters.values())]
        if self.mode == "zip":
            return [dict(zip(names, values)) for values in zip(*self.parameters.values())]
        rng = np.random.default_rng(self.seed)
        return [
            {
                name: (spec.draw(rng) if isinstance(spec, Range) else spec[int(rng.integers(len(spec)))])
                for name, spec in self.parameters.items()
            }
            for _ in range(self.samples)
        ]


def load_design(path: Path | str) -> Design:
    """Read and check a design file; one-line :class:`FuzzyslipError` naming the file and key."""
    path = Path(path)
    return design_from_dict(read_toml(path, "design", "designs are TOML text"), path)


def design_from_dict(data: dict, source: Path | str = Path("design.toml")) -> Design:
    """A :class:`Design` from the dict a design file holds (paths relative to ``source``'s folder)."""
    source = Path(source)
    if "sweep" not in data and ("run" in data or "instances" in data):
        raise FuzzyslipError(
            f"{source}: is a scenario, not a design file (a design has a [sweep] table naming "
            f"its scenario; docs/sweeps.md)"
        )
    check_keys(data, ("sweep", "parameters"), "the design", source)
    sweep = data.get("sweep")
    if sweep is None:
        raise FuzzyslipError(f"{source}: the design has no [sweep] table")
    check_keys(sweep, ("scenario", "stop_time", "step", "mode", "samples", "seed", "runner", "name"), "[sweep]", source)

    def get(key, kinds, default=None):
        value = sweep.get(key, default)
        if value is not None and (not isinstance(value, kinds) or isinstance(value, bool)):
            raise FuzzyslipError(f"{source}: [sweep].{key} = {value!r} has the wrong type")
        return value

    scenario = get("scenario", str)
    if scenario is None:
        raise FuzzyslipError(f"{source}: [sweep] is missing the key 'scenario'")
    mode, runner = get("mode", str, "grid"), get("runner", str, "fmi")
    for key, value, allowed in (("mode", mode, MODES), ("runner", runner, RUNNERS)):
        if value not in allowed:
            raise FuzzyslipError(
                f"{source}: [sweep].{key} = {value!r} must be one of {', '.join(allowed)}"
                f"{close_match_hint(value, allowed)}"
            )
    samples, seed = get("samples", int), get("seed", int)
    if mode == "random" and (samples is None or samples < 1):
        raise FuzzyslipError(f"{source}: [sweep].samples (>= 1) is needed in random mode")
    if mode != "random" and (samples is not None or seed is not None):
        raise FuzzyslipError(f"{source}: [sweep].samples and seed apply to random mode only")
    raw = data.get("parameters")
    if not raw:
        raise FuzzyslipError(f"{source}: the design has no [parameters] (nothing to vary)")
    check_keys(raw, tuple(raw), "[parameters]", source)
    parameters = {}
    for name, spec in raw.items():
        where = f'{source}: [parameters]."{name}"'
        if name not in ("plant", "scenario") and not _EVENT_KEY.match(name) and "." not in name:
            raise FuzzyslipError(
                f"{where}: a parameter is 'instance.variable', 'plant', 'scenario' or "
                f"'events[i].value' / 'events[i].time'"
            )
        if isinstance(spec, dict):
            check_keys(spec, ("low", "high", "scale"), f'[parameters]."{name}"', source)
            if mode != "random":
                raise FuzzyslipError(f"{where}: a range {{low, high}} applies to random mode; give a list of values")
            low, high, scale = spec.get("low"), spec.get("high"), spec.get("scale", "linear")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (low, high)) or low >= high:
                raise FuzzyslipError(f"{where}: a range needs numbers low < high, got low = {low!r}, high = {high!r}")
            if scale not in SCALES:
                raise FuzzyslipError(f"{where}: scale = {scale!r} must be one of {', '.join(SCALES)}")
            if scale == "log" and low <= 0:
                raise FuzzyslipError(f"{where}: a log range needs low > 0, got {low}")
            parameters[name] = Range(float(low), float(high), scale)
        elif isinstance(spec, list) and spec:
            if name in ("plant", "scenario"):
                if not all(isinstance(v, str) for v in spec):
                    raise FuzzyslipError(f"{where}: must list model names or file paths")
                spec = [v if not v.endswith((".fmu", ".toml")) else str(file_named_in(source, v)) for v in spec]
            parameters[name] = list(spec)
        else:
            raise FuzzyslipError(
                f"{where}: must be a non-empty list of values" + (" or a range {low, high}" if mode == "random" else "")
            )
    if mode == "zip" and len({len(v) for v in parameters.values()}) > 1:
        lengths = ", ".join(f"{name}: {len(v)}" for name, v in parameters.items())
        raise FuzzyslipError(f"{source}: zip mode needs lists of one length ({lengths})")
    stop_time, step = get("stop_time", (int, float)), get("step", (int, float))
    design = Design(
        source,
        file_named_in(source, scenario),
        parameters,
        mode,
        runner,
        None if stop_time is None else float(stop_time),
        None if step is None else float(step),
        samples,
        seed,
        get("name", str, source.stem),
    )
    # every scenario must load: a mistake shows before the first run, not in every row
    for where, path in [
        ("[sweep].scenario", design.scenario),
        *(("[parameters].scenario", path) for path in parameters.get("scenario", ())),
    ]:
        try:
            load_scenario(path)
        except FuzzyslipError as exc:
            raise FuzzyslipError(f"{source}: {where}: {exc}") from None
    return design


def point_scenario(design: Design, point: dict):
    """The scenario of one point, made as ``fuzzyslip run`` makes it from the same options."""
    scenario = load_scenario(point.get("scenario", design.scenario))
    if "plant" in point:
        scenario = with_plant(scenario, point["plant"], where=f"{design.source}: [parameters].plant")
    events = list(scenario.events)
    starts = []
    for name, value in point.items():
        event = _EVENT_KEY.match(name)
        if event:
            index, key = int(event.group(1)), event.group(2)
            if index >= len(events):
                raise FuzzyslipError(
                    f'{design.source}: [parameters]."{name}": {scenario.source} has {len(events)} events'
                )
            events[index] = dataclasses.replace(events[index], **{key: float(value)})
        elif name not in ("plant", "scenario"):
            instance, variable = name.split(".", 1)
            starts.append((instance, variable, value))
    scenario = dataclasses.replace(scenario, events=tuple(sorted(events, key=lambda e: e.time)))
    return scenario.with_overrides(stop_time=design.stop_time, step=design.step, start_values=starts)


def prepared_point(design: Design, point: dict):
    """``(scenario, None)`` for a valid point, ``(None, its one-line error)`` otherwise
    (made in the client, so the workers need none of the design's scenario files)."""
    try:
        return point_scenario(design, point), None
    except FuzzyslipError as exc:
        return None, str(exc)


def fmu_files(scenarios) -> list[Path]:
    """The FMU files (not our models) the instances of ``scenarios`` run, each once."""
    files = {
        Path(spec.fmu)
        for scenario in scenarios
        if scenario is not None
        for spec in scenario.instances.values()
        if spec.fmu is not None
    }
    return sorted(files)


def run_point(task) -> dict:
    """One run (in a worker): the row of ``results.csv`` for it, never an exception."""
    design, run, point, (scenario, error), staged, fmu_dir, log_dir = task
    from ..cosim.executors import local_copies
    from ..paper.inprocess import run_in_process
    from ..paper.run import run_fmi

    start = time.perf_counter()
    row = {"run": run, **{name: point[name] for name in design.parameters}}
    log = None
    try:
        if error is not None:
            raise FuzzyslipError(error)
        copies = local_copies(staged)
        scenario = dataclasses.replace(
            scenario,
            instances={
                name: spec if spec.fmu is None else dataclasses.replace(spec, fmu=copies[str(spec.fmu)])
                for name, spec in scenario.instances.items()
            },
        )
        if design.runner == "in-process":
            indices = run_in_process(scenario).indices
        else:
            folder = Path(log_dir) if log_dir else Path(tempfile.mkdtemp(prefix="fuzzyslip_sweep_"))
            try:
                result = run_fmi(scenario, folder / f"run{run:05d}.mcap", Path(fmu_dir))
            finally:
                if not log_dir:
                    shutil.rmtree(folder, ignore_errors=True)
            indices, log = result.indices, (str(result.log_path) if log_dir else None)
        if indices is None:
            raise FuzzyslipError(f"{scenario.source}: no plant and trajectory roles, so no quality indices")
        row.update({f"{kind}_{name}": indices[kind][name] for kind in ("rmse", "max") for name in ERROR_NAMES})
        row["status"] = "ok"
    except FuzzyslipError as exc:
        row["status"] = str(exc)
    except Exception as exc:  # recorded in its row, the study goes on; the sweep then exits 1
        row["status"] = f"{type(exc).__name__}: {exc}".replace("\n", " ")
    row["wall_s"] = time.perf_counter() - start
    row["log"] = log
    return row


def columns(design: Design) -> list[str]:
    return ["run", *design.parameters, *INDEX_COLUMNS, "status", "wall_s", "log"]


def _cell(value) -> str:
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def finished_runs(results: Path, header: list[str]) -> dict:
    """Run id -> row of a previous, possibly killed, sweep; the file is rewritten without a
    torn last line so that appending goes on cleanly."""
    with results.open(newline="") as handle:
        rows = list(csv.reader(handle))
    if not rows or rows[0] != header:
        raise FuzzyslipError(f"{results}: its columns are not this design's ({', '.join(header)}): not a sweep of it")
    complete = [row for row in rows[1:] if len(row) == len(header)]
    partial = results.with_suffix(".csv.partial")
    with partial.open("w", newline="") as handle:
        csv.writer(handle).writerows([header, *complete])
    partial.replace(results)
    return {int(row[0]): dict(zip(header, row)) for row in complete}


def run_sweep(
    design: Design,
    out: Path,
    workers: int | None = None,
    dask: str | None = None,
    resume: bool = False,
    keep_logs: bool = False,
    fmu_dir: Path | None = None,
    progress=None,
) -> list[dict]:
    """Run every point of ``design`` not yet in ``out/results.csv``; returns the rows of this call.

    ``workers`` / ``dask``: the executor (:func:`fuzzyslip.cosim.executors.executor`).
    ``progress(done, total, failed)`` after every row (``failed``: the rows of this call whose
    status is not ok).
    """
    from ..models.build import build_fmus
    from ..models.fmu_dirs import DEFAULT_FMU_DIR

    out = Path(out)
    results = out / "results.csv"
    header = columns(design)
    points = design.points()
    done = {}
    if results.exists():
        if not resume:
            raise FuzzyslipError(f"{results}: exists; --resume to run the points it lacks, or another --out")
        done = finished_runs(results, header)
    elif resume:
        raise FuzzyslipError(f"--resume: {results} does not exist (nothing to resume)")
    chosen = make_executor(workers, dask)
    fmu_dir = Path(fmu_dir or DEFAULT_FMU_DIR)
    if design.runner == "fmi":
        build_fmus(fmu_dir)  # once here: the workers find them up to date (by the sources' digest)
    log_dir = out / "logs" if keep_logs else None
    if log_dir:
        log_dir.mkdir(parents=True, exist_ok=True)
    todo = [run for run in range(len(points)) if run not in done]
    prepared = {run: prepared_point(design, points[run]) for run in todo}
    out.mkdir(parents=True, exist_ok=True)
    new_file = not results.exists()
    rows = []
    with results.open("a", newline="") as handle:
        writer = csv.writer(handle)
        if new_file:
            writer.writerow(header)
            handle.flush()
        if not todo:
            return rows
        with chosen:  # open for the whole study: the staged files live in its workers
            staged = chosen.stage(fmu_files(scenario for scenario, _ in prepared.values()))
            tasks = [
                (design, run, points[run], prepared[run], staged, str(fmu_dir), str(log_dir) if log_dir else None)
                for run in todo
            ]
            for index, row in chosen.map_unordered(run_point, tasks):
                if isinstance(row, WorkerLost):  # the point crashed its worker: a failed row, the study goes on
                    _, run, point, *_ = tasks[index]
                    row = {"run": run, **{name: point[name] for name in design.parameters}, "status": row.cause}
                writer.writerow([_cell(row.get(column)) for column in header])
                handle.flush()
                os.fsync(handle.fileno())
                rows.append(row)
                if progress:
                    failed = sum(1 for r in rows if r.get("status") != "ok")
                    progress(len(done) + len(rows), len(points), failed)
    return rows


def read_results(results: Path) -> list[dict]:
    with Path(results).open(newline="") as handle:
        return list(csv.DictReader(handle))


def _number(text: str):
    try:
        return float(text)
    except ValueError:
        return None


def write_summary(design: Design, out: Path) -> Path:
    """``summary.md`` and figures from ``out/results.csv``: a line plot per varied parameter
    (1-D studies) or a heat map of each index (2-D grids)."""
    from ..paper.report_figures import new_figure

    out = Path(out)
    rows = sorted(read_results(out / "results.csv"), key=lambda r: int(r["run"]))
    ok = [r for r in rows if r["status"] == "ok"]
    varied = [name for name in design.parameters if len({r[name] for r in rows}) > 1]
    lines = [
        f"# Sweep {design.name}",
        "",
        f"Design `{design.source}`: scenario `{design.scenario}`, {design.mode}, runner {design.runner}; "
        f"{len(rows)} runs, {len(ok)} ok, {len(rows) - len(ok)} failed (`results.csv`).",
        "",
    ]
    figures = []
    if len(varied) == 1 and ok:
        name = varied[0]
        values = [r[name] for r in ok]
        numeric = all(_number(v) is not None for v in values)
        x = [_number(v) for v in values] if numeric else list(range(len(values)))
        order = np.argsort(x)
        fig, axes = new_figure(1, 2, figsize=(10, 4))
        for ax, kind in zip(axes, ("rmse", "max")):
            for error in ERROR_NAMES:
                ax.plot(np.asarray(x)[order], [float(ok[i][f"{kind}_{error}"]) for i in order], "o-", label=error)
            ax.set_xlabel(name)
            ax.set_ylabel(f"{kind.upper()} [m, rad]")
            ax.legend()
            if not numeric:
                ax.set_xticks(x, values, rotation=30)
        fig.tight_layout()
        figures.append(f"sweep_{_safe(name)}.png")
        fig.savefig(out / figures[-1], dpi=110)
    elif len(varied) == 2 and design.mode == "grid" and ok:
        a, b = varied
        xs, ys = list(dict.fromkeys(r[a] for r in rows)), list(dict.fromkeys(r[b] for r in rows))
        fig, axes = new_figure(2, 3, figsize=(13, 7))
        for ax, column in zip(axes.flat, INDEX_COLUMNS):
            grid = np.full((len(ys), len(xs)), np.nan)
            for r in ok:
                grid[ys.index(r[b]), xs.index(r[a])] = float(r[column])
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), xs, rotation=30)
            ax.set_yticks(range(len(ys)), ys)
            ax.set_xlabel(a)
            ax.set_ylabel(b)
            ax.set_title(column)
            fig.colorbar(image, ax=ax)
        fig.tight_layout()
        figures.append("sweep_heatmaps.png")
        fig.savefig(out / figures[-1], dpi=110)
    lines += [
        "| run | " + " | ".join(design.parameters) + " | " + " | ".join(INDEX_COLUMNS) + " | status |",
        "|" + "---|" * (len(design.parameters) + len(INDEX_COLUMNS) + 2),
    ]
    for r in rows:
        indices = " | ".join(f"{float(r[c]):.4g}" if r[c] else "" for c in INDEX_COLUMNS)
        lines.append(
            f"| {r['run']} | " + " | ".join(r[name] for name in design.parameters) + f" | {indices} | {r['status']} |"
        )
    lines += [""] + [f"![{figure}]({figure})" for figure in figures]
    summary = out / "summary.md"
    summary.write_text("\n".join(lines) + "\n")
    return summary


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name)
