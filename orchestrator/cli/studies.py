"""Studies of many runs: ``sweep``, ``calibrate``, ``robustness``, ``compare-plants``."""

from __future__ import annotations

from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..models.fmu_dirs import DEFAULT_FMU_DIR
from ..paper.shipped import shipped_scenarios
from .common import FMU_DIR_HELP, ProgressBar, add_study_options, progress_line


def cmd_sweep(args) -> int:
    from ..studies.sweep import load_design, read_results, run_sweep, write_summary

    design = load_design(args.design)
    out = args.out if args.out is not None else Path("out") / design.name
    total = len(design.points())
    print(
        f"sweep {design.name} ({design.source}): {total} runs of {design.scenario}, {design.mode}, "
        f"runner {design.runner}; results in {out / 'results.csv'}"
    )
    rows = run_sweep(
        design,
        out,
        args.workers,
        args.dask,
        args.resume,
        args.keep_logs,
        args.fmu_dir,
        progress=ProgressBar(design.name, unit="runs"),
    )
    summary = write_summary(design, out)
    every = read_results(out / "results.csv")
    failed = [row for row in every if row["status"] != "ok"]
    print(
        f"{len(rows)} runs now, {len(every)} of {total} in {out / 'results.csv'}; {len(failed)} failed; "
        f"summary: {summary}"
    )
    for row in failed[:5]:
        print(f"  run {row['run']}: {row['status']}")
    return 1 if failed else 0


def cmd_calibrate(args) -> int:
    from ..studies.calibrate import load_calibration, run_calibration

    calibration = load_calibration(args.config)
    out = args.out if args.out is not None else Path("out") / f"calibrate_{calibration.name}"
    if (out / "history.csv").exists() and not args.overwrite:
        raise FuzzyslipError(
            f"{out / 'history.csv'}: exists (an earlier calibration); --overwrite to replace it, or another --out"
        )
    print(
        f"calibration {calibration.name} ({calibration.source}): {', '.join(calibration.parameters)} against "
        f"{len(calibration.targets)} targets; results in {out}"
    )
    result = run_calibration(calibration, out, args.workers, args.dask, progress=progress_line)
    print(
        f"best objective {result['objective']:.4g} after {result['evaluations']} evaluations: "
        + ", ".join(f"{name} = {value:.5g}" for name, value in result["values"].items())
    )
    print(
        f"wrote {out / 'calibration.md'}, {out / 'history.csv'}, {out / 'objective.png'} and the calibrated scenarios"
    )
    return 0 if result["status"] == "ok" else 1


def cmd_robustness(args) -> int:
    from ..studies.robustness import box_table, parameter_box

    if not args.box:  # the sweep of the shipped design
        if args.stop_time is not None or args.scenarios is not None:
            raise FuzzyslipError(
                "--stop-time and --scenarios apply to --box (the robustness sweep is the shipped "
                "design scenarios/robustness.toml; run your own copy with fuzzyslip sweep)"
            )
        args.design = shipped_scenarios() / "robustness.toml"
        return cmd_sweep(args)
    if args.dask is not None or args.resume or args.keep_logs:
        raise FuzzyslipError("--dask, --resume and --keep-logs apply to the robustness sweep, not to --box")
    scenarios = args.scenarios if args.scenarios is not None else shipped_scenarios()
    table = box_table(parameter_box(scenarios, args.stop_time, args.workers, report=print))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table + "\n")
        print(f"wrote {args.out}")
    return 0


def cmd_compare_plants(args) -> int:
    from ..studies.compare import compare_plants

    out = args.out or Path("out") / f"compare_{Path(args.scenario).stem}"
    summary, _ = compare_plants(args.scenario, args.plants, out, args.fmu_dir, args.stop_time, args.workers)
    print(f"wrote {summary}, {out / 'compare_plants.png'} and one log per plant in {out}")
    return 0


def add_commands(sub) -> None:
    """The parsers of this family's commands."""
    sweep = sub.add_parser(
        "sweep", help="run a parameter study: a scenario at many points, in parallel (docs/sweeps.md)"
    )
    sweep.add_argument("design", type=Path, help="design file (TOML, docs/sweeps.md)")
    sweep.add_argument("--out", type=Path, help="results folder (default: out/<design name>)")
    add_study_options(sweep)
    sweep.set_defaults(handler=cmd_sweep)

    calibrate = sub.add_parser(
        "calibrate",
        help="fit bounded instance parameters to quality indices or a reference trajectory (docs/calibration.md)",
    )
    calibrate.add_argument("config", type=Path, help="calibration file (TOML, docs/calibration.md)")
    calibrate.add_argument("--out", type=Path, help="results folder (default: out/calibrate_<name>)")
    calibrate.add_argument("--overwrite", action="store_true", help="replace an earlier calibration in --out")
    calibrate.add_argument("--workers", type=int, help="local worker processes (default: the number of cores)")
    calibrate.add_argument(
        "--dask",
        metavar="ADDRESS|local[:N]",
        help="evaluate on a Dask distributed scheduler or a LocalCluster of N workers",
    )
    calibrate.set_defaults(handler=cmd_calibrate)

    robust = sub.add_parser(
        "robustness",
        help="both paper cases under other adhesion and disturbances: the sweep "
        "of the shipped design robustness.toml (docs/sweeps.md)",
    )
    robust.add_argument(
        "--scenarios", type=Path, help="with --box: folder of the paper scenarios (default: the shipped ones)"
    )
    robust.add_argument(
        "--out",
        type=Path,
        help="the sweep's results folder (default: out/robustness); with "
        "--box: also write the markdown table to this file",
    )
    robust.add_argument(
        "--box",
        action="store_true",
        help="both cases at the corners and centre of the plant-parameter box (docs/model.md)",
    )
    robust.add_argument("--stop-time", type=float, help="with --box: shorten the runs [s]")
    add_study_options(robust)
    robust.set_defaults(handler=cmd_robustness)

    compare = sub.add_parser(
        "compare-plants",
        help="run one scenario with several plants; one table, one overlay figure, a summary (docs/plants.md)",
    )
    compare.add_argument("scenario", type=Path, help="scenario file or shipped scenario name")
    compare.add_argument(
        "plants",
        nargs="+",
        metavar="PLANT",
        help="one of our plant models, FILE.fmu, or FILE.fmu,OURS=THEIRS[:UNIT],... with a plant map",
    )
    compare.add_argument("--out", type=Path, help="output folder (default: out/compare_<scenario>)")
    compare.add_argument("--stop-time", type=float, help="override [run].stop_time [s]")
    compare.add_argument("--workers", type=int, help="processes (default: the number of cores)")
    compare.add_argument(
        "--fmu-dir",
        type=Path,
        default=DEFAULT_FMU_DIR,
        help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})",
    )
    compare.set_defaults(handler=cmd_compare_plants)
