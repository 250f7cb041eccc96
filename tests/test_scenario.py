"""Scenario validation: every mistake is one line naming the file, the place and the fix."""

import pytest
from conftest import SCENARIOS, assert_one_line_error, run_cli

from fuzzyslip import FuzzyslipError
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.scenarios import load_scenario

BASE = (SCENARIOS / "paper_case1.toml").read_text()


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "old, new, fragment",
    [
        ("stop_time = 23.0", "stop_tme = 23.0", "unknown key 'stop_tme' in [run] (did you mean 'stop_time'?)"),
        ("step = 0.001", "step = -0.001", "step must be > 0"),
        ("stop_time = 23.0", "stop_time = 0.0", "must be after start_time"),
        ("step = 0.001", "step = 0.0007", "whole number of steps"),
        ('algorithm = "gauss-seidel"', 'algorithm = "gauss-siedel"', "did you mean 'gauss-seidel'"),
        (
            '"trajectory.x_d -> kinematic.x_d"',
            '"trajectory.x_d => kinematic.x_d"',
            "must read 'instance.variable -> instance.variable'",
        ),
        ('"trajectory.x_d -> kinematic.x_d"', '"trajectori.x_d -> kinematic.x_d"', "did you mean 'trajectory'"),
        ("time = 12.0", "time = -0.5", "lies before the run's start"),
        ('action = "bias"', 'action = "offset"', "must be one of set, bias, ramp"),
        ("[report]\npaper_case = 1", "[report]\npaper_case = 1\ncase = 2", "unknown key 'case' in [report]"),
        ("[report]\npaper_case = 1", "[logging]\ndecimation = 0\n[report]\npaper_case = 1", "decimation must be >= 1"),
        ("stop_time = 23.0", 'stop_time = "23"', "stop_time must be of type float"),
        ('model = "RobotPlant"', 'model = "RobotPlant"\nfmu = "x.fmu"', "exactly one of 'model'"),
        ('"plant.x -> kinematic.x"', '"plant.x -> kinematic.x",\n    "plant.y -> kinematic.x"', "driven twice"),
        ('model = "RobotPlant"', 'model = "RobotPlnt"', "did you mean 'RobotPlant'"),
        (
            'model = "KinematicController"',
            'model = "KinematicController"\nstep = 0.0025',
            "[instances.kinematic].step = 0.0025 s is not a whole multiple of [run].step = 0.001 s",
        ),
        (
            'model = "KinematicController"',
            'model = "KinematicController"\nstep = 0.007',
            "[instances.kinematic].step = 0.007 s does not divide the run",
        ),
    ],
)
def test_bad_scenarios(tmp_path, old, new, fragment):
    assert old in BASE
    with pytest.raises(FuzzyslipError) as info:
        load_scenario(write(tmp_path, BASE.replace(old, new, 1)))
    message = str(info.value)
    assert fragment in message
    assert "s.toml" in message and "\n" not in message


@pytest.mark.parametrize(
    "old, new, fragment",
    [
        ('"plant.x -> kinematic.x"', '"plant.xx -> kinematic.x"', "has no variable 'xx' (did you mean 'x'?)"),
        ('"plant.x -> kinematic.x"', '"kinematic.v_cmd -> plant.x"', "a connection must go from an output to an input"),
        ('start = { shape = "paper" }', 'start = { shap = "paper" }', "has no variable 'shap' (did you mean 'shape'?)"),
        ('start = { shape = "paper" }', "start = { shape = 3 }", "shape is String, got 3"),
        ('start = { shape = "paper" }', "start = { x_d = 3.0 }", "only parameters and inputs take start values"),
        ('variable = "plant.rolling_resistance"', 'variable = "plant.x"', "not an input or tunable parameter"),
        (
            'variable = "plant.rolling_resistance"',
            'variable = "plant.mass_platform"',
            "not an input or tunable parameter",
        ),
        (
            "start = { k_F = 10.0, k_L = 15.0, k_o = 5.0 }",
            "start = { k_F = -10.0 }",
            "parameter 'k_F' = -10.0 is invalid",
        ),
    ],
)
def test_bad_systems(tmp_path, old, new, fragment):
    assert old in BASE
    scenario = load_scenario(write(tmp_path, BASE.replace(old, new, 1))).with_overrides(stop_time=0.01)
    with pytest.raises(FuzzyslipError) as info:
        run_in_process(scenario)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_cli_reports_one_line_and_exit_code(tmp_path):
    proc = run_cli("run", write(tmp_path, "this is = = not toml"), "--in-process")
    assert_one_line_error(proc, "invalid TOML")
    proc = run_cli("run", tmp_path / "missing.toml", "--in-process")
    assert proc.returncode == 2 and "scenario file not found" in proc.stderr


def test_ramp_and_set_events(tmp_path):
    text = BASE.replace('action = "bias"\nvalue = 0.03', 'action = "ramp"\nvalue = 0.09\nduration = 1.0')
    text = text.replace("time = 12.0", "time = 0.5")
    scenario = load_scenario(write(tmp_path, text)).with_overrides(stop_time=2.0)
    f_r = run_in_process(scenario).signals["plant.rolling_resistance_active"]
    # row k holds the value in force during the step ending at t_k = k h
    assert f_r[500] == pytest.approx(0.03)
    assert f_r[1001] == pytest.approx(0.06, abs=1e-4)
    assert f_r[1600] == pytest.approx(0.09)


def test_a_scenario_naming_the_native_twins_gets_their_originals_roles(tmp_path):
    """The twins play their Python models' roles, so the quality indices need no role keys."""
    text = "\n".join(line for line in BASE.splitlines() if not line.startswith("role ="))
    for model in ("ReferenceTrajectory", "KinematicController", "AdaptiveFuzzyController", "RobotPlant"):
        text = text.replace(f'model = "{model}"', f'model = "Native{model.replace("Robot", "")}"')
    assert "role =" not in text and 'model = "NativeReferenceTrajectory"' in text and 'model = "NativePlant"' in text
    scenario = load_scenario(write(tmp_path, text))
    assert (scenario.role("plant"), scenario.role("trajectory")) == ("plant", "trajectory")
