"""fuzzyslip: the adaptive fuzzy tracking controller of a skid-steered robot with wheel slip, as FMI
co-simulation. `fuzzyslip COMMAND --help` for one command; every command, option and exit code:
docs/cli.md of the source tree (the README lists them too)."""
from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from importlib import metadata as pkg_metadata
from pathlib import Path

from .build import DEFAULT_FMU_DIR, FMI_VERSIONS, MODEL_NAMES, versioned_fmu_dir
from .native_build import TWIN_OF
from .cosim.errors import FuzzyslipError
from .fmi_run import fmu_paths, run_fmi
from .export import export_csv
from .inprocess import run_in_process
from .cosim.log_reader import incomplete_warning, read_log
from .log_indices import indices_and_log
from .cosim.mcap_log import LIVE_PORT, TIME_BASES
from .metrics import PAPER_TABLES, format_table
from .run_summary import paper_row_reason, summary_of_log, summary_of_run
from .cosim.scenario import LOG_PRECISIONS, MapEntry
from .scenario import CATALOGUE, load_scenario, plant_substituted, shipped_scenarios, with_plant

FMU_DIR_HELP = "$FUZZYSLIP_FMU_DIR, else ~/.cache/fuzzyslip/fmus"


def parse_assignment(text: str):
    """``instance.variable=value`` with value parsed as TOML-like literal (number, bool, string)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise FuzzyslipError(f"--set {text!r} must read instance.variable=value")
    target, raw = text.split("=", 1)
    inst, var = target.split(".", 1)
    lowered = raw.strip().lower()
    if lowered in ("true", "false"):
        return inst, var, lowered == "true"
    for kind in (int, float):
        try:
            return inst, var, kind(raw)
        except ValueError:
            pass
    return inst, var, raw


class ProgressBar:
    """Progress on stderr: a bar redrawn in place on a terminal, otherwise a line every
    ``LINE_INTERVAL_S`` seconds (logs of CI jobs, ``2> file``)."""

    LINE_INTERVAL_S = 5.0

    def __init__(self, label: str, unit: str = "steps", eta: bool = False):
        self.terminal = sys.stderr.isatty()
        self.label, self.unit, self.eta = label, unit, eta
        self._start = time.monotonic()
        self._next_line = self._start + self.LINE_INTERVAL_S

    def _remaining(self, k: int, n: int) -> str:
        if not self.eta or k == 0 or k >= n:
            return ""
        return f", ETA {(time.monotonic() - self._start) / k * (n - k):.0f} s"

    def __call__(self, k: int, n: int) -> None:
        share = k / max(n, 1)
        if self.terminal:
            filled = int(30 * share)
            sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (30 - filled)}] {100 * share:5.1f} %"
                             f"{self._remaining(k, n)}   ")
            if k >= n:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif k < n and time.monotonic() >= self._next_line:
            self._next_line = time.monotonic() + self.LINE_INTERVAL_S
            print(f"{self.label}: {100 * share:.0f} % ({k} of {n} {self.unit}{self._remaining(k, n)})",
                  file=sys.stderr, flush=True)


def progress_line(line: str) -> None:
    """Progress of a multi-part command, on stderr (stdout keeps the results)."""
    print(line, file=sys.stderr, flush=True)


def _log_line(result) -> str:
    return f"log: {result.log_path} ({result.steps} steps in {result.wall_time:.2f} s wall time)"


def choose_log_path(requested: Path | None, scenario_name: str, overwrite: bool, say) -> Path:
    """The log file: ``--log`` as given, else ``out/<name>.mcap``, numbered ``-2``, ``-3`` ...
    when an earlier run's log is there (``--overwrite`` replaces it instead)."""
    if requested is not None:
        if requested.is_dir():
            raise FuzzyslipError(f"--log {requested}: is a folder; give the log file's path "
                                 f"(e.g. {requested / (scenario_name + '.mcap')})")
        if requested.exists():
            say(f"note: replacing {requested} (named with --log)")
        return requested
    default = Path("out") / f"{scenario_name}.mcap"
    if overwrite or not default.exists():
        return default
    n = 2
    while (candidate := default.with_name(f"{default.stem}-{n}.mcap")).exists():
        n += 1
    say(f"note: {default} holds an earlier run; this run logs to {candidate} (--overwrite replaces {default})")
    return candidate


