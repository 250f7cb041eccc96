"""Runs of hours: time and peak memory of a run, its ``metrics``, ``export-csv`` and a two-column
DataFrame against the simulated time, 10 s to an hour, and the per-step cost of every stepping
mode at two lengths (docs/performance.md, "Scale").

    python benchmarks/long_runs.py [--points 10,60,360,3600] [--modes] [--out benchmarks/out]

Each measurement is a process of its own; its peak resident memory is the operating system's
(``os.wait4``). Writes ``long_runs.json`` and ``scale.png`` into ``--out`` and prints a table and
the targets of the issue that asked for it, met or not.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from fuzzyslip.bench import measure_long_run, measured
from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.fmu_dirs import DEFAULT_FMU_DIR

# one stepping mode, run as its own process: (name, scenario edits in Python, arguments of run_fmi)
MODE_CODE = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    import fuzzyslip
    from fuzzyslip.paper.run import run_fmi
    mode, stop, log, fmu_dir = sys.argv[1], float(sys.argv[2]), Path(sys.argv[3]), Path(sys.argv[4])
    native = mode != "python-fmus"
    scenario = fuzzyslip.Scenario.load("figure_eight_case1").with_stop_time(stop).with_start(
        "trajectory.brake_start", stop - 1.0)
    if native:
        scenario = scenario.with_native()
    engine = scenario  # the public Scenario is the engine's, with conveniences
    options = {}
    if mode == "python-loop":
        options["compiled"] = False
    elif mode == "model-exchange":
        engine = engine.with_interface("plant", "me")
    elif mode == "live-view":
        options["live"] = 0
    elif mode == "multi-rate":
        import dataclasses
        spec = dataclasses.replace(engine.instances["trajectory"], step=0.002)
        engine = dataclasses.replace(engine, instances={**engine.instances, "trajectory": spec})
    elif mode == "decimation":
        engine = engine.with_logging(decimation=10)
    start = time.perf_counter()
    outcome = run_fmi(engine, log, fmu_dir, **options)
    print(time.perf_counter() - start, outcome.wall_time)
    """
)
MODES = ("compiled", "python-loop", "model-exchange", "live-view", "multi-rate", "decimation", "python-fmus")
# the two lengths each mode runs [simulated s]; Model Exchange (CVODE restarted every step) and the
# Python FMUs are slower: shorter runs
MODE_LENGTHS = {"model-exchange": (20.0, 100.0), "python-fmus": (30.0, 150.0)}
DEFAULT_LENGTHS = (60.0, 300.0)


def run_points(points, folder: Path, fmu_dir: Path) -> list[dict]:
    rows = []
    for stop in points:
        print(f"the figure eight for {stop:g} simulated s ...", file=sys.stderr, flush=True)
        rows.append(measure_long_run(folder, stop, fmu_dir))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


def run_modes(folder: Path, fmu_dir: Path) -> list[dict]:
    rows = []
    for mode in MODES:
        short, long = MODE_LENGTHS.get(mode, DEFAULT_LENGTHS)
        times = {}
        for stop in (short, long):
            print(f"mode {mode}: {stop:g} simulated s ...", file=sys.stderr, flush=True)
            log = folder / f"mode_{mode}_{stop:g}.mcap"
            result = measured([sys.executable, "-c", MODE_CODE, mode, str(stop), str(log), str(fmu_dir)])
            wall, stepping = map(float, result["stdout"].split())
            times[stop] = (stepping, result["peak_rss_mb"])
            log.unlink(missing_ok=True)
        (t1, m1), (t2, m2) = times[short], times[long]
        rows.append(
            {
                "mode": mode,
                "lengths_s": [short, long],
                "stepping_s": [t1, t2],
                "peak_rss_mb": [m1, m2],
                "per_step_ratio": (t2 / long) / (t1 / short),
                "memory_ratio": m2 / m1,
            }
        )
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


def dask_hour(folder: Path, fmu_dir: Path) -> dict:
    """A sweep point of a simulated hour (the figure eight on the native twins) on a Dask
    LocalCluster whose one worker may use 1 GB: Dask's nanny ends a worker past 95 % of that."""
    from distributed import LocalCluster

    from fuzzyslip.studies.sweep import design_from_dict, run_sweep

    text = (Path("scenarios") / "figure_eight_case1.toml").read_text()
    for model in ("ReferenceTrajectory", "KinematicController", "AdaptiveFuzzyController", "RobotPlant"):
        text = text.replace(f'model = "{model}"', f'model = "Native{model.replace("Robot", "")}"')
    scenario = folder / "figure_eight_native.toml"
    scenario.write_text(text)
    design = design_from_dict(
        {
            "sweep": {"name": "hour", "scenario": str(scenario), "stop_time": 3600.0, "mode": "grid"},
            "parameters": {"trajectory.brake_start": [3599.0]},
        },
        folder / "hour.toml",
    )
    with LocalCluster(n_workers=1, threads_per_worker=1, memory_limit="1GB", processes=True) as cluster:
        start = time.perf_counter()
        rows = run_sweep(design, folder / "hour_sweep", dask=cluster.scheduler_address, fmu_dir=fmu_dir)
        wall = time.perf_counter() - start
    return {"status": rows[0]["status"], "wall_s": wall, "rmse_e_x": rows[0].get("rmse_e_x")}


