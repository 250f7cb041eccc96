"""Shared fixtures: repository paths and a subprocess runner for the CLI."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


def run_cli(*args, cwd=None, timeout=600):
    """Run ``python -m fuzzyslip ARGS`` as a real subprocess."""
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "fuzzyslip", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd or REPO, timeout=timeout, env=env)


@pytest.fixture
def scenario_dir():
    return SCENARIOS


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The five FMUs, built once per test session by the real builder."""
    from fuzzyslip.build import build_fmus
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out
