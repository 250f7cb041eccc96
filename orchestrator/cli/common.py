"""What the commands share: progress and result lines, log paths, ``--set`` values, options."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..models.fmu_dirs import DEFAULT_FMU_DIR

FMU_DIR_HELP = "$FUZZYSLIP_FMU_DIR, else ~/.cache/fuzzyslip/fmus"


class LazyHelp:
    """A help text made when argparse formats it, so that building the parser imports nothing
    the text names (``fuzzyslip --help`` starts without the model builders)."""

    def __init__(self, make):
        self._make = make

    def __str__(self) -> str:
        return self._make()

    def __mod__(self, params) -> str:  # argparse expands %(default)s and friends with %
        return str(self) % params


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
    ``LINE_INTERVAL_S`` seconds (logs of CI jobs, ``2> file``: an hour's run writes a few hundred
    lines, not one per thousand steps). Both say the rate and the time left, and for a study
    how many points failed.

    Called as ``progress(k, n)`` or, by a study, ``progress(k, n, failed)``.
    """

    LINE_INTERVAL_S = 5.0

    def __init__(self, label: str, unit: str = "steps"):
        self.terminal = sys.stderr.isatty()
        self.label, self.unit = label, unit
        self._start = time.monotonic()
        self._next_line = self._start + self.LINE_INTERVAL_S

    def _details(self, k: int, n: int, failed: int | None) -> str:
        elapsed = time.monotonic() - self._start
        parts = [f"{k} of {n} {self.unit}"]
        if failed:
            parts.append(f"{failed} failed")
        if k and elapsed > 0:
            rate = k / elapsed
            parts.append(f"{rate:.3g} {self.unit}/s" if rate >= 1 else f"{elapsed / k:.3g} s per {self.unit[:-1]}")
            if k < n:
                parts.append(f"{(n - k) / rate:.0f} s left")
        return ", ".join(parts)

    def __call__(self, k: int, n: int, failed: int | None = None) -> None:
        share = k / max(n, 1)
        if self.terminal:
            filled = int(30 * share)
            sys.stderr.write(
                f"\r{self.label} [{'#' * filled}{'.' * (30 - filled)}] {100 * share:5.1f} % "
                f"({self._details(k, n, failed)})   "
            )
            if k >= n:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif k < n and time.monotonic() >= self._next_line:
            self._next_line = time.monotonic() + self.LINE_INTERVAL_S
            print(f"{self.label}: {100 * share:.0f} % ({self._details(k, n, failed)})", file=sys.stderr, flush=True)


def progress_line(line: str) -> None:
    """Progress of a multi-part command, on stderr (stdout keeps the results)."""
    print(line, file=sys.stderr, flush=True)


def log_summary_line(result) -> str:
    line = f"log: {result.log_path} ({result.steps} steps in {result.wall_time:.2f} s wall time)"
    if result.realtime is not None:
        pacing = result.realtime
        line += (
            f"; paced at {pacing['realtime_factor']:g}x real time: {pacing['overruns']} steps fell behind "
            f"(worst lag {1000.0 * pacing['worst_lag_s']:.2f} ms)"
        )
    return line


def choose_log_path(requested: Path | None, scenario_name: str, overwrite: bool, say) -> Path:
    """The log file: ``--log`` as given, else ``out/<name>.mcap``, numbered ``-2``, ``-3`` ...
    when an earlier run's log is there (``--overwrite`` replaces it instead)."""
    from ..cosim.execution import numbered_log_path

    if requested is not None:
        if requested.is_dir():
            raise FuzzyslipError(
                f"--log {requested}: is a folder; give the log file's path "
                f"(e.g. {requested / (scenario_name + '.mcap')})"
            )
        if requested.exists():
            say(f"note: replacing {requested} (named with --log)")
        return requested
    default = Path("out") / f"{scenario_name}.mcap"
    if overwrite or not default.exists():
        return default
    candidate = numbered_log_path(default)
    say(f"note: {default} holds an earlier run; this run logs to {candidate} (--overwrite replaces {default})")
    return candidate