def _overrides_text(overrides) -> str:
    return ", ".join(f"{key} = {value}" for key, value in overrides)


def print_header(scenario, mode: str, say) -> None:
    """What is about to run: the scenario and its file, the mode, the time grid, the plant, the overrides."""
    say(f"scenario {scenario.name} ({scenario.source}): {mode}, {scenario.algorithm}, h = {scenario.step:g} s, "
        f"t = {scenario.start_time:g}..{scenario.stop_time:g} s")
    plant = scenario.role("plant")
    if plant is not None and plant_substituted(scenario):
        spec = scenario.instances[plant]
        say(f"plant: instance '{plant}' swapped for {spec.fmu if spec.fmu is not None else spec.model}")
    if scenario.overrides:
        say(f"overrides: {_overrides_text(scenario.overrides)}")


def print_results(info: dict, say, notes=(), log_line: str = "") -> None:
    for note in notes:
        say(f"dropped with the plant swap: {note}")
    if info["rmse"] is None:
        say("no quality indices: no instances with role 'plant' and 'trajectory' (docs/scenarios.md)")
    else:
        reason = paper_row_reason(info)
        say(format_table({k: info[k] for k in ("rmse", "max", "samples")},
                         info["paper_case"] if reason is None else None))
        if reason is not None and info["paper_case"] in PAPER_TABLES:
            say(f"(the paper's row is not shown: {reason})")
    if log_line:
        say(log_line)


def cmd_run(args) -> int:
    if Path(args.scenario).suffix == ".ssp":
        return _run_ssp(args)
    scenario = load_scenario(args.scenario)
    if args.plant_map and not args.plant:
        raise FuzzyslipError("--plant-map needs --plant FMU (the plant whose variables it maps)")
    if args.plant:
        scenario = with_plant(scenario, args.plant, plant_map=[MapEntry.from_option(m, "--plant-map") for m in args.plant_map])
    if args.native:
        if args.in_process:
            raise FuzzyslipError("--native and --in-process exclude each other (the native twins are FMUs)")
        scenario = scenario.with_models(TWIN_OF)
    if args.in_process and (args.live is not None or args.log is not None or args.log_precision is not None):
        raise FuzzyslipError("--in-process writes no log and serves no live view (--log, --log-precision, --live "
                             "need an FMI run)")
    if args.in_process and args.fmi_version != 2:
        raise FuzzyslipError("--fmi-version and --in-process exclude each other (an in-process run loads no FMUs)")
    scenario = scenario.with_overrides(stop_time=args.stop_time, step=args.step,
                                       start_values=[parse_assignment(a) for a in args.set])
    say = _say(args)
    if args.in_process:
        print_header(scenario, "in-process", say)
        _print_summary(args, summary_of_run(scenario, "in-process", None, run_in_process(scenario).indices), say)
        return 0
    mode = "fmi" if args.fmi_version == 2 else f"fmi{args.fmi_version}"
    return _run_fmi_and_print(args, scenario, mode, say, live=args.live, fmi_version=args.fmi_version,
                              on_live=lambda url: progress_line(f"live view: {url} (Foxglove: Open connection, "
                                                                f"Foxglove WebSocket)"))


def _say(args):
    """Where a command's lines go: stdout, or stderr with --json (stdout holds the JSON object only)."""
    return progress_line if args.json else print


def _print_summary(args, info: dict, say, notes=(), log_line: str = "") -> None:
    if args.json:
        print(json.dumps(info))
    print_results(info, say, notes, log_line)


def _run_fmi_and_print(args, scenario, mode: str, say, **options) -> int:
    """``run`` of a scenario file or an SSP archive as FMI: header, log path, run, summary."""
    if args.log_precision is not None:
        scenario = scenario.with_logging(precision=args.log_precision)
    print_header(scenario, mode, say)
    log = choose_log_path(args.log, scenario.name, args.overwrite, say)
    args.log_in_progress = log
    result = run_fmi(scenario, log, args.fmu_dir, progress=ProgressBar(scenario.name), report=say, argv=sys.argv,
                     log_time=args.log_time, **options)
    _print_summary(args, summary_of_run(scenario, None, result.log_path, result.indices, result.fmus), say,
                   result.notes, _log_line(result))
    return 0


