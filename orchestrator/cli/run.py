"""``run`` (a scenario file or an SSP archive) and ``export-ssp``."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.log_options import COMPRESSIONS as LOG_COMPRESSIONS
from ..cosim.log_options import LIVE_PORT, TIME_BASES
from ..cosim.log_options import PRECISIONS as LOG_PRECISIONS
from ..models.fmu_dirs import DEFAULT_FMU_DIR, FMI_VERSIONS
from .common import (
    FMU_DIR_HELP,
    ProgressBar,
    choose_log_path,
    log_summary_line,
    output_for,
    parse_assignment,
    print_header,
    print_summary,
    progress_line,
)

# how long --live-wait waits for a client by default [s]
LIVE_WAIT_S = 60.0


def _live_and_pacing(args) -> dict:
    """The live-view and pacing options of an FMI run (a scenario file or an SSP archive)."""
    if args.realtime is not None and not (math.isfinite(args.realtime) and args.realtime > 0.0):
        raise FuzzyslipError(f"--realtime {args.realtime:g}: the factor must be a number > 0 (1: real time)")
    if args.live_wait is not None and not (math.isfinite(args.live_wait) and args.live_wait >= 0.0):
        raise FuzzyslipError(f"--live-wait {args.live_wait:g}: the timeout must be a number of seconds >= 0")
    live = args.live if args.live is not None or args.live_wait is None else LIVE_PORT  # --live-wait implies --live
    return {
        "live": live,
        "live_wait": args.live_wait,
        "realtime": args.realtime,
        "on_live": lambda url: progress_line(
            f"live view: {url} (Foxglove: Open connection, Foxglove WebSocket)"
            + (f"; waiting up to {args.live_wait:g} s for a client" if args.live_wait is not None else "")
        ),
    }


def _run_fmi_and_print(args, scenario, mode: str, say, **options) -> int:
    """``run`` of a scenario file or an SSP archive as FMI: header, log path, run, summary."""
    from ..paper.run import run_fmi
    from ..paper.summary import summary_of_run

    options.update(_live_and_pacing(args))
    if args.log_precision is not None:
        scenario = scenario.with_logging(precision=args.log_precision)
    if args.log_compression is not None:
        scenario = scenario.with_logging(compression=args.log_compression)
    print_header(scenario, mode, say)
    log = choose_log_path(args.log, scenario.name, args.overwrite, say)
    args.log_in_progress = log
    result = run_fmi(
        scenario,
        log,
        args.fmu_dir,
        progress=ProgressBar(scenario.name),
        report=say,
        argv=sys.argv,
        log_time=args.log_time,
        **options,
    )
    info = summary_of_run(scenario, None, result.log_path, result.indices, result.fmus)
    if result.realtime is not None:
        info["realtime"] = result.realtime
    if result.algebraic_loops:
        info["algebraic_loops"] = list(result.algebraic_loops)
    handled = (
        f"solved at every point to {scenario.loop_tolerance:g}"
        if scenario.loops == "solve"
        else 'broken by a delay ([run] loops = "delay")'
    )
    for loop in result.algebraic_loops:
        say(f"{loop}: {handled}")
    print_summary(
        args,
        info,
        say,
        result.notes,
        log_summary_line(result),
    )
    return 0


def cmd_run(args) -> int:
    from ..cosim.scenario import MapEntry
    from ..models.native import TWIN_OF
    from ..paper.inprocess import run_in_process
    from ..paper.scenarios import load_scenario, with_plant
    from ..paper.summary import summary_of_run

    if Path(args.scenario).suffix == ".ssp":
        return _run_ssp(args)
    scenario = load_scenario(args.scenario)
    if args.plant_map and not args.plant:
        raise FuzzyslipError("--plant-map needs --plant FMU (the plant whose variables it maps)")
    if args.plant:
        plant_map = [MapEntry.from_option(m, "--plant-map") for m in args.plant_map]
        scenario = with_plant(scenario, args.plant, plant_map=plant_map)
    if args.native:
        if args.in_process:
            raise FuzzyslipError("--native and --in-process exclude each other (the native twins are FMUs)")
        scenario = scenario.with_models(TWIN_OF)
    paced_or_live = (args.live, args.live_wait, args.realtime, args.log, args.log_precision, args.log_compression)
    if args.in_process and any(option is not None for option in paced_or_live):
        raise FuzzyslipError(
            "--in-process writes no log, serves no live view and is not paced (--log, --log-precision, "
            "--log-compression, --live, --live-wait, --realtime need an FMI run)"
        )
    if args.in_process and args.fmi_version != 2:
        raise FuzzyslipError("--fmi-version and --in-process exclude each other (an in-process run loads no FMUs)")
    scenario = scenario.with_overrides(
        stop_time=args.stop_time, step=args.step, start_values=[parse_assignment(a) for a in args.set]
    )
    say = output_for(args)
    if args.in_process:
        print_header(scenario, "in-process", say)
        print_summary(args, summary_of_run(scenario, "in-process", None, run_in_process(scenario).indices), say)
        return 0
    mode = "fmi" if args.fmi_version == 2 else f"fmi{args.fmi_version}"
    return _run_fmi_and_print(args, scenario, mode, say, fmi_version=args.fmi_version)


def _run_ssp(args) -> int:
    import shutil
    import tempfile

    from ..cosim.ssp import scenario_from_ssp
    from ..paper.scenarios import CATALOGUE

    if args.in_process or args.plant or args.plant_map or args.native or args.fmi_version != 2:
        raise FuzzyslipError(
            f"{args.scenario}: --in-process, --plant, --plant-map, --native and --fmi-version apply to "
            f"scenario files, not SSP archives (which carry their FMUs)"
        )
    folder = Path(tempfile.mkdtemp(prefix="fuzzyslip_ssp_"))
    try:
        scenario = scenario_from_ssp(
            args.scenario, folder, step=args.step, stop_time=args.stop_time, catalogue=CATALOGUE
        )
        scenario = scenario.with_overrides(start_values=[parse_assignment(a) for a in args.set])
        return _run_fmi_and_print(args, scenario, "fmi-ssp", output_for(args))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def cmd_export_ssp(args) -> int:
    from ..cosim.ssp import export_ssp
    from ..models.native import TWIN_OF
    from ..paper.run import fmu_paths
    from ..paper.scenarios import load_scenario

    scenario = load_scenario(args.scenario)
    if args.native:
        scenario = scenario.with_models(TWIN_OF)
    if args.out.is_dir():
        raise FuzzyslipError(
            f"{args.out}: is a folder; give the archive's path (e.g. {args.out / (scenario.name + '.ssp')})"
        )
    if not args.out.parent.exists():
        print(f"note: creating the folder {args.out.parent}")
    elif args.out.exists():
        print(f"note: replacing {args.out}")
    out = export_ssp(scenario, args.out, fmu_paths(scenario, args.fmu_dir, report=print))
    dropped = " (its events are kept in a fuzzyslip annotation; SSP 1.0 has no events)" if scenario.events else ""
    print(f"wrote {out}{dropped}")
    return 0


def add_commands(sub) -> None:
    """The parsers of this family's commands."""
    run = sub.add_parser("run", help="run a scenario and print the quality indices")
    run.add_argument("scenario", help="scenario TOML file, or an SSP archive (.ssp)")
    run.add_argument(
        "--in-process", action="store_true", help="run the math core directly (the oracle), no FMUs, no log"
    )
    run.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    run.add_argument("--stop-time", type=float, help="override [run].stop_time [s]")
    run.add_argument("--step", type=float, help="override [run].step [s]")
    run.add_argument(
        "--set", action="append", default=[], metavar="INSTANCE.VAR=VALUE", help="override a start value (repeatable)"
    )
    run.set_defaults(handler=cmd_run)

    run.add_argument(
        "--plant",
        metavar="MODEL_OR_FMU",
        help="replace the plant-role instance by one of our plant models or an FMU file (docs/plants.md)",
    )
    run.add_argument(
        "--plant-map",
        action="append",
        default=[],
        metavar="OURS=THEIRS[:UNIT]",
        help="with --plant FMU: the contract variable OURS is the FMU's THEIRS, in its declared unit "
        "or UNIT (repeatable; docs/plants.md)",
    )
    run.add_argument(
        "--native",
        action="store_true",
        help="run the native C twin of every instance that has one (no Python inside; docs/fmus.md)",
    )
    run.add_argument(
        "--log",
        type=Path,
        help="MCAP log file (default: out/<scenario name>.mcap, numbered -2, -3 ... if an earlier run's log is there)",
    )
    run.add_argument("--overwrite", action="store_true", help="replace out/<scenario name>.mcap instead of numbering")
    run.add_argument(
        "--fmu-dir",
        type=Path,
        default=DEFAULT_FMU_DIR,
        help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})",
    )
    run.add_argument(
        "--fmi-version",
        type=int,
        choices=FMI_VERSIONS,
        default=2,
        help="run our models as FMI 2.0 (the default) or 3.0 FMUs (3.0 ones are built into the "
        "fmi3 folder of --fmu-dir); FMU files run as they are",
    )
    run.add_argument(
        "--log-time",
        choices=TIME_BASES,
        default="wall",
        help="log time of the messages: wall-clock start of the run plus simulated time (wall, the "
        "default: Foxglove shows a real date) or simulated time (sim); the messages carry the "
        "simulated time either way",
    )
    run.add_argument(
        "--log-precision",
        choices=LOG_PRECISIONS,
        help="store the signals as float64 (double) or float32 (single: about 0.7 of the size; "
        "the poses the indices use stay float64); default: the scenario's [logging].precision, "
        "else double",
    )
    run.add_argument(
        "--log-compression",
        choices=LOG_COMPRESSIONS,
        help="compress the log's chunks with zstd (the smallest file), lz4 (faster to write, about 1.2 "
        "times the size) or not at all; default: the scenario's [logging].compression, else zstd",
    )
    run.add_argument(
        "--live",
        type=int,
        nargs="?",
        const=LIVE_PORT,
        metavar="PORT",
        help=f"also serve the channels live over the Foxglove WebSocket protocol on 127.0.0.1:PORT "
        f"(default {LIVE_PORT}) while the run goes",
    )
    run.add_argument(
        "--live-wait",
        type=float,
        nargs="?",
        const=LIVE_WAIT_S,
        metavar="SECONDS",
        help=f"start the run when the first live client has subscribed to a channel, or after SECONDS (default "
        f"{LIVE_WAIT_S:g}) with a warning; implies --live",
    )
    run.add_argument(
        "--realtime",
        type=float,
        nargs="?",
        const=1.0,
        metavar="FACTOR",
        help="pace simulated time to the wall clock, FACTOR simulated seconds per second (default 1; 2: twice as "
        "fast); the steps that fell behind and the worst lag are in the summary and the log",
    )

    export_ssp = sub.add_parser("export-ssp", help="write a scenario as an SSP 1.0 archive (docs/ssp.md)")
    export_ssp.add_argument("scenario", type=Path, help="scenario file or shipped scenario name")
    export_ssp.add_argument("out", type=Path, help="the SSP archive to write (OUT.ssp)")
    export_ssp.add_argument(
        "--native",
        action="store_true",
        help="put the native C twin of every instance that has one into the archive (no Python "
        "inside: for tools without our Python environment; docs/fmus.md)",
    )
    export_ssp.add_argument(
        "--fmu-dir",
        type=Path,
        default=DEFAULT_FMU_DIR,
        help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})",
    )
    export_ssp.set_defaults(handler=cmd_export_ssp)
