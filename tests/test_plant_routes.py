"""The three routes of docs/plants.md, run exactly as the page writes them.

Every bash block line of docs/plants.md runs here (``fuzzyslip ...`` as
``python -m fuzzyslip ...``) in a workspace laid out like the repository (its scenarios/,
a copy of examples/, this session's built FMUs); the Python and TOML blocks must be the example
files' own text.
"""

import json
import re
import shlex
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO, run_cli

from fuzzyslip.cosim.log_reader import read_log, read_log_metadata
from fuzzyslip.paper.log_indices import indices_from_log

DOC = REPO / "docs" / "plants.md"


def blocks(kind: str) -> list[str]:
    return re.findall(rf"```{kind}\n(.*?)```", DOC.read_text(), re.S)


@pytest.fixture(scope="module")
def workspace(tmp_path_factory, fmu_dir):
    """A folder laid out like the repository root; every documented command ran in it."""
    root = tmp_path_factory.mktemp("plant_routes")
    (root / "scenarios").symlink_to(REPO / "scenarios")
    # a copy, not a link: the example scenario names its FMU as ../build/examples/...,
    # which through a link would resolve into the repository
    shutil.copytree(REPO / "examples", root / "examples")
    (root / "build").mkdir()
    (root / "build" / "fmus").symlink_to(fmu_dir)
    for block in blocks("bash"):
        for line in block.strip().splitlines():
            args = shlex.split(line)
            if args[0] == "fuzzyslip":
                proc = run_cli(*args[1:], cwd=root)
            else:
                assert args[:3] == ["python", "-m", "pythonfmu"], line
                proc = subprocess.run([sys.executable, *args[1:]], cwd=root, capture_output=True, text=True)
            assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return root


def test_code_blocks_are_the_example_files():
    (python,) = blocks("python")
    assert python.strip() in (REPO / "examples" / "unicycle_plant.py").read_text()
    (toml,) = blocks("toml")
    assert toml.strip() in (REPO / "examples" / "foreign_unicycle_case1.toml").read_text()


def test_route_1_the_written_plant_has_units_and_runs_the_paper_case(workspace):
    proc = run_cli("info", workspace / "build" / "examples" / "UnicyclePlant.fmu")
    assert "kg.m2" in proc.stdout and "N.m" in proc.stdout
    indices = indices_from_log(workspace / "out" / "unicycle_case1.mcap")
    assert indices["samples"] == 23000 and indices["max"]["e_x"] < 0.05


def test_route_2_the_foreign_plant_tracks_as_the_si_one(workspace):
    si = indices_from_log(workspace / "out" / "unicycle_case1.mcap")
    for log in ("foreign_case1.mcap", "foreign_scenario.mcap"):
        foreign = indices_from_log(workspace / "out" / log)
        for kind in ("rmse", "max"):
            for name, value in si[kind].items():
                assert foreign[kind][name] == pytest.approx(value, rel=1e-9), (log, kind, name)
    recorded = read_log_metadata(workspace / "out" / "foreign_case1.mcap")["fuzzyslip.variable_map"]
    assert json.loads(recorded["plant"])["x"] == {"variable": "PosX", "factor": 0.001, "offset": 0.0, "unit": "m"}
    # read back: the FMU's own signals in its units, and beside them the contract's names in ours
    data = read_log(workspace / "out" / "foreign_case1.mcap", instances=["plant"])
    assert (data.units["plant.PosX"], data.units["plant.x"], data.units["plant.phi"]) == ("mm", "m", "rad")
    np.testing.assert_array_equal(data.signals["plant.x"], 0.001 * data.signals["plant.PosX"])
    assert data.signals["plant.x"][-1] > 0.5  # the robot moved: the values compared are not zeros


