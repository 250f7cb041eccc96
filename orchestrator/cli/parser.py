"""fuzzyslip: the adaptive fuzzy tracking controller of a skid-steered robot with wheel slip, as FMI
co-simulation. `fuzzyslip COMMAND --help` for one command; every command, option and exit code:
docs/cli.md of the source tree (the README lists them too)."""

from __future__ import annotations

import argparse

from . import fmus, logs, paper, run, studies


class OneLineParser(argparse.ArgumentParser):
    """argparse, with its errors as one ``error:`` line and exit status 2 like every other user error."""

    def error(self, message):
        self.exit(2, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


class _Version(argparse.Action):
    """``--version``: the version is read when asked for (the package metadata takes a while)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from ..version import __version__

        print(f"fuzzyslip {__version__}")  # on stdout, as argparse's own version action
        parser.exit(0)


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="fuzzyslip", description=__doc__)
    parser.add_argument("--version", action=_Version, help="show the version and exit")
    parser.add_argument(
        "--debug", action="store_true", help="on an internal error (a bug), print the traceback instead of one line"
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser, metavar="COMMAND")
    for family in (run, logs, studies, paper, fmus):
        family.add_commands(sub)
    return parser
