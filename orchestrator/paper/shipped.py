"""The scenarios that ship with fuzzyslip: their folder (read by the command line before it
imports anything that runs)."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def shipped_scenarios() -> Path:
    """The folder of the scenarios that come with fuzzyslip (the package ``fuzzyslip.scenarios``:
    ``scenarios/`` in a checkout, inside the installed package otherwise)."""
    spec = importlib.util.find_spec("fuzzyslip.scenarios")
    return Path(next(iter(spec.submodule_search_locations)))