def overrides_text(overrides) -> str:
    return ", ".join(f"{key} = {value}" for key, value in overrides)


def print_header(scenario, mode: str, say) -> None:
    """What is about to run: the scenario and its file, the mode, the time grid, the plant, the overrides."""
    from ..paper.scenarios import plant_substituted

    say(
        f"scenario {scenario.name} ({scenario.source}): {mode}, {scenario.algorithm}, h = {scenario.step:g} s, "
        f"t = {scenario.start_time:g}..{scenario.stop_time:g} s"
    )
    plant = scenario.role("plant")
    if plant is not None and plant_substituted(scenario):
        spec = scenario.instances[plant]
        say(f"plant: instance '{plant}' swapped for {spec.fmu if spec.fmu is not None else spec.model}")
    if scenario.overrides:
        say(f"overrides: {overrides_text(scenario.overrides)}")
    late = [f"events[{i}] (t = {e.time:g} s)" for i, e in enumerate(scenario.events) if e.time >= scenario.stop_time]
    if late:
        say(f"note: {', '.join(late)} at or after the run's end ({scenario.stop_time:g} s): not applied in this run")


def print_results(info: dict, say, notes=(), log_line: str = "") -> None:
    from ..paper.indices import PAPER_TABLES, format_table
    from ..paper.summary import paper_row_reason

    for note in notes:
        say(f"dropped with the plant swap: {note}")
    if info["rmse"] is None:
        say("no quality indices: no instances with role 'plant' and 'trajectory' (docs/scenarios.md)")
    else:
        reason = paper_row_reason(info)
        say(
            format_table(
                {k: info[k] for k in ("rmse", "max", "samples")}, info["paper_case"] if reason is None else None
            )
        )
        if reason is not None and info["paper_case"] in PAPER_TABLES:
            say(f"(the paper's row is not shown: {reason})")
    if log_line:
        say(log_line)


def output_for(args):
    """Where a command's lines go: stdout, or stderr with --json (stdout holds the JSON object only)."""
    return progress_line if args.json else print


def print_summary(args, info: dict, say, notes=(), log_line: str = "") -> None:
    if args.json:
        print(json.dumps(info))
    print_results(info, say, notes, log_line)


def add_study_options(parser) -> None:
    """The executor and results options of a study (sweep, robustness)."""
    parser.add_argument("--workers", type=int, help="local worker processes (default: the number of cores)")
    parser.add_argument(
        "--dask",
        metavar="ADDRESS|local[:N]",
        help="run on a Dask distributed scheduler (tcp://host:8786) or a LocalCluster of N "
        "workers started for the study",
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue a killed study: run only the points results.csv lacks"
    )
    parser.add_argument("--keep-logs", action="store_true", help="keep every FMI run's MCAP log in OUT/logs")
    parser.add_argument(
        "--fmu-dir",
        type=Path,
        default=DEFAULT_FMU_DIR,
        help=f"where our model FMUs are built and found (default: {FMU_DIR_HELP})",
    )


EXIT_CODES = (  # docs/cli.md
    (0, "success"),
    (
        1,
        "an internal error (a bug of fuzzyslip: please report it; --debug prints the traceback); "
        "check-plant: the FMU violates the plant contract",
    ),
    (2, "wrong input: an option, a file, a key or a variable (one line on stderr naming it)"),
    (3, "a run or a log that did not complete: a step timeout, an incomplete log read with --strict"),
    (
        4,
        "an FMU ended the run early: a step it could not complete (discard) or its request to end the "
        "simulation; one line on stderr naming the instance and the time, the log finished with every point "
        "before (status stopped)",
    ),
    (130, "interrupted (Ctrl-C or SIGTERM); a run's log is finished with everything up to then"),
)