def cmd_check_plant(args) -> int:
    from .contract import check_plant

    report = check_plant(args.fmu, [MapEntry.from_option(m, "--plant-map") for m in args.plant_map],
                         warn=lambda line: print(line, file=sys.stderr))
    print(report.text())
    return 0 if report.ok else 1


def _run_ssp(args) -> int:
    import shutil
    import tempfile

    from .cosim.ssp import scenario_from_ssp

    if args.in_process or args.plant or args.plant_map or args.native or args.live is not None \
            or args.fmi_version != 2:
        raise FuzzyslipError(f"{args.scenario}: --in-process, --plant, --plant-map, --native, --live and "
                             f"--fmi-version apply to scenario files, not SSP archives (which carry their FMUs)")
    folder = Path(tempfile.mkdtemp(prefix="fuzzyslip_ssp_"))
    try:
        scenario = scenario_from_ssp(args.scenario, folder, step=args.step, stop_time=args.stop_time,
                                     catalogue=CATALOGUE)
        scenario = scenario.with_overrides(start_values=[parse_assignment(a) for a in args.set])
        return _run_fmi_and_print(args, scenario, "fmi-ssp", _say(args))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def cmd_export_ssp(args) -> int:
    from .cosim.ssp import export_ssp

    scenario = load_scenario(args.scenario)
    if args.out.is_dir():
        raise FuzzyslipError(f"{args.out}: is a folder; give the archive's path (e.g. {args.out / (scenario.name + '.ssp')})")
    if not args.out.parent.exists():
        print(f"note: creating the folder {args.out.parent}")
    elif args.out.exists():
        print(f"note: replacing {args.out}")
    out = export_ssp(scenario, args.out, fmu_paths(scenario, args.fmu_dir, report=print))
    dropped = " (its events are kept in a fuzzyslip annotation; SSP 1.0 has no events)" if scenario.events else ""
    print(f"wrote {out}{dropped}")
    return 0


def cmd_metrics(args) -> int:
    indices, data = indices_and_log(args.log)
    incomplete_warning(args.log, data, f"indices over {indices['samples']} samples", args.strict)
    info = summary_of_log(args.log, indices, data.metadata)
    if args.json:
        print(json.dumps(info))
        return 0
    print(f"log {args.log}: scenario {info['scenario']}, t = {info['start_time']:g}..{info['stop_time']:g} s"
          + (f", overrides: {_overrides_text(info['overrides'].items())}" if info["overrides"] else ""))
    print_results(info, print)
    return 0


def cmd_export_csv(args) -> int:
    data = read_log(args.log)
    rows = min((len(t) for t in data.times.values()), default=0)
    incomplete_warning(args.log, data, f"exporting the {rows} rows logged", args.strict)
    out = export_csv(args.log, args.out, data)
    print(f"wrote {out}")
    return 0


def cmd_build(args) -> int:
    from .build import build_fmus

    out = args.out if args.out is not None else versioned_fmu_dir(DEFAULT_FMU_DIR, args.fmi_version)
    build_fmus(out, args.models or MODEL_NAMES, force=args.force, report=print, report_unchanged=True,
               fmi_version=args.fmi_version)
    return 0


def cmd_compare_plants(args) -> int:
    from .compare import compare_plants

    out = args.out or Path("out") / f"compare_{Path(args.scenario).stem}"
    summary = compare_plants(args.scenario, args.plants, out, args.fmu_dir, args.stop_time, args.workers)
    print(f"wrote {summary}, {out / 'compare_plants.png'} and one log per plant in {out}")
    return 0


def cmd_build_fmu(args) -> int:
    from .build import build_slave_fmu

    build_slave_fmu(args.script, args.out, report=print)
    return 0


def cmd_foxglove_layout(args) -> int:
    from .foxglove_layout import write_layout

    print(f"wrote {write_layout(load_scenario(args.scenario), args.out)} (Foxglove: Layouts, Import from file)")
    return 0


