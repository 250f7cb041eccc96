"""FuzzySlipController: the paper's controller as one native FMU. The two-FMU loop (controller +
plant) equals the four-FMU Gauss-Seidel run of the native twins; the external reference fed by
our trajectory FMU equals it too; FMI 3.0 and SSP; bad input."""

import json

import numpy as np
import pytest
from conftest import SCENARIOS, assert_one_line_error, run_cli

from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.models.controller import REFERENCE, REFERENCE_OUTPUTS
from fuzzyslip.paper.scenarios import load_scenario

PLANT_SIGNALS = ("plant.x", "plant.y", "plant.phi", "plant.v_meas", "plant.omega_meas", "plant.slip_long_1")


def run_json(tmp_path, label, *args):
    proc = run_cli("run", *args, "--log", tmp_path / f"{label}.mcap", "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout), read_log(tmp_path / f"{label}.mcap")


def assert_same_run(one, other, indices_rtol):
    (indices, log), (their_indices, their_log) = one, other
    for kind in ("rmse", "max"):
        for name, value in their_indices[kind].items():
            assert indices[kind][name] == pytest.approx(value, rel=indices_rtol, abs=0), (kind, name)
    for signal in PLANT_SIGNALS:
        np.testing.assert_allclose(log.signals[signal], their_log.signals[signal], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("case", (1, 2))
def test_the_controller_fmu_and_the_plant_equal_the_four_native_fmus(tmp_path, fmu_dir, case):
    composed = run_json(tmp_path, "composed", SCENARIOS / f"paper_case{case}_controller.toml", "--fmu-dir", fmu_dir)
    four = run_json(tmp_path, "four", f"paper_case{case}", "--native", "--fmu-dir", fmu_dir)
    assert_same_run(composed, four, indices_rtol=1e-9)
    assert composed[0]["samples"] == 23000 and composed[0]["paper_case"] == case
    log, their_log = composed[1], four[1]
    np.testing.assert_allclose(log.signals["controller.tau_left"], their_log.signals["fuzzy.tau_left"], rtol=1e-12)
    np.testing.assert_allclose(log.signals["controller.x_ref"], their_log.signals["trajectory.x_d"], rtol=1e-12)


EXTERNAL = """
name = "external_reference"
connections = [{connections}]
[run]
stop_time = 23.0
step = 0.001
order = ["path", "controller", "plant"]
[instances.path]
model = "NativeReferenceTrajectory"
role = "trajectory"
start = {{ shape = "paper" }}
[instances.controller]
model = "FuzzySlipController"
start = {{ reference = "external", kinematic_k_F = 10.0, kinematic_k_L = 15.0, kinematic_k_o = 5.0 }}
[instances.plant]
model = "NativePlant"
[[events]]
time = 12.0
variable = "plant.rolling_resistance"
action = "bias"
value = 0.03
"""
LOOP = [
    "plant.x -> controller.x",
    "plant.y -> controller.y",
    "plant.phi -> controller.phi",
    "plant.v_meas -> controller.v_meas",
    "plant.omega_meas -> controller.omega_meas",
    "controller.tau_left -> plant.tau_left",
    "controller.tau_right -> plant.tau_right",
]


def external_scenario(tmp_path, references=REFERENCE):
    links = LOOP + [f"path.{name} -> controller.{name}" for name in references]
    path = tmp_path / "external.toml"
    path.write_text(EXTERNAL.format(connections=", ".join(f'"{link}"' for link in links)))
    return path


def test_the_external_reference_fed_by_our_trajectory_fmu_equals_the_internal_one(tmp_path, fmu_dir):
    external = run_json(tmp_path, "external", external_scenario(tmp_path), "--fmu-dir", fmu_dir)
    internal = run_json(tmp_path, "internal", SCENARIOS / "paper_case1_controller.toml", "--fmu-dir", fmu_dir)
    assert_same_run(external, internal, indices_rtol=1e-9)
    for name, ours in REFERENCE_OUTPUTS.items():  # the reference tracked is the one fed in
        np.testing.assert_array_equal(external[1].signals[f"controller.{ours}"], external[1].signals[f"path.{name}"])


def test_an_external_reference_left_unconnected_is_named(tmp_path, fmu_dir):
    proc = run_cli(
        "run", external_scenario(tmp_path, REFERENCE[:3]), "--fmu-dir", fmu_dir, "--log", tmp_path / "x.mcap"
    )
    assert_one_line_error(
        proc, "instance 'controller' (FuzzySlipController): reference = external", "v_d, omega_d are not connected"
    )


def test_a_parameter_out_of_range_names_the_prefixed_parameter(tmp_path, fmu_dir):
    proc = run_cli(
        "run",
        SCENARIOS / "paper_case1_controller.toml",
        "--set",
        "controller.kinematic_k_F=-1",
        "--fmu-dir",
        fmu_dir,
        "--log",
        tmp_path / "x.mcap",
    )
    assert_one_line_error(
        proc, "fmi2EnterInitializationMode returned error", "parameter 'kinematic_k_F' = -1 is invalid: must be >= 0"
    )


def test_fmi3_and_ssp_run_the_controller_like_fmi2(tmp_path, fmu_dir):
    scenario = SCENARIOS / "paper_case1_controller.toml"
    fmi2 = run_json(tmp_path, "fmi2", scenario, "--stop-time", "2", "--fmu-dir", fmu_dir)
    fmi3 = run_json(tmp_path, "fmi3", scenario, "--stop-time", "2", "--fmu-dir", fmu_dir, "--fmi-version", "3")
    assert_same_run(fmi3, fmi2, indices_rtol=1e-12)
    archive = tmp_path / "controller.ssp"
    assert run_cli("export-ssp", scenario, archive, "--fmu-dir", fmu_dir).returncode == 0
    ssp = run_json(tmp_path, "ssp", archive, "--stop-time", "2")
    assert_same_run(ssp, fmi2, indices_rtol=1e-12)


def test_the_shipped_controller_scenarios_load_with_their_roles():
    for case in (1, 2):
        scenario = load_scenario(f"paper_case{case}_controller")
        assert (scenario.role("plant"), scenario.role("trajectory")) == ("plant", "controller")


def test_the_in_process_oracle_says_the_controller_fmu_is_native():
    proc = run_cli("run", "paper_case1_controller", "--in-process", "--stop-time", "0.1")
    assert_one_line_error(
        proc, "[instances.controller].model = 'FuzzySlipController' is a native C model", "drop --in-process"
    )
