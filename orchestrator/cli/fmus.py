"""FMUs: ``build`` ours, ``build-fmu`` a slave script of yours, ``info``, ``check-plant`` against
the plant contract, ``host-env`` for non-Python hosts."""

from __future__ import annotations

import sys
from pathlib import Path

from ..models.fmu_dirs import DEFAULT_FMU_DIR, FMI_VERSIONS, versioned_fmu_dir
from .common import FMU_DIR_HELP, LazyHelp


def cmd_build(args) -> int:
    from ..models.build import build_fmus, buildable_models

    out = args.out if args.out is not None else versioned_fmu_dir(DEFAULT_FMU_DIR, args.fmi_version)
    build_fmus(
        out,
        args.models or buildable_models(report=print),
        force=args.force,
        report=print,
        report_unchanged=True,
        fmi_version=args.fmi_version,
    )
    return 0


def cmd_build_fmu(args) -> int:
    from ..models.build import build_slave_fmu

    build_slave_fmu(args.script, args.out, report=print)
    return 0


def cmd_info(args) -> int:
    from ..cosim.fmu_info import describe_fmu

    print(describe_fmu(args.fmu))
    return 0


def cmd_check_plant(args) -> int:
    from ..cosim.scenario import MapEntry
    from ..models.contract import check_plant

    report = check_plant(
        args.fmu,
        [MapEntry.from_option(m, "--plant-map") for m in args.plant_map],
        warn=lambda line: print(line, file=sys.stderr),
    )
    print(report.text())
    return 0 if report.ok else 1


def cmd_host_env(args) -> int:
    from ..models.native_host import check_host_environment, format_environment, host_environment

    env = host_environment()
    if args.fmu is not None:
        check_host_environment(args.fmu, env)
    print(format_environment(env, args.shell))
    if args.fmu is not None:
        print(
            f"checked: {args.fmu} loads, steps and exits normally in the C host with exactly these variables",
            file=sys.stderr,
        )
    return 0


def _model_names_help() -> str:
    from ..models.catalogue import MODEL_NAMES

    return f"subset of {', '.join(MODEL_NAMES)}"


def add_commands(sub) -> None:
    """The parsers of this family's commands."""
    build = sub.add_parser("build", help="build the FMUs (only those whose sources changed)")
    build.add_argument("models", nargs="*", metavar="MODEL", help=LazyHelp(_model_names_help))
    build.add_argument(
        "--out",
        type=Path,
        help=f"output folder (default: {FMU_DIR_HELP}; FMI 3.0: its fmi3 folder, where run --fmi-version 3 finds them)",
    )
    build.add_argument(
        "--fmi-version",
        type=int,
        choices=FMI_VERSIONS,
        default=2,
        help="FMI 2.0 (the default) or 3.0 co-simulation FMUs (docs/fmus.md: which to pick for which tool)",
    )
    build.add_argument("--force", action="store_true", help="rebuild even if up to date")
    build.set_defaults(handler=cmd_build)

    build_fmu = sub.add_parser(
        "build-fmu",
        help="build a pythonfmu slave script (e.g. a plant of yours) into an FMU "
        "with units and the status shim (docs/plants.md)",
    )
    build_fmu.add_argument("script", type=Path, metavar="FILE.py", help="a pythonfmu slave script")
    build_fmu.add_argument("--out", type=Path, help="output folder (default: the script's folder)")
    build_fmu.set_defaults(handler=cmd_build_fmu)

    info = sub.add_parser("info", help="list an FMU's variables with causality, unit, start and description")
    info.add_argument("fmu", type=Path, help="an FMU file")
    info.set_defaults(handler=cmd_info)

    check = sub.add_parser("check-plant", help="check a plant FMU against the plant contract (exit 1 on a violation)")
    check.add_argument("fmu", type=Path, help="the plant FMU (FMI 2.0 co-simulation)")
    check.add_argument(
        "--plant-map",
        action="append",
        default=[],
        metavar="OURS=THEIRS[:UNIT]",
        help="check the FMU through this map (repeatable)",
    )
    check.set_defaults(handler=cmd_check_plant)

    host_env = sub.add_parser("host-env", help="the environment a non-Python FMI host needs for our pythonfmu FMUs")
    host_env.add_argument("fmu", nargs="?", type=Path, help="check that this FMU loads in the C host with it")
    host_env.add_argument("--shell", choices=("sh", "fish", "cmd"), default="sh", help="syntax (default sh)")
    host_env.set_defaults(handler=cmd_host_env)