def cmd_info(args) -> int:
    from .cosim.fmu_info import describe_fmu

    print(describe_fmu(args.fmu))
    return 0


def cmd_report(args) -> int:
    from .report import write_report

    print(f"wrote {write_report(args.logs, args.out, strict=args.strict, progress=progress_line)}")
    return 0


REPRODUCTION = (  # (log name, scenario file, overrides): the runs of docs/reproduction.md
    ("case1", "paper_case1.toml", ()),
    ("case2", "paper_case2.toml", ()),
    ("case1_consistent", "paper_case1.toml", (("fuzzy", "torque_mapping", "consistent"),)),
    ("case2_consistent", "paper_case2.toml", (("fuzzy", "torque_mapping", "consistent"),)),
    # the candidate reasons for the gap to Table 1, one at a time
    ("case1_body_velocity", "paper_case1.toml", (("plant", "measurement", "body"),)),
    ("case1_lateral_friction_0.5", "paper_case1.toml", (("plant", "lateral_friction_ratio", 0.5),)),
    ("case1_learning_rate_3200", "paper_case1.toml", (("fuzzy", "gamma_v", 3200.0), ("fuzzy", "gamma_omega", 3200.0))),
    # the plant calibrated against the paper's tables (scenarios/calibrate_paper.toml, docs/calibration.md)
    ("case1_calibrated", "paper_case1_calibrated.toml", ()),
    ("case2_calibrated", "paper_case2_calibrated.toml", ()),
)


def _reproduce_run(task):
    label, scenario_file, overrides, native, log, fmu_dir = task
    scenario = load_scenario(scenario_file).with_overrides(start_values=overrides)
    if native:
        scenario = scenario.with_models(TWIN_OF)
    result = run_fmi(scenario, Path(log), Path(fmu_dir))
    return label, summary_of_run(scenario, None, result.log_path, result.indices, result.fmus)


def cmd_reproduce(args) -> int:
    from .build import build_fmus
    from .cosim.parallel import map_in_processes
    from .report import update_document, write_report

    build_fmus(args.fmu_dir, report=print)  # once here, not in every worker
    tasks = [(label, str(args.scenarios / file), overrides, args.native, str(args.out / f"{label}.mcap"),
              str(args.fmu_dir)) for label, file, overrides in REPRODUCTION]
    print(f"running {len(tasks)} FMI runs on {min(len(tasks), os.cpu_count() or 1)} processes ...")
    logs = []
    started = time.monotonic()

    def heartbeat(done, total):
        progress_line(f"reproduce: {done} of {total} runs done ({time.monotonic() - started:.0f} s)")

    for label, info in map_in_processes(_reproduce_run, tasks, heartbeat=heartbeat):
        changes = _overrides_text(info["overrides"].items())
        print(f"{label}: {info['scenario']}{' with ' + changes if changes else ''} (log {info['log']})")
        print_results(info, print)
        logs.append(Path(info["log"]))
    print("drawing the figures and writing the report ...")
    report = write_report(logs, args.out, title="Reproduction report", progress=progress_line)
    print(f"logs in {args.out}; wrote {report} and its figures")
    if args.update_docs:
        print(f"updated the generated part of {update_document(report, args.update_docs)} and its figures")
    return 0


def cmd_robustness(args) -> int:
    from .robustness import box_table, parameter_box

    if not args.box:  # the sweep of the shipped design
        if args.stop_time is not None or args.scenarios is not None:
            raise FuzzyslipError("--stop-time and --scenarios apply to --box (the robustness sweep is the shipped "
                                 "design scenarios/robustness.toml; run your own copy with fuzzyslip sweep)")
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


