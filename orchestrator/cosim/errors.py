"""The one error type of fuzzyslip: a one-line message naming the place and the fix."""
from __future__ import annotations

import difflib


class FuzzyslipError(Exception):
    """Raised for every user-facing failure; the CLI prints it as ``error: <message>``.

    ``exit_code`` is the CLI's exit status: 2 for wrong input (the default), 3 for a run or
    log that did not complete (a step timeout, an incomplete log read with ``--strict``), 4
    for a run an FMU ended early (:class:`RunStopped`).
    """

    def __init__(self, message: str, exit_code: int = 2):
        super().__init__(message)
        self.exit_code = exit_code


class RunStopped(FuzzyslipError):
    """An FMU ended the run before its stop time: a step it could not complete (discard) or
    its request to end the simulation (FMI 3.0 ``terminateSimulation``, FMI 2.0
    ``fmi2Terminated``). Every point before ``time`` is complete and logged; exit code 4."""

    def __init__(self, message: str, time: float):
        super().__init__(message, exit_code=4)
        self.time = time


def close_match_hint(word: str, candidates) -> str:
    """``" (did you mean 'x'?)"`` for the closest candidate, or ``""``."""
    candidates = list(candidates)
    same_letters = [c for c in candidates if c.lower() == word.lower()]
    match = same_letters or difflib.get_close_matches(word, candidates, n=1, cutoff=0.6)
    return f" (did you mean '{match[0]}'?)" if match else ""
