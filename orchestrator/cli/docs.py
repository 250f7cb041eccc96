"""docs/cli.md, written from the CLI's own parser: every command, every option, the exit codes.

    python -m fuzzyslip.cli.docs > docs/cli.md

A test requires docs/cli.md to be exactly this output, so the page cannot drift from the
commands.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..paper.summary import KEYS
from .common import EXIT_CODES, FMU_DIR_HELP
from .parser import build_parser

INTRO = (
    """# Command line reference

Generated from the parser by `python -m fuzzyslip.cli.docs > docs/cli.md` (a test keeps it
current). `fuzzyslip --help` and `fuzzyslip COMMAND --help` print the same.

Global options (before the command): `--version` prints the version; `--debug` prints the
traceback of an internal error instead of one line.

Scenarios can be named by file, or by the name of a shipped scenario when no such file is
in the current folder: `fuzzyslip run paper_case1` runs the scenario that comes with
fuzzyslip (`scenarios/` in a checkout, inside the package when installed). Our FMUs are
built into and found in one folder whatever the current folder: """
    + FMU_DIR_HELP
    + """
(`--fmu-dir` or `--out` of `build` choose another).
"""
)

OUTRO = """## Exit codes

| code | meaning |
|---|---|"""


def _option_row(action: argparse.Action) -> str:
    flags = ", ".join(f"`{f}`" for f in action.option_strings) if action.option_strings else f"`{action.dest}`"
    if action.metavar and action.option_strings:
        flags += f" `{action.metavar}`"
    elif action.choices and action.option_strings:
        flags += " `{" + ",".join(map(str, action.choices)) + "}`"
    elif action.option_strings and action.nargs != 0:
        flags += f" `{action.dest.upper()}`"
    text = str(action.help or "").replace("|", "\\|").replace("\n", " ")
    default = action.default
    if isinstance(default, Path) and default.is_absolute():  # machine-specific: the help text says it
        default = None
    if default not in (None, False, [], argparse.SUPPRESS) and "default" not in text:
        text += f" (default: `{default}`)"
    if not action.option_strings and action.nargs in ("?", "*"):
        text += " (optional)"
    return f"| {flags} | {text} |"


def render() -> str:
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {choice.dest: choice.help for choice in commands._choices_actions}
    lines = [INTRO, "## Commands", ""]
    lines += [f"- [`{name}`](#{name}): {helps.get(name, '')}" for name in commands.choices]
    for name, sub in commands.choices.items():
        usage = " ".join(sub.format_usage().split())[len("usage: ") :]
        lines += [
            "",
            f"### {name}",
            "",
            helps.get(name, ""),
            "",
            "```",
            usage,
            "```",
            "",
            "| argument | meaning |",
            "|---|---|",
        ]
        lines += [_option_row(a) for a in sub._actions if not isinstance(a, argparse._HelpAction)]
    lines += [
        "",
        "## JSON output",
        "",
        "`run --json` (scenario files and SSP archives) and `metrics --json` print one "
        "object with the same keys: " + ", ".join(f"`{k}`" for k in KEYS) + ". `rmse`, `max` and `samples` "
        "are null for a system without plant and trajectory roles; `log` is null for `--in-process`. `mode` is "
        "`in-process`, `fmi-ssp` (an SSP archive), `fmi3` (every FMU of the run was FMI 3.0) or `fmi`; "
        "`metrics` takes it from the FMUs the log records, so both say the same.",
        "",
    ]
    lines += [OUTRO] + [f"| {code} | {meaning} |" for code, meaning in EXIT_CODES]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(render(), end="")