def cmd_sweep(args) -> int:
    from .sweep import load_design, read_results, run_sweep, write_summary

    design = load_design(args.design)
    out = args.out if args.out is not None else Path("out") / design.name
    total = len(design.points())
    print(f"sweep {design.name} ({design.source}): {total} runs of {design.scenario}, {design.mode}, "
          f"runner {design.runner}; results in {out / 'results.csv'}")
    rows = run_sweep(design, out, args.workers, args.dask, args.resume, args.keep_logs, args.fmu_dir,
                     progress=ProgressBar(design.name, unit="runs", eta=True))
    summary = write_summary(design, out)
    every = read_results(out / "results.csv")
    failed = [row for row in every if row["status"] != "ok"]
    print(f"{len(rows)} runs now, {len(every)} of {total} in {out / 'results.csv'}; {len(failed)} failed; "
          f"summary: {summary}")
    for row in failed[:5]:
        print(f"  run {row['run']}: {row['status']}")
    return 1 if failed else 0


def cmd_calibrate(args) -> int:
    from .calibrate import load_calibration, run_calibration

    calibration = load_calibration(args.config)
    out = args.out if args.out is not None else Path("out") / f"calibrate_{calibration.name}"
    if (out / "history.csv").exists() and not args.overwrite:
        raise FuzzyslipError(f"{out / 'history.csv'}: exists (an earlier calibration); --overwrite to replace it, "
                             f"or another --out")
    print(f"calibration {calibration.name} ({calibration.source}): {', '.join(calibration.parameters)} against "
          f"{len(calibration.targets)} targets; results in {out}")
    result = run_calibration(calibration, out, args.workers, args.dask, progress=progress_line)
    print(f"best objective {result['objective']:.4g} after {result['evaluations']} evaluations: "
          + ", ".join(f"{name} = {value:.5g}" for name, value in result["values"].items()))
    print(f"wrote {out / 'calibration.md'}, {out / 'history.csv'}, {out / 'objective.png'} and the calibrated "
          f"scenarios")
    return 0 if result["status"] == "ok" else 1


def cmd_host_env(args) -> int:
    from .native_host import check_host_environment, format_environment, host_environment

    env = host_environment()
    if args.fmu is not None:
        check_host_environment(args.fmu, env)
    print(format_environment(env, args.shell))
    if args.fmu is not None:
        print(f"checked: {args.fmu} loads, steps and exits normally in the C host with exactly these variables",
              file=sys.stderr)
    return 0


def cmd_bench(args) -> int:
    from .bench import format_benchmark, run_benchmark

    result = run_benchmark(args.scenario, args.repeats, not args.no_reference, args.fmu_dir, report=progress_line)
    print(json.dumps(result) if args.json else format_benchmark(result))
    return 0


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its errors as one ``error:`` line and exit status 2 like every other user error."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def version() -> str:
    return pkg_metadata.version("fuzzyslip")


