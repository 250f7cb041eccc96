"""Shared fixtures: repository paths and a subprocess runner for the CLI."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


def run_cli(*args, cwd=None, timeout=600, env=None):
    """Run ``python -m fuzzyslip ARGS`` as a real subprocess (``env``: variables added to ours)."""
    env = {**os.environ, **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "fuzzyslip", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd or REPO,
        timeout=timeout,
        env=env,
    )


def assert_one_line_error(proc, *fragments):
    """A user error of the CLI: exit 2, one stderr line starting ``error:``, naming ``fragments``."""
    assert proc.returncode == 2, proc.stderr + proc.stdout
    assert proc.stderr.startswith("error: "), proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    for fragment in fragments:
        assert fragment in proc.stderr, proc.stderr


@pytest.fixture
def scenario_dir():
    return SCENARIOS


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The five FMUs, built once per test session by the real builder.

    The mutation campaign (benchmarks/mutation_campaign.py) runs the tests once per mutant: it
    builds them once from the same tree into a read-only folder it names in
    ``FUZZYSLIP_TEST_FMUS``."""
    from fuzzyslip.models.build import build_fmus

    if os.environ.get("FUZZYSLIP_TEST_FMUS"):
        return Path(os.environ["FUZZYSLIP_TEST_FMUS"])
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out


# The refusal tests' small systems (tests/crafted.py edits them one place at a time)


@pytest.fixture(scope="session")
def blocks_ssp(tmp_path_factory):
    """Two algebraic blocks (a.y -> b.u, a start value) exported as an SSP archive."""
    from crafted import block_paths, on_blocks

    from fuzzyslip.cosim.scenario_reader import scenario_from_dict
    from fuzzyslip.cosim.ssp import export_ssp
    from fuzzyslip.models.trivial_fmus import algebraic, build_trivial_fmu

    folder = tmp_path_factory.mktemp("ssp")
    for name in ("BlockA", "BlockB"):
        build_trivial_fmu(algebraic(name), folder)
    scenario = scenario_from_dict(on_blocks(folder, a={"start": {"k": 2.0}}), folder / "blocks.toml")
    return export_ssp(scenario, folder / "blocks.ssp", block_paths(folder))


@pytest.fixture(scope="session")
def feedthrough(tmp_path_factory):
    """Two instances of the FMI 3.0 FMU with an input and an output of every type."""
    from crafted import SCENARIO

    from fuzzyslip.cosim.scenario_reader import scenario_from_dict
    from fuzzyslip.models.typed_fmus import FEEDTHROUGH, build_typed_fmu

    folder = tmp_path_factory.mktemp("typed")
    fmu = build_typed_fmu(FEEDTHROUGH, folder)
    data = copy.deepcopy(SCENARIO) | {"instances": {"a": {"fmu": str(fmu)}, "b": {"fmu": str(fmu)}}}
    return folder, scenario_from_dict(data, folder / "typed.toml")


@pytest.fixture(scope="session")
def block_log(tmp_path_factory, blocks_ssp):
    """A real fuzzyslip log of the two blocks (1 s, 100 steps), written by the engine."""
    from crafted import on_blocks

    from fuzzyslip.cosim.execution import RunOptions, run_system
    from fuzzyslip.cosim.scenario_reader import scenario_from_dict
    from fuzzyslip.cosim.system import resolve_fmu_paths

    folder = blocks_ssp.parent
    scenario = scenario_from_dict(on_blocks(folder), folder / "blocks.toml")
    log = tmp_path_factory.mktemp("log") / "blocks.mcap"
    run_system(scenario, resolve_fmu_paths(scenario), RunOptions(log))
    return log


# The files holding the longest tests (the Radau reference run, the parameter box, the
# reproduction rerun) are handed to the pytest-xdist workers first, so that they overlap
# the rest of the suite instead of running alone at its end.
LONG_FILES_FIRST = (
    "test_integrator.py",
    "test_numerics.py",
    "test_report.py",
    "test_misuse.py",
    "test_plant_routes.py",
)


def pytest_collection_modifyitems(items):
    def rank(item):
        name = item.path.name
        return LONG_FILES_FIRST.index(name) if name in LONG_FILES_FIRST else len(LONG_FILES_FIRST)

    items.sort(key=rank)  # stable: the order inside each file is kept
