"""Bad input suite: every case exits 2 with one line naming the file, field, instance or variable."""

import os
import re
import subprocess
import sys
import zipfile

import pytest
from conftest import REPO, SCENARIOS, assert_one_line_error

BASE = (SCENARIOS / "paper_case1.toml").read_text()

# (id, old text, new text, fragment of the one-line error)
SCENARIO_CASES = [
    ("malformed-toml", "\n[run]\n", "\n[run\n", "invalid TOML"),
    (
        "unknown-top-key",
        'name = "paper_case1"',
        'name = "paper_case1"\nnmae = "x"',
        "unknown key 'nmae' in the scenario (did you mean 'name'?)",
    ),
    ("unknown-run-key", "step = 0.001", "step = 0.001\nstpe = 1", "unknown key 'stpe' in [run] (did you mean 'step'?)"),
    (
        "unknown-instance-key",
        'model = "RobotPlant"',
        'model = "RobotPlant"\nrol = "plant"',
        "unknown key 'rol' in [instances.plant] (did you mean 'role'?)",
    ),
    (
        "unknown-event-key",
        'action = "bias"',
        'action = "bias"\nvalu = 1.0',
        "unknown key 'valu' in events[0] (did you mean 'value'?)",
    ),
    ("wrong-type-step", "step = 0.001", 'step = "fast"', "[run].step must be of type float"),
    ("wrong-type-start", 'start = { shape = "paper" }', "start = { shape = 1 }", "shape is String, got 1"),
    ("missing-fmu-path", 'model = "RobotPlant"', 'fmu = "nowhere/Plant.fmu"', "[instances.plant].fmu: file not found"),
    ("unknown-variable", '"plant.x -> kinematic.x"', '"plant.xpos -> kinematic.x"', "has no variable 'xpos'"),
    ("output-to-output", '"plant.x -> kinematic.x"', '"plant.x -> kinematic.e_x"', "'kinematic.e_x' is an output"),
    ("input-to-input", '"plant.x -> kinematic.x"', '"fuzzy.v_meas -> kinematic.x"', "'fuzzy.v_meas' is an input"),
    (
        "driven-twice",
        '"plant.x -> kinematic.x"',
        '"plant.x -> kinematic.x",\n    "plant.y -> kinematic.x"',
        "input 'kinematic.x' is driven twice",
    ),
    ("unit-mismatch", '"plant.x -> kinematic.x"', '"plant.v_x -> kinematic.x"', "units differ ('m/s' -> 'm')"),
    ("negative-step", "step = 0.001", "step = -0.001", "step must be > 0"),
    ("zero-step", "step = 0.001", "step = 0.0", "step must be > 0"),
    ("stop-before-start", "start_time = 0.0", "start_time = 30.0", "must be after start_time"),
    ("event-before-start", "time = 12.0", "time = -1.0", "events[0].time = -1.0 lies before the run's start (0.0 s)"),
    ("event-time-nan", "time = 12.0", "time = nan", "events[0].time must be a finite number, got nan"),
    (
        "event-on-output",
        'variable = "plant.rolling_resistance"',
        'variable = "plant.x"',
        "not an input or tunable parameter",
    ),
    ("nan-parameter", "start = { k_F = 10.0, k_L = 15.0, k_o = 5.0 }", "start = { k_F = nan }", "k_F must be finite"),
    ("inf-parameter", "start = { k_F = 10.0, k_L = 15.0, k_o = 5.0 }", "start = { k_L = inf }", "k_L must be finite"),
    ("zero-decimation", "[report]", "[logging]\ndecimation = 0\n\n[report]", "decimation must be >= 1"),
    ("negative-decimation", "[report]", "[logging]\ndecimation = -5\n\n[report]", "decimation must be >= 1"),
    (
        "log-precision",
        "[report]",
        '[logging]\nprecision = "half"\n\n[report]',
        "[logging].precision must be one of single, double, got 'half'",
    ),
    (
        "log-exact-pattern",
        "[report]",
        '[logging]\nexact = ["e_x"]\n\n[report]',
        "[logging].exact entry 'e_x' must read 'instance.variable'",
    ),
    (
        "bad-connection-syntax",
        '"plant.x -> kinematic.x"',
        '"plant.x kinematic.x"',
        "must read 'instance.variable -> instance.variable'",
    ),
    ("unknown-model", 'model = "RobotPlant"', 'model = "RobotPlan"', "did you mean 'RobotPlant'"),
    ("bad-algorithm", 'algorithm = "gauss-seidel"', 'algorithm = "euler"', "must be one of gauss-seidel, jacobi"),
    (
        "invalid-parameter-value",
        "start = { k_F = 10.0, k_L = 15.0, k_o = 5.0 }",
        "start = { k_o = -5.0 }",
        "parameter 'k_o' = -5.0 is invalid",
    ),
    ("bad-timeout", "step = 0.001", "step = 0.001\nstep_timeout = 0.0", "step_timeout must be > 0"),
]