def checks(rows: list[dict]) -> list[tuple[str, str, bool]]:
    """(target, measured, met) for the hour and the 6-minute points, where both were run."""
    by = {row["simulated_s"]: row for row in rows}
    hour, six = by.get(3600.0), by.get(360.0)
    found = []
    if hour:
        found += [
            ("hour: run peak <= 400 MB", f"{hour['run_peak_rss_mb']:.0f} MB", hour["run_peak_rss_mb"] <= 400),
            (
                "hour: metrics peak <= 300 MB",
                f"{hour['metrics_peak_rss_mb']:.0f} MB",
                hour["metrics_peak_rss_mb"] <= 300,
            ),
            (
                "hour: metrics time <= 0.5 x the run's stepping",
                f"{hour['metrics_wall_s']:.1f} s vs {hour['run_stepping_s']:.1f} s "
                f"({hour['metrics_wall_s'] / hour['run_stepping_s']:.2f} x)",
                hour["metrics_wall_s"] <= 0.5 * hour["run_stepping_s"],
            ),
            ("hour: export-csv peak <= 300 MB", f"{hour['csv_peak_rss_mb']:.0f} MB", hour["csv_peak_rss_mb"] <= 300),
            (
                "hour: to_pandas of plant.x, plant.y <= 500 MB",
                f"{hour['frame_peak_rss_mb']:.0f} MB",
                hour["frame_peak_rss_mb"] <= 500,
            ),
        ]
    if hour and six:
        time_ratio = hour["run_stepping_s"] / six["run_stepping_s"]
        size_ratio = hour["log_mb"] / six["log_mb"]
        memory_ratio = hour["run_peak_rss_mb"] / six["run_peak_rss_mb"]
        found += [
            ("stepping time hour / 6 min in 10 +- 1.5", f"{time_ratio:.2f}", 8.5 <= time_ratio <= 11.5),
            ("log size hour / 6 min in 10 +- 1.5", f"{size_ratio:.2f}", 8.5 <= size_ratio <= 11.5),
            ("run peak memory hour / 6 min <= 1.2", f"{memory_ratio:.2f}", memory_ratio <= 1.2),
        ]
    return found


def plot(rows: list[dict], path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4))
    memory, times = fig.subplots(1, 2)
    t = [row["simulated_s"] for row in rows]
    # each measurement's two columns: (its peak memory, its time), the run's time its stepping
    measured = (
        ("run", "run_peak_rss_mb", "run_stepping_s"),
        ("metrics", "metrics_peak_rss_mb", "metrics_wall_s"),
        ("export-csv", "csv_peak_rss_mb", "csv_wall_s"),
        ("to_pandas (2 columns)", "frame_peak_rss_mb", "frame_wall_s"),
    )
    for label, peak, wall in measured:
        memory.plot(t, [row[peak] for row in rows], "o-", label=label)
        times.plot(t, [row[wall] for row in rows], "o-", label="run: stepping" if label == "run" else label)
    memory.set(xscale="log", xlabel="simulated time [s]", ylabel="peak resident memory [MB]", title="memory")
    times.set(xscale="log", yscale="log", xlabel="simulated time [s]", ylabel="wall time [s]", title="time")
    for a in (memory, times):
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("the figure eight on the native twins, default full log")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--points", default="10,60,360,3600", help="simulated seconds, comma-separated")
    parser.add_argument("--modes", action="store_true", help="also every stepping mode at two lengths")
    parser.add_argument("--dask-hour", action="store_true", help="also a sweep point of an hour on a 1 GB Dask worker")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/out"))
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    build_fmus(args.fmu_dir)  # every model (the twins too), before anything is timed
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_long_", dir=args.out) as tmp:
        rows = run_points([float(p) for p in args.points.split(",") if p], Path(tmp), args.fmu_dir)
        modes = run_modes(Path(tmp), args.fmu_dir) if args.modes else []
        dask = dask_hour(Path(tmp), args.fmu_dir) if args.dask_hour else None
    (args.out / "long_runs.json").write_text(json.dumps({"points": rows, "modes": modes, "dask": dask}, indent=1))
    if rows:
        plot(rows, args.out / "scale.png")
    print(
        "| simulated | steps | log | run: stepping, peak | metrics: time, peak | export-csv: time, peak | "
        "to_pandas 2 cols: time, peak |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['simulated_s']:g} s | {r['steps']} | {r['log_mb']:.1f} MB | {r['run_stepping_s']:.1f} s, "
            f"{r['run_peak_rss_mb']:.0f} MB | {r['metrics_wall_s']:.1f} s, {r['metrics_peak_rss_mb']:.0f} MB | "
            f"{r['csv_wall_s']:.1f} s, {r['csv_peak_rss_mb']:.0f} MB | {r['frame_wall_s']:.1f} s, "
            f"{r['frame_peak_rss_mb']:.0f} MB |"
        )
    if modes:
        print("\n| mode | lengths | stepping | per-step cost long / short | peak memory long / short |")
        print("|---|---|---|---|---|")
        for m in modes:
            print(
                f"| {m['mode']} | {m['lengths_s'][0]:g} s, {m['lengths_s'][1]:g} s | {m['stepping_s'][0]:.2f} s, "
                f"{m['stepping_s'][1]:.2f} s | {m['per_step_ratio']:.2f} | {m['memory_ratio']:.2f} |"
            )
    if dask is not None:
        print(f"\nan hour's sweep point on a 1 GB Dask worker: {dask['status']} in {dask['wall_s']:.0f} s")
    print()
    for target, value, met in checks(rows):
        print(f"- {target}: {value}: {'met' if met else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
