"""fuzzyslip: the adaptive fuzzy tracking controller of a skid-steered robot with wheel slip, as FMI
co-simulation. `fuzzyslip COMMAND --help` for one command; every command, option and exit code:
docs/cli.md of the source tree (the README lists them too)."""

from __future__ import annotations

import argparse
from importlib import metadata as pkg_metadata

from . import fmus, logs, paper, run, studies


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its errors as one ``error:`` line and exit status 2 like every other user error."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def version() -> str:
    return pkg_metadata.version("fuzzyslip")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="fuzzyslip", description=__doc__)
    parser.add_argument("--version", action="version", version=f"fuzzyslip {version()}")
    parser.add_argument(
        "--debug", action="store_true", help="on an internal error (a bug), print the traceback instead of one line"
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser, metavar="COMMAND")
    for family in (run, logs, studies, paper, fmus):
        family.add_commands(sub)
    return parser