def test_route_3_compare_plants_writes_the_table_and_the_figure(workspace):
    out = workspace / "out" / "compare_plants"
    summary = (out / "summary.md").read_text()
    rows = [line for line in summary.splitlines() if line.startswith("| ") and not line.startswith("| plant")]
    assert [r.split("|")[1].strip() for r in rows] == [
        "RobotPlant",
        "ReducedPlant",
        "IdealPlant",
        "NativePlant",
        "UnicyclePlant",
    ]
    assert all(float(cell) > 0 for r in rows for cell in r.split("|")[2:8])
    assert "rolling_resistance" in summary  # what the unicycle swap left out is said
    image = (out / "compare_plants.png").read_bytes()
    assert image[:8] == b"\x89PNG\r\n\x1a\n" and len(image) > 20_000


MAP = [
    "tau_left=TorqueL:N.m",
    "tau_right=TorqueR:N.m",
    "x=PosX:mm",
    "y=PosY:mm",
    "phi=Heading:deg",
    "v_meas=Speed:mm/s",
    "omega_meas=YawRate:deg/s",
]


@pytest.mark.parametrize(
    "change, message",
    [
        ("foo=PosX", "--plant-map foo=PosX: 'foo' is not a plant contract variable"),
        ("x=Nope:mm", "--plant-map x=Nope:mm: ForeignUnicycle.fmu has no variable 'Nope'"),
        ("v_x=PosX:mm", "--plant-map v_x=PosX:mm: ForeignUnicycle.fmu variable 'PosX' is already mapped to 'x'"),
        ("+x=PosY:mm", "'x' is mapped twice"),
        ("x=TorqueL", "--plant-map x=TorqueL: 'TorqueL' is an input of ForeignUnicycle.fmu, but 'x' is an output"),
        ("x=PosX:parsecz", "--plant-map x=PosX:parsecz: unknown unit 'parsecz'"),
        ("x=PosX:s", "--plant-map x=PosX:s: unit 's' of 'PosX' is not compatible with 'm' of 'x'"),
        ("xPosX", "--plant-map xPosX: must read OURS=THEIRS[:UNIT]"),
    ],
)
def test_every_map_mistake_is_one_line_naming_the_entry(workspace, change, message):
    """``change`` replaces the entry of its OURS in a good map (``+``: is added to it)."""
    log = workspace / "out" / "never.mcap"
    ours = change.lstrip("+").split("=")[0]
    entries = [m for m in MAP if change.startswith("+") or m.split("=")[0] != ours] + [change.lstrip("+")]
    if change == "xPosX":
        entries = [m for m in MAP if not m.startswith("x=")] + [change]
    proc = run_cli(
        "run",
        "scenarios/paper_case1.toml",
        "--plant",
        "build/examples/ForeignUnicycle.fmu",
        *[a for m in entries for a in ("--plant-map", m)],
        "--log",
        log,
        cwd=workspace,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --plant-map ") and message in lines[0], lines
    assert not log.exists()


def test_a_variable_without_any_unit_is_taken_in_the_contract_unit_with_a_warning(workspace):
    proc = run_cli(
        "check-plant",
        "build/examples/ForeignUnicycle.fmu",
        *[a for m in ["tau_left=TorqueL"] + MAP[1:] for a in ("--plant-map", m)],
        cwd=workspace,
    )
    assert proc.returncode == 0, proc.stderr
    assert "warning: --plant-map tau_left=TorqueL: 'TorqueL' declares no unit" in proc.stderr


@pytest.mark.parametrize(
    "text, message",
    [
        (None, "slave script not found"),
        ("print('hello')\n", "has no line 'class <Name>(Fmi2Slave):'"),
        (
            "from fuzzyslip_models.slave import PlantSlave as Fmi2Slave, Signal\n\n\nclass Odd(Fmi2Slave):\n"
            "    signals = (Signal('x', 'output', 'furlongz', 'position'),)\n\n"
            "    def do_step(self, t, h):\n        return True\n",
            "variable 'x': unknown unit 'furlongz'",
        ),
        (
            "raise RuntimeError('boom')\nclass Odd(Fmi2Slave):\n    pass\n",
            "importing the slave script failed: RuntimeError: boom",
        ),
    ],
)
def test_build_fmu_bad_input(tmp_path, text, message):
    script = tmp_path / "odd_plant.py"
    if text is not None:
        script.write_text(text)
    proc = run_cli("build-fmu", script, "--out", tmp_path)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not list(tmp_path.glob("*.fmu"))
