"""The paper's experiment and the product's timings: ``reproduce``, ``bench``."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ..cosim.errors import FuzzyslipError, folder_failure
from ..models.fmu_dirs import DEFAULT_FMU_DIR
from ..paper.shipped import shipped_scenarios
from .common import FMU_DIR_HELP, overrides_text, print_results, progress_line


def cmd_reproduce(args) -> int:
    from ..cosim.parallel import map_in_processes
    from ..models.build import build_fmus, buildable_models
    from ..models.mujoco import MUJOCO_PLANT
    from ..paper.report import update_document, write_report
    from ..paper.reproduce import check_scenarios, reproduce_run, reproduction_tasks

    models = buildable_models(report=print)
    tasks = reproduction_tasks(args.scenarios, args.out, args.native, args.fmu_dir, MUJOCO_PLANT.name in models)
    check_scenarios(tasks)
    if args.out.exists() and not args.out.is_dir():
        raise FuzzyslipError(f"--out {args.out}: is a file; give a folder for the logs and the report")
    try:  # before the build and the runs, each of which would meet it later
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FuzzyslipError(f"--out {args.out}: cannot make the folder ({folder_failure(exc)})") from None
    build_fmus(args.fmu_dir, models, report=print)  # once here, not in every worker
    print(f"running {len(tasks)} FMI runs on {min(len(tasks), os.cpu_count() or 1)} processes ...")
    logs = []
    started = time.monotonic()

    def heartbeat(done, total):
        progress_line(f"reproduce: {done} of {total} runs done ({time.monotonic() - started:.0f} s)")

    for label, info in map_in_processes(reproduce_run, tasks, heartbeat=heartbeat):
        changes = overrides_text(info["overrides"].items())
        print(f"{label}: {info['scenario']}{' with ' + changes if changes else ''} (log {info['log']})")
        print_results(info, print)
        logs.append(Path(info["log"]))
    print("writing the report ..." if args.no_figures else "drawing the figures and writing the report ...")
    report = write_report(
        logs, args.out, title="Reproduction report", progress=progress_line, draw_figures=not args.no_figures
    )
    print(f"logs in {args.out}; wrote {report} and its figures")
    if args.update_docs:
        print(f"updated the generated part of {update_document(report, args.update_docs)} and its figures")
    return 0


def cmd_bench(args) -> int:
    from ..bench import format_benchmark, run_benchmark

    if not (args.long_run == 0 or args.long_run >= 5):  # the figure eight accelerates for 2.5 s
        raise FuzzyslipError(f"--long-run {args.long_run:g}: must be 0 (none) or at least 5 simulated seconds")
    result = run_benchmark(
        args.scenario, args.repeats, not args.no_reference, args.fmu_dir, report=progress_line, long_run=args.long_run
    )
    print(json.dumps(result) if args.json else format_benchmark(result))
    return 0


def add_commands(sub) -> None:
    """The parsers of this family's commands."""
    reproduce = sub.add_parser("reproduce", help="run the paper's cases as FMI co-simulation and write the report")
    reproduce.add_argument("--out", type=Path, default=Path("out") / "reproduction", help="output folder")
    reproduce.add_argument(
        "--scenarios",
        type=Path,
        default=shipped_scenarios(),
        help="folder of the paper scenarios (default: the shipped ones)",
    )
    reproduce.add_argument(
        "--fmu-dir",
        type=Path,
        default=DEFAULT_FMU_DIR,
        help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})",
    )
    reproduce.add_argument("--native", action="store_true", help="run the native C twins of our components")
    reproduce.add_argument(
        "--update-docs",
        type=Path,
        metavar="MARKDOWN",
        help="also put the report's tables and claims into this document's generated part "
        "(docs/reproduction.md) and copy the case figures beside it",
    )
    reproduce.add_argument(
        "--no-figures",
        action="store_true",
        help="write the report's tables, ratios and claims without drawing its figures (a minute less; "
        "with --update-docs the document's figures are left as they are)",
    )
    reproduce.set_defaults(handler=cmd_reproduce)

    bench = sub.add_parser("bench", help="time the paper scenario in-process, as FMI with and without logging")
    bench.add_argument(
        "--scenario",
        type=Path,
        default=Path("paper_case1"),
        help="scenario file or shipped scenario name (default: paper_case1)",
    )
    bench.add_argument("--repeats", type=int, default=3, help="median of this many runs (default 3)")
    bench.add_argument("--no-reference", action="store_true", help="skip the 2-minute Radau accuracy run")
    bench.add_argument(
        "--long-run",
        type=float,
        default=600.0,
        metavar="SECONDS",
        help="simulated seconds of the long run whose peak memory and read-back speed are measured "
        "(the figure eight on the native twins; 0: none; benchmarks/long_runs.py: up to an hour)",
    )
    bench.add_argument(
        "--fmu-dir",
        type=Path,
        default=DEFAULT_FMU_DIR,
        help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})",
    )
    bench.add_argument("--json", action="store_true")
    bench.set_defaults(handler=cmd_bench)