def cli(*args, cwd=REPO, env=None):
    return subprocess.run(
        [sys.executable, "-m", "fuzzyslip", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=120,
    )


@pytest.mark.parametrize("case, old, new, fragment", SCENARIO_CASES, ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario(tmp_path, fmu_dir, case, old, new, fragment):
    assert old in BASE, case
    path = tmp_path / f"{case}.toml"
    path.write_text(BASE.replace(old, new, 1))
    proc = cli("run", path, "--fmu-dir", fmu_dir, "--log", tmp_path / "x.mcap", "--stop-time", "0.01")
    needs_file = fragment not in ("parameter 'k_o' = -5.0 is invalid",)
    assert_one_line_error(proc, fragment, path.name if needs_file else "instance 'kinematic'")


def plant_fmu_variant(tmp_path, fmu_dir, name, edit_xml=None, drop=None, extra=None):
    """A copy of RobotPlant.fmu with its model description edited or members dropped / added."""
    out = tmp_path / name
    with zipfile.ZipFile(fmu_dir / "RobotPlant.fmu") as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            if drop and item.filename.startswith(drop):
                continue
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml" and edit_xml:
                data = edit_xml(data.decode()).encode()
            dst.writestr(item, data)
        for member, data in (extra or {}).items():
            dst.writestr(member, data)
    return out


def scenario_with_plant_fmu(tmp_path, fmu_file):
    path = tmp_path / "with_fmu.toml"
    path.write_text(BASE.replace('model = "RobotPlant"', f'fmu = "{fmu_file.name}"', 1))
    return path


FMU_CASES = {
    "not-a-zip": (
        lambda tmp, fmus: (tmp / "junk.fmu").write_text("hello") and tmp / "junk.fmu",
        "not an FMU (not a readable zip archive: File is not a zip file)",
    ),
    "no-model-description": (
        lambda tmp, fmus: plant_fmu_variant(tmp, fmus, "nomd.fmu", drop="modelDescription"),
        "not an FMU (no modelDescription.xml in the archive)",
    ),
    "broken-model-description": (
        lambda tmp, fmus: plant_fmu_variant(tmp, fmus, "broken.fmu", edit_xml=lambda x: x[: len(x) // 2]),
        "modelDescription.xml is not well-formed XML",
    ),
    "fmi-1": (
        lambda tmp, fmus: plant_fmu_variant(
            tmp, fmus, "fmi1.fmu", edit_xml=lambda x: x.replace('fmiVersion="2.0"', 'fmiVersion="1.0"', 1)
        ),
        "FMI version 1.0; fuzzyslip runs FMI 2.0 and 3.0 co-simulation FMUs",
    ),
    "model-exchange-only": (
        lambda tmp, fmus: plant_fmu_variant(
            tmp, fmus, "me.fmu", edit_xml=lambda x: x.replace("<CoSimulation", "<ModelExchange", 1)
        ),
        "its binary lacks fmi2CompletedIntegratorStep, which its Model Exchange interface needs",
    ),
    "other-platform": (
        lambda tmp, fmus: plant_fmu_variant(tmp, fmus, "win.fmu", drop="binaries/linux64"),
        "no binary for this platform (linux64); the FMU has win64",
    ),
    "zip-slip": (
        lambda tmp, fmus: plant_fmu_variant(tmp, fmus, "slip.fmu", extra={"../evil.txt": "x"}),
        "refused to extract '../evil.txt'",
    ),
    "absolute-path-member": (
        lambda tmp, fmus: plant_fmu_variant(tmp, fmus, "abs.fmu", extra={"/tmp/evil_abs.txt": "x"}),
        "refused to extract '/tmp/evil_abs.txt'",
    ),
}


@pytest.mark.parametrize("case", sorted(FMU_CASES))
def test_bad_fmu(tmp_path, fmu_dir, case):
    make, fragment = FMU_CASES[case]
    fmu = make(tmp_path, fmu_dir)
    work = tmp_path / "tmp"
    work.mkdir()
    proc = cli(
        "run",
        scenario_with_plant_fmu(tmp_path, fmu),
        "--fmu-dir",
        fmu_dir,
        "--log",
        tmp_path / "x.mcap",
        env=dict(os.environ, TMPDIR=str(work)),
    )
    assert_one_line_error(proc, fragment, fmu.name)
    assert not (work / "evil.txt").exists() and not (tmp_path / "evil.txt").exists()
    assert list(work.iterdir()) == []  # extraction folder removed


def test_suite_counts():
    """docs/reliability.md's counts of this suite are its real counts."""
    text = (REPO / "docs" / "reliability.md").read_text()
    total = int(re.search(r"## The bad-input suite \((\d+) cases\)", text).group(1))
    scenario_cases = int(re.search(r"^(\d+) scenario mistakes:", text, re.M).group(1))
    fmu_cases = int(re.search(r"^(\d+) bad FMUs:", text, re.M).group(1))
    assert (scenario_cases, fmu_cases, total) == (
        len(SCENARIO_CASES),
        len(FMU_CASES),
        len(SCENARIO_CASES) + len(FMU_CASES),
    )