def add_study_options(parser) -> None:
    """The executor and results options of a study (sweep, robustness)."""
    parser.add_argument("--workers", type=int, help="local worker processes (default: the number of cores)")
    parser.add_argument("--dask", metavar="ADDRESS|local[:N]",
                        help="run on a Dask distributed scheduler (tcp://host:8786) or a LocalCluster of N "
                             "workers started for the study")
    parser.add_argument("--resume", action="store_true",
                        help="continue a killed study: run only the points results.csv lacks")
    parser.add_argument("--keep-logs", action="store_true", help="keep every FMI run's MCAP log in OUT/logs")
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                        help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="fuzzyslip", description=__doc__)
    parser.add_argument("--version", action="version", version=f"fuzzyslip {version()}")
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error (a bug), print the traceback instead of one line")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser, metavar="COMMAND")
    run = sub.add_parser("run", help="run a scenario and print the quality indices")
    run.add_argument("scenario", help="scenario TOML file, or an SSP archive (.ssp)")
    run.add_argument("--in-process", action="store_true",
                     help="run the math core directly (the oracle), no FMUs, no log")
    run.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    run.add_argument("--stop-time", type=float, help="override [run].stop_time [s]")
    run.add_argument("--step", type=float, help="override [run].step [s]")
    run.add_argument("--set", action="append", default=[], metavar="INSTANCE.VAR=VALUE",
                     help="override a start value (repeatable)")
    run.set_defaults(handler=cmd_run)

    run.add_argument("--plant", metavar="MODEL_OR_FMU",
                     help="replace the plant-role instance by one of our plant models or an FMU file (docs/plants.md)")
    run.add_argument("--plant-map", action="append", default=[], metavar="OURS=THEIRS[:UNIT]",
                     help="with --plant FMU: the contract variable OURS is the FMU's THEIRS, in its declared unit "
                          "or UNIT (repeatable; docs/plants.md)")
    run.add_argument("--native", action="store_true",
                     help="run the native C twin of every instance that has one (no Python inside; docs/fmus.md)")
    run.add_argument("--log", type=Path, help="MCAP log file (default: out/<scenario name>.mcap, numbered -2, -3 ... "
                                              "if an earlier run's log is there)")
    run.add_argument("--overwrite", action="store_true", help="replace out/<scenario name>.mcap instead of numbering")
    run.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                     help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})")
    run.add_argument("--fmi-version", type=int, choices=FMI_VERSIONS, default=2,
                     help="run our models as FMI 2.0 (the default) or 3.0 FMUs (3.0 ones are built into the "
                          "fmi3 folder of --fmu-dir); FMU files run as they are")
    run.add_argument("--log-time", choices=TIME_BASES, default="wall",
                     help="log time of the messages: wall-clock start of the run plus simulated time (wall, the "
                          "default: Foxglove shows a real date) or simulated time (sim); the messages carry the "
                          "simulated time either way")
    run.add_argument("--log-precision", choices=LOG_PRECISIONS,
                     help="store the signals as float64 (double) or float32 (single: about 0.7 of the size; "
                          "the poses the indices use stay float64); default: the scenario's [logging].precision, "
                          "else double")
    run.add_argument("--live", type=int, nargs="?", const=LIVE_PORT, metavar="PORT",
                     help=f"also serve the channels live over the Foxglove WebSocket protocol on 127.0.0.1:PORT "
                          f"(default {LIVE_PORT}) while the run goes")

    export_ssp = sub.add_parser("export-ssp", help="write a scenario as an SSP 1.0 archive (docs/ssp.md)")
    export_ssp.add_argument("scenario", type=Path, help="scenario file or shipped scenario name")
    export_ssp.add_argument("out", type=Path, help="the SSP archive to write (OUT.ssp)")
    export_ssp.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                            help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})")
    export_ssp.set_defaults(handler=cmd_export_ssp)

    check = sub.add_parser("check-plant", help="check a plant FMU against the plant contract (exit 1 on a violation)")
    check.add_argument("fmu", type=Path, help="the plant FMU (FMI 2.0 co-simulation)")
    check.add_argument("--plant-map", action="append", default=[], metavar="OURS=THEIRS[:UNIT]",
                       help="check the FMU through this map (repeatable)")
    check.set_defaults(handler=cmd_check_plant)

    metrics = sub.add_parser("metrics", help="quality indices from an MCAP log alone")
    metrics.add_argument("log", type=Path, help="an MCAP log written by fuzzyslip run")
    metrics.add_argument("--json", action="store_true", help="print one JSON object (same shape as run --json)")
    metrics.add_argument("--strict", action="store_true",
                       help="exit 3 instead of warning when a log is incomplete (killed, interrupted, failed run)")
    metrics.set_defaults(handler=cmd_metrics)

    export = sub.add_parser("export-csv", help="write the logged signals of an MCAP log as CSV")
    export.add_argument("log", type=Path, help="an MCAP log written by fuzzyslip run")
    export.add_argument("--out", type=Path, help="CSV file (default: the log path with .csv)")
    export.add_argument("--strict", action="store_true",
                       help="exit 3 instead of warning when a log is incomplete (killed, interrupted, failed run)")
    export.set_defaults(handler=cmd_export_csv)

    report = sub.add_parser("report", help="figures, tables and claim checks from MCAP logs")
    report.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="MCAP logs of runs with plant and "
                                                                         "trajectory roles")
    report.add_argument("--out", type=Path, required=True, help="output folder")
    report.add_argument("--strict", action="store_true",
                       help="exit 3 instead of warning when a log is incomplete (killed, interrupted, failed run)")
    report.set_defaults(handler=cmd_report)

    reproduce = sub.add_parser("reproduce", help="run the paper's cases as FMI co-simulation and write the report")
    reproduce.add_argument("--out", type=Path, default=Path("out") / "reproduction", help="output folder")
    reproduce.add_argument("--scenarios", type=Path, default=shipped_scenarios(),
                           help="folder of the paper scenarios (default: the shipped ones)")
    reproduce.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                            help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})")
    reproduce.add_argument("--native", action="store_true", help="run the native C twins of our components")
    reproduce.add_argument("--update-docs", type=Path, metavar="MARKDOWN",
                           help="also put the report's tables and claims into this document's generated part "
                                "(docs/reproduction.md) and copy the case figures beside it")
    reproduce.set_defaults(handler=cmd_reproduce)

    sweep = sub.add_parser("sweep", help="run a parameter study: a scenario at many points, in parallel "
                                         "(docs/sweeps.md)")
    sweep.add_argument("design", type=Path, help="design file (TOML, docs/sweeps.md)")
    sweep.add_argument("--out", type=Path, help="results folder (default: out/<design name>)")
    add_study_options(sweep)
    sweep.set_defaults(handler=cmd_sweep)

    calibrate = sub.add_parser("calibrate", help="fit bounded instance parameters to quality indices or a reference "
                                                 "trajectory (docs/calibration.md)")
    calibrate.add_argument("config", type=Path, help="calibration file (TOML, docs/calibration.md)")
    calibrate.add_argument("--out", type=Path, help="results folder (default: out/calibrate_<name>)")
    calibrate.add_argument("--overwrite", action="store_true", help="replace an earlier calibration in --out")
    calibrate.add_argument("--workers", type=int, help="local worker processes (default: the number of cores)")
    calibrate.add_argument("--dask", metavar="ADDRESS|local[:N]",
                           help="evaluate on a Dask distributed scheduler or a LocalCluster of N workers")
    calibrate.set_defaults(handler=cmd_calibrate)

    robust = sub.add_parser("robustness", help="both paper cases under other adhesion and disturbances: the sweep "
                                               "of the shipped design robustness.toml (docs/sweeps.md)")
    robust.add_argument("--scenarios", type=Path,
                        help="with --box: folder of the paper scenarios (default: the shipped ones)")
    robust.add_argument("--out", type=Path, help="the sweep's results folder (default: out/robustness); with "
                                                 "--box: also write the markdown table to this file")
    robust.add_argument("--box", action="store_true",
                        help="both cases at the corners and centre of the plant-parameter box (docs/model.md)")
    robust.add_argument("--stop-time", type=float, help="with --box: shorten the runs [s]")
    add_study_options(robust)
    robust.set_defaults(handler=cmd_robustness)

    bench = sub.add_parser("bench", help="time the paper scenario in-process, as FMI with and without logging")
    bench.add_argument("--scenario", type=Path, default=Path("paper_case1"),
                       help="scenario file or shipped scenario name (default: paper_case1)")
    bench.add_argument("--repeats", type=int, default=3, help="median of this many runs (default 3)")
    bench.add_argument("--no-reference", action="store_true", help="skip the 2-minute Radau accuracy run")
    bench.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                            help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})")
    bench.add_argument("--json", action="store_true")
    bench.set_defaults(handler=cmd_bench)

    build = sub.add_parser("build", help="build the FMUs (only those whose sources changed)")
    build.add_argument("models", nargs="*", metavar="MODEL", help=f"subset of {', '.join(MODEL_NAMES)}")
    build.add_argument("--out", type=Path, help=f"output folder (default: {FMU_DIR_HELP}; FMI 3.0: its fmi3 "
                                                f"folder, where run --fmi-version 3 finds them)")
    build.add_argument("--fmi-version", type=int, choices=FMI_VERSIONS, default=2,
                       help="FMI 2.0 (the default) or 3.0 co-simulation FMUs (docs/fmus.md: which to pick for "
                            "which tool)")
    build.add_argument("--force", action="store_true", help="rebuild even if up to date")
    build.set_defaults(handler=cmd_build)

    compare = sub.add_parser("compare-plants", help="run one scenario with several plants; one table, one "
                                                     "overlay figure, a summary (docs/plants.md)")
    compare.add_argument("scenario", type=Path, help="scenario file or shipped scenario name")
    compare.add_argument("plants", nargs="+", metavar="PLANT",
                         help="one of our plant models, FILE.fmu, or FILE.fmu,OURS=THEIRS[:UNIT],... with a plant map")
    compare.add_argument("--out", type=Path, help="output folder (default: out/compare_<scenario>)")
    compare.add_argument("--stop-time", type=float, help="override [run].stop_time [s]")
    compare.add_argument("--workers", type=int, help="processes (default: the number of cores)")
    compare.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                            help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})")
    compare.set_defaults(handler=cmd_compare_plants)

    build_fmu = sub.add_parser("build-fmu", help="build a pythonfmu slave script (e.g. a plant of yours) into an FMU "
                                                  "with units and the status shim (docs/plants.md)")
    build_fmu.add_argument("script", type=Path, metavar="FILE.py", help="a pythonfmu slave script")
    build_fmu.add_argument("--out", type=Path, help="output folder (default: the script's folder)")
    build_fmu.set_defaults(handler=cmd_build_fmu)

    host_env = sub.add_parser("host-env", help="the environment a non-Python FMI host needs for our pythonfmu FMUs")
    host_env.add_argument("fmu", nargs="?", type=Path, help="check that this FMU loads in the C host with it")
    host_env.add_argument("--shell", choices=("sh", "fish", "cmd"), default="sh", help="syntax (default sh)")
    host_env.set_defaults(handler=cmd_host_env)

    layout = sub.add_parser("foxglove-layout", help="write a Foxglove layout for a scenario's log and live view: "
                                                     "3D poses, errors, torques, slips (docs/orchestrator.md)")
    layout.add_argument("scenario", nargs="?", type=Path, default=Path("paper_case1"),
                        help="the scenario whose instance names the layout uses (default: paper case 1)")
    layout.add_argument("--out", type=Path, default=Path("fuzzyslip-layout.json"),
                        help="layout file (default: fuzzyslip-layout.json)")
    layout.set_defaults(handler=cmd_foxglove_layout)

    info = sub.add_parser("info", help="list an FMU's variables with causality, unit, start and description")
    info.add_argument("fmu", type=Path, help="an FMU file")
    info.set_defaults(handler=cmd_info)
    return parser


