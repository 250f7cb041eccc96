"""Command line interface: ``fuzzyslip run | ...`` (docs/cli.md)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .build import DEFAULT_FMU_DIR, MODEL_NAMES
from .errors import FuzzyslipError
from .inprocess import run_in_process
from .metrics import format_table
from .scenario import load_scenario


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


def cmd_run(args) -> int:
    scenario = load_scenario(args.scenario).with_overrides(
        stop_time=args.stop_time, step=args.step, start_values=[parse_assignment(a) for a in args.set])
    if not args.in_process:
        raise FuzzyslipError("the FMI run is not available in this version; add --in-process to run the "
                             "scenario on the math core")
    result = run_in_process(scenario)
    indices = result.indices
    if indices is None:
        raise FuzzyslipError(f"{scenario.source}: no instance has role 'plant' and 'trajectory', so there "
                             f"are no quality indices to print")
    if args.json:
        print(json.dumps({**indices, "scenario": scenario.name, "mode": "in-process",
                          "paper_case": scenario.paper_case}))
    else:
        print(f"scenario {scenario.name} (in-process, {scenario.algorithm}, h = {scenario.step} s, "
              f"t = {scenario.start_time}..{scenario.stop_time} s)")
        print(format_table(indices, scenario.paper_case))
    return 0


def cmd_build(args) -> int:
    from .build import build_fmus

    build_fmus(args.out, args.models or MODEL_NAMES, force=args.force, report=print)
    return 0


def cmd_info(args) -> int:
    from .fmu_info import describe_fmu

    print(describe_fmu(args.fmu))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fuzzyslip", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario and print the quality indices")
    run.add_argument("scenario", help="scenario TOML file")
    run.add_argument("--in-process", action="store_true", help="run the math core directly (the oracle)")
    run.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    run.add_argument("--stop-time", type=float, help="override [run].stop_time [s]")
    run.add_argument("--step", type=float, help="override [run].step [s]")
    run.add_argument("--set", action="append", default=[], metavar="INSTANCE.VAR=VALUE",
                     help="override a start value (repeatable)")
    run.set_defaults(handler=cmd_run)

    build = sub.add_parser("build", help="build the FMUs (only those whose sources changed)")
    build.add_argument("models", nargs="*", metavar="MODEL", help=f"subset of {', '.join(MODEL_NAMES)}")
    build.add_argument("--out", type=Path, default=DEFAULT_FMU_DIR, help="output folder (default: build/fmus)")
    build.add_argument("--force", action="store_true", help="rebuild even if up to date")
    build.set_defaults(handler=cmd_build)

    info = sub.add_parser("info", help="list an FMU's variables with causality, unit, start and description")
    info.add_argument("fmu", type=Path)
    info.set_defaults(handler=cmd_info)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except FuzzyslipError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
