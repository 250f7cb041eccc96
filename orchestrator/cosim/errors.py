"""The one error type of fuzzyslip: a one-line message naming the place and the fix."""

from __future__ import annotations

import difflib
import os

# What went wrong, for scripts (``FuzzyslipError.category``), and the CLI's exit status for it.
EXIT_CODES = {
    "input": 2,  # a wrong file, option, key, name, value: nothing (more) ran
    "fmu": 2,  # an FMU answered error or fatal, failed to load or produced a non-finite output
    "incomplete": 3,  # a run or log that did not complete (an incomplete log read strictly)
    "timeout": 3,  # a communication step took longer than [run].step_timeout
    "loop": 3,  # an algebraic loop that did not converge, or whose values diverged
    "stopped": 4,  # an FMU ended the run early (discard, terminateSimulation): RunStopped
}


class FuzzyslipError(Exception):
    """Raised for every user-facing failure; the CLI prints it as ``error: <message>``.

    Parameters
    ----------
    message : str
        One line naming the place (file, key, option, instance, time) and, where there is one, the fix.
    category : str
        What kind of failure it is, one of :data:`EXIT_CODES`: ``"input"`` (the default),
        ``"fmu"``, ``"incomplete"``, ``"timeout"``, ``"loop"``, ``"stopped"``.

    Attributes
    ----------
    category : str
        As given; scripts branch on it instead of on the message.
    exit_code : int
        The CLI's exit status for the category: 2 (input, FMU failure), 3 (incomplete, timeout,
        loop), 4 (stopped).
    """

    def __init__(self, message: str, category: str = "input"):
        if category not in EXIT_CODES:
            raise ValueError(f"unknown error category {category!r}; one of {', '.join(EXIT_CODES)}")
        super().__init__(message)
        self.category = category
        self.exit_code = EXIT_CODES[category]


class RunStopped(FuzzyslipError):
    """An FMU ended the run before its stop time: a step it could not complete (discard) or
    its request to end the simulation (FMI 3.0 ``terminateSimulation``, FMI 2.0
    ``fmi2Terminated``). Every point before ``time`` is complete and logged; category
    ``"stopped"``, exit code 4."""

    def __init__(self, message: str, time: float):
        super().__init__(message, category="stopped")
        self.time = time


def close_match_hint(word: str, candidates) -> str:
    """``" (did you mean 'x'?)"`` for the closest candidate, or ``""``. Equally close candidates
    are told apart by the longer common start (``rol`` -> ``role``, not ``rtol``)."""
    candidates = list(candidates)
    same_letters = [c for c in candidates if c.lower() == word.lower()]
    if same_letters:
        return f" (did you mean '{same_letters[0]}'?)"

    def closeness(candidate: str) -> tuple:
        ratio = difflib.SequenceMatcher(None, word, candidate).ratio()
        return ratio, len(os.path.commonprefix([word, candidate]))

    scored = [(closeness(c), c) for c in candidates]
    close = [item for item in scored if item[0][0] >= 0.6]
    return f" (did you mean '{max(close, key=lambda item: item[0])[1]}'?)" if close else ""


def folder_failure(exc: OSError) -> str:
    """Why a folder could not be made, in words: mkdir says "File exists" or "Not a directory" when
    a file stands where a folder of the path should be."""
    if isinstance(exc, (FileExistsError, NotADirectoryError)):
        return "a part of its folder is a file"
    return exc.strerror or str(exc)