def _terminate_as_interrupt(signum, frame):
    raise KeyboardInterrupt


EXIT_CODES = (  # docs/cli.md
    (0, "success"),
    (1, "an internal error (a bug of fuzzyslip: please report it; --debug prints the traceback); "
        "check-plant: the FMU violates the plant contract"),
    (2, "wrong input: an option, a file, a key or a variable (one line on stderr naming it)"),
    (3, "a run or a log that did not complete: a step timeout, an incomplete log read with --strict"),
    (130, "interrupted (Ctrl-C or SIGTERM); a run's log is finished with everything up to then"),
)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    # SIGTERM ends a run like Ctrl-C: the log is finished with its summary.
    signal.signal(signal.SIGTERM, _terminate_as_interrupt)
    try:
        return args.handler(args)
    except FuzzyslipError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): not an error of ours
        raise
    except KeyboardInterrupt:
        log = getattr(args, "log_in_progress", None)
        finished = f"the log {log} was finished with every step up to now" if log else "nothing was written"
        print(f"error: interrupted; {finished}", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug of ours: one line and exit 1, or the traceback with --debug
        if args.debug:
            raise
        where = exc.__traceback__
        while where.tb_next is not None:
            where = where.tb_next
        location = f"{Path(where.tb_frame.f_code.co_filename).name}:{where.tb_lineno}"
        print(f"error: internal error {type(exc).__name__}: {exc} (at {location}); this is a bug of fuzzyslip: "
              f"rerun with --debug for the traceback and please report it", file=sys.stderr)
        return 1


def console_main() -> None:
    """Entry point of the ``fuzzyslip`` command."""
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:  # output piped into e.g. head, which closed early
        # stdout is gone: point it at devnull so the interpreter's final flush stays quiet
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    sys.exit(code)


if __name__ == "__main__":
    console_main()
