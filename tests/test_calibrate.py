"""Calibration: a plant parameter recovered from indices and from a reference trajectory
that a known value produced; the outputs; bad configurations."""

import csv
from pathlib import Path

import pytest
from conftest import REPO, SCENARIOS, assert_one_line_error, run_cli

from fuzzyslip.cosim.errors import FuzzyslipError
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.scenarios import load_scenario
from fuzzyslip.studies.calibrate import FAILED_OBJECTIVE

TRUTH = 0.05  # plant.rolling_resistance that made the targets


@pytest.fixture(scope="module")
def truth_run():
    scenario = load_scenario(SCENARIOS / "paper_case1.toml").with_overrides(
        stop_time=1.0, start_values=[("plant", "rolling_resistance", TRUTH)]
    )
    return run_in_process(scenario)


def config(tmp_path, target: str, stop_time=1.0, maxiter=3, popsize=4, polish_evaluations=8) -> str:
    path = tmp_path / "calibrate.toml"
    path.write_text(f"""
[calibrate]
name = "synthetic"
runner = "in-process"
stop_time = {stop_time}
maxiter = {maxiter}
popsize = {popsize}
polish_evaluations = {polish_evaluations}

[parameters]
"plant.rolling_resistance" = {{ low = 0.01, high = 0.15 }}

[[targets]]
scenario = "{(SCENARIOS / "paper_case1.toml").as_posix()}"
{target}
""")
    return path


def fitted(out):
    text = (out / "calibration.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| plant.rolling_resistance |"))
    return float(row.split("|")[4])


def test_indices_of_a_known_plant_give_its_parameter_back(tmp_path, truth_run):
    indices = truth_run.indices
    target = (
        f"rmse = {{ e_x = {indices['rmse']['e_x']!r}, e_phi = {indices['rmse']['e_phi']!r} }}\n"
        f"max = {{ e_x = {indices['max']['e_x']!r} }}"
    )
    out = tmp_path / "out"
    proc = run_cli("calibrate", config(tmp_path, target), "--out", out, "--workers", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert fitted(out) == pytest.approx(TRUTH, rel=0.02)
    with open(out / "history.csv", newline="") as handle:
        history = list(csv.DictReader(handle))
    stages = {row["stage"] for row in history}
    assert stages == {"global", "polish", "sensitivity"} and len(history) >= 4 * 4
    assert min(float(row["objective"]) for row in history) < 1e-3
    calibrated = load_scenario(out / "paper_case1_calibrated.toml")
    assert calibrated.instances["plant"].start["rolling_resistance"] == pytest.approx(TRUTH, rel=0.02)
    assert calibrated.name == "paper_case1_calibrated" and (out / "objective.png").stat().st_size > 0
    text = (out / "calibration.md").read_text()
    assert "| RMSE e_x |" in text and "Sensitivity" in text
    again = run_cli("calibrate", config(tmp_path, target), "--out", out)
    assert again.returncode == 2 and "--overwrite" in again.stderr


def test_a_reference_trajectory_gives_the_parameter_back(tmp_path, truth_run):
    reference = tmp_path / "reference.csv"
    with reference.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["t", "x", "y", "phi"])
        for k in range(0, len(truth_run.times), 10):
            writer.writerow(
                [repr(float(truth_run.times[k]))]
                + [repr(float(truth_run.signals[f"plant.{v}"][k])) for v in ("x", "y", "phi")]
            )
    out = tmp_path / "out"
    proc = run_cli("calibrate", config(tmp_path, f'reference = "{reference.as_posix()}"'), "--out", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert fitted(out) == pytest.approx(TRUTH, rel=0.02)


def test_the_shipped_paper_calibration_is_valid():
    from fuzzyslip.studies.calibrate import load_calibration

    calibration = load_calibration(REPO / "scenarios" / "calibrate_paper.toml")
    assert set(calibration.parameters) == {"plant.lateral_friction_ratio", "plant.peak_slip"}
    assert [t.indices["rmse"]["e_x"] for t in calibration.targets] == [0.0101, 0.01324]


@pytest.mark.parametrize(
    "target, message",
    [
        ("", "give either indices (paper, rmse, max) or a reference trajectory"),
        ("paper = 3", "targets[0].paper = 3 must be one of [1, 2]"),
        ("rmse = { e_z = 1.0 }", "unknown key 'e_z' in targets[0].rmse"),
        ('reference = "nowhere.csv"', "targets[0].reference: file not found"),
    ],
)
def test_bad_calibrations_are_one_line_errors(tmp_path, target, message):
    assert_one_line_error(
        run_cli("calibrate", config(tmp_path, target), "--out", tmp_path / "out"), message, "calibrate.toml"
    )


def test_a_calibration_goes_on_when_an_evaluation_crashes_its_worker(tmp_path, fmu_dir):
    """Evaluations above level 1 segfault inside an FMU: each counts as failed (the worst
    objective, its cause in history.csv), the worker is replaced and the fit finishes."""
    from crasher import crashing_scenario

    scenario = crashing_scenario(tmp_path)
    path = tmp_path / "calibrate.toml"
    path.write_text(f"""
[calibrate]
name = "crashing"
runner = "fmi"
stop_time = 0.2
maxiter = 1
popsize = 4
polish_evaluations = 2

[parameters]
"crasher.level" = {{ low = 0.0, high = 2.0 }}

[[targets]]
scenario = "{scenario.as_posix()}"
rmse = {{ e_x = 0.001 }}
""")
    out = tmp_path / "out"
    proc = run_cli("calibrate", path, "--out", out, "--workers", "2", env={"FUZZYSLIP_FMU_DIR": str(fmu_dir)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with open(out / "history.csv", newline="") as handle:
        history = list(csv.DictReader(handle))
    crashed = [row for row in history if float(row["crasher.level"]) > 1.0]
    assert crashed and all(row["status"] == "worker died: signal 11 (SIGSEGV)" for row in crashed)
    assert {float(row["objective"]) for row in crashed} == {FAILED_OBJECTIVE}
    assert all(row["status"] == "ok" for row in history if float(row["crasher.level"]) <= 1.0)
    assert "best objective" in proc.stdout


def test_a_reference_longer_than_the_run_is_compared_inside_the_run_only():
    """stop_time cuts the runs, not the reference: its later samples are left out (they were
    once compared with the run's last pose, and a fit ran to its bound)."""
    import numpy as np

    from fuzzyslip.studies.calibrate import Target, target_error

    t = np.linspace(0.0, 10.0, 101)
    reference = {"t": t, "x": 0.1 * t, "y": np.zeros_like(t), "phi": np.zeros_like(t)}
    run = {"t": t[:51], "x": 0.1 * t[:51] + 0.02, "y": np.zeros(51), "phi": np.zeros(51)}  # to 5 s, 2 cm off
    longer = Target(Path("s.toml"), reference=Path("r.csv"), trajectory=reference)
    assert target_error(longer, {}, run) == pytest.approx(0.02**2, rel=1e-12)
    later = {k: v[60:] for k, v in reference.items()}  # 6..10 s: nothing inside the run
    with pytest.raises(FuzzyslipError, match=r"r.csv: no sample of the reference inside the run's t = 0..5 s"):
        target_error(Target(Path("s.toml"), reference=Path("r.csv"), trajectory=later), {}, run)
