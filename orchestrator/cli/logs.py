"""What is read from logs: ``metrics``, ``export-csv``, ``report``, and ``foxglove-layout`` for viewing them."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .common import overrides_text, print_results, progress_line


def cmd_metrics(args) -> int:
    from ..cosim.log_reader import incomplete_warning
    from ..paper.log_indices import log_indices
    from ..paper.summary import summary_of_log

    read = log_indices(args.log)
    incomplete_warning(args.log, read, f"indices over {read.indices['samples']} samples", args.strict)
    info = summary_of_log(args.log, read.indices, read.metadata)
    if args.json:
        print(json.dumps(info))
        return 0
    print(
        f"log {args.log}: scenario {info['scenario']}, t = {info['start_time']:g}..{info['stop_time']:g} s"
        + (f", overrides: {overrides_text(info['overrides'].items())}" if info["overrides"] else "")
    )
    print_results(info, print)
    return 0


def cmd_export_csv(args) -> int:
    from ..cosim.csv_export import export_csv

    def warn(reason: str, rows: int) -> None:
        print(f"warning: {args.log} is incomplete ({reason}); exported the {rows} rows logged", file=sys.stderr)

    out = export_csv(args.log, args.out, strict=args.strict, warn=warn, note=lambda line: print(line, file=sys.stderr))
    print(f"wrote {out}")
    return 0


def cmd_report(args) -> int:
    from ..paper.report import write_report

    print(f"wrote {write_report(args.logs, args.out, strict=args.strict, progress=progress_line)}")
    return 0


def cmd_foxglove_layout(args) -> int:
    from ..paper.foxglove_layout import write_layout
    from ..paper.scenarios import load_scenario

    print(f"wrote {write_layout(load_scenario(args.scenario), args.out)} (Foxglove: Layouts, Import from file)")
    return 0


def add_commands(sub) -> None:
    """The parsers of this family's commands."""
    metrics = sub.add_parser("metrics", help="quality indices from an MCAP log alone")
    metrics.add_argument("log", type=Path, help="an MCAP log written by fuzzyslip run")
    metrics.add_argument("--json", action="store_true", help="print one JSON object (same shape as run --json)")
    metrics.add_argument(
        "--strict",
        action="store_true",
        help="exit 3 instead of warning when a log is incomplete (killed, interrupted, failed run)",
    )
    metrics.set_defaults(handler=cmd_metrics)

    export = sub.add_parser("export-csv", help="write the logged signals of an MCAP log as CSV")
    export.add_argument("log", type=Path, help="an MCAP log written by fuzzyslip run")
    export.add_argument("--out", type=Path, help="CSV file (default: the log path with .csv)")
    export.add_argument(
        "--strict",
        action="store_true",
        help="exit 3 instead of warning when a log is incomplete (killed, interrupted, failed run)",
    )
    export.set_defaults(handler=cmd_export_csv)

    report = sub.add_parser("report", help="figures, tables and claim checks from MCAP logs")
    report.add_argument(
        "logs", nargs="+", type=Path, metavar="LOG", help="MCAP logs of runs with plant and trajectory roles"
    )
    report.add_argument("--out", type=Path, required=True, help="output folder")
    report.add_argument(
        "--strict",
        action="store_true",
        help="exit 3 instead of warning when a log is incomplete (killed, interrupted, failed run)",
    )
    report.set_defaults(handler=cmd_report)

    layout = sub.add_parser(
        "foxglove-layout",
        help="write a Foxglove layout for a scenario's log and live view: "
        "3D poses, errors, torques, slips (docs/orchestrator.md)",
    )
    layout.add_argument(
        "scenario",
        nargs="?",
        type=Path,
        default=Path("paper_case1"),
        help="the scenario whose instance names the layout uses (default: paper case 1)",
    )
    layout.add_argument(
        "--out", type=Path, default=Path("fuzzyslip-layout.json"), help="layout file (default: fuzzyslip-layout.json)"
    )
    layout.set_defaults(handler=cmd_foxglove_layout)
