"""The ``fuzzyslip`` command: :func:`main` dispatches to one module per command family
(:mod:`.run`, :mod:`.logs`, :mod:`.studies`, :mod:`.paper`, :mod:`.fmus`; the parser in :mod:`.parser`)."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

from ..cosim.errors import FuzzyslipError, RunStopped
from .common import EXIT_CODES
from .parser import build_parser

__all__ = ["EXIT_CODES", "build_parser", "console_main", "main"]


def _terminate_as_interrupt(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    # SIGTERM ends a run like Ctrl-C: the log is finished with its summary.
    signal.signal(signal.SIGTERM, _terminate_as_interrupt)
    try:
        return args.handler(args)
    except RunStopped as exc:  # an FMU ended the run early: not an error of the input
        print(f"stopped: {exc} (the log holds every point before)", file=sys.stderr)
        return exc.exit_code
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
        print(
            f"error: internal error {type(exc).__name__}: {exc} (at {location}); this is a bug of fuzzyslip: "
            f"rerun as fuzzyslip --debug {args.command} ... for the traceback and please report it",
            file=sys.stderr,
        )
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
