"""Our FMUs: valid, self-describing, stateful and standalone (real pythonfmu + fmpy)."""

import numpy as np
import pytest
from conftest import SCENARIOS, run_cli
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from fuzzyslip import FuzzyslipError
from fuzzyslip.cosim.fmu import FmuInstance
from fuzzyslip.models.build import build_fmus, source_digest
from fuzzyslip.models.catalogue import MODEL_NAMES, model_variables
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.scenarios import load_scenario, with_plant


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_fmpy_validate_reports_no_problems(fmu_dir, model):
    assert validate_fmu(str(fmu_dir / f"{model}.fmu")) == []


@pytest.mark.parametrize("fmi_version", (2, 3))
def test_a_build_that_breaks_a_rule_of_the_standard_is_a_build_error(tmp_path, fmi_version):
    """Every FMU we build passes fmpy's validate_fmu before it is published: here a model with
    two variables of one name (what a changed source could do) is refused, naming the rule."""
    from fuzzyslip.models.trivial_fmus import TrivialModel, build_trivial_fmu
    from fuzzyslip_models.component import out

    twice = TrivialModel(
        "Twice", "two variables named y", (out("y", "first", "1"), out("y", "second", "1")), "R(y) = 0.0;", "R(y) = t;"
    )
    with pytest.raises(
        FuzzyslipError,
        match=r"Twice.fmu: the built FMU breaks a rule of the FMI standard "
        r"\(fmpy's validate_fmu\): The variable name \"y\" .* is not unique",
    ):
        build_trivial_fmu(twice, tmp_path, fmi_version)
    assert list(tmp_path.iterdir()) == []  # nothing published


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_every_variable_has_description_and_real_ones_a_unit(fmu_dir, model):
    md = read_model_description(str(fmu_dir / f"{model}.fmu"))
    declared = {u.name for u in md.unitDefinitions}
    assert md.coSimulation.canGetAndSetFMUstate
    assert float(md.defaultExperiment.stopTime) == 23.0 and float(md.defaultExperiment.stepSize) == 0.001
    # a model that offers Model Exchange too (NativePlant) adds its state derivatives, after its variables
    derivatives = [d.variable.name for d in md.derivatives]
    assert bool(derivatives) == (md.modelExchange is not None)
    assert len(md.initialUnknowns) == len(md.outputs) + len(derivatives) and md.outputs
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in declared, v.name
    names = [v.name for v in md.modelVariables]
    assert names == [v.name for v in model_variables(model)] + derivatives


def test_build_is_incremental(fmu_dir):
    lines = []
    build_fmus(fmu_dir, report=lines.append)
    assert all(line.startswith("up to date") for line in lines)
    # the stamp: the sources' digest and the FMI version built (an FMI 3.0 build is another build)
    assert (fmu_dir / "RobotPlant.fmu.stamp").read_text() == f"{source_digest()} fmi2"


def open_instance(fmu_dir, model, tmp_path, name="i", start=None):
    inst = FmuInstance(name, fmu_dir / f"{model}.fmu", tmp_path / "x")
    inst.instantiate()
    inst.call("setupExperiment", None, 0.0)
    for k, v in (start or {}).items():
        inst.set_value(k, v)
    return inst


DRIVES = {  # inputs that make each component do something non-trivial
    "RobotPlant": {"tau_left": 2.0, "tau_right": 1.2},
    "ReducedPlant": {"tau_left": 2.0, "tau_right": 1.2},
    "IdealPlant": {"tau_left": 2.0, "tau_right": 1.2},
    "NativePlant": {"tau_left": 2.0, "tau_right": 1.2},
    "ReferenceTrajectory": {},
    "KinematicController": {"x_d": 0.1, "y_d": -0.05, "phi_d": 0.1, "v_d": 0.3, "omega_d": 0.1},
    "AdaptiveFuzzyController": {"v_cmd": 0.3, "omega_cmd": -0.2, "v_meas": 0.25, "omega_meas": -0.1},
}
DRIVES.update({twin: DRIVES[component] for component, twin in TWIN_OF.items()})
DRIVES["MujocoPlant"] = {"tau_left": 2.0, "tau_right": 1.2}
DRIVES["FuzzySlipController"] = {"x": -0.05, "y": 0.02, "phi": 0.05, "v_meas": 0.25, "omega_meas": -0.1}


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_state_round_trip_is_bit_exact(fmu_dir, model, tmp_path):
    inst = open_instance(fmu_dir, model, tmp_path)
    inst.call("enterInitializationMode")
    inst.call("exitInitializationMode")
    inst.initialized = True
    outputs = [o.variable.valueReference for o in inst.model_description.outputs]
    h = 1e-3

    def drive(steps):
        rows = []
        for k in steps:
            for name, value in DRIVES[model].items():
                inst.set_value(name, value * (1 + 0.001 * k))
            inst.call("doStep", k * h, h)
            rows.append(inst.call("getReal", outputs))
        return rows

    drive(range(200))
    state = inst.call("getFMUstate")
    first = drive(range(200, 300))
    inst.call("setFMUstate", state)
    second = drive(range(200, 300))
    inst.call("freeFMUstate", state)
    inst.close()
    assert first == second
    assert first[0] != first[-1]


@pytest.mark.parametrize(
    "model, parameter, value",
    [
        ("RobotPlant", "mass_platform", -1.0),
        ("NativePlant", "mass_platform", -1.0),
        ("NativePlant", "substeps", 0),
        ("NativePlant", "measurement", "gps"),
        ("RobotPlant", "track_width", 0.0),
        ("ReducedPlant", "wheel_radius", -0.1),
        ("AdaptiveFuzzyController", "centres_v", ""),
        ("AdaptiveFuzzyController", "widths_omega", "0.4 0.4"),
        ("ReferenceTrajectory", "shape", "spiral"),
        ("KinematicController", "k_F", -2.0),
        ("RobotPlant", "substeps", 0),
        ("MujocoPlant", "timestep", 0.1),  # out of its declared range
        ("MujocoPlant", "yaw_inertia", 0.05),  # less than the wheels' own about R
        ("MujocoPlant", "cone", "round"),
        ("MujocoPlant", "solver_iterations", 0),
    ],
)
def test_invalid_parameters_fail_initialization_naming_the_parameter(fmu_dir, model, parameter, value, tmp_path):
    inst = open_instance(fmu_dir, model, tmp_path, start={parameter: value})
    with pytest.raises(FuzzyslipError) as info:
        inst.call("enterInitializationMode", time=0.0)
    message = str(info.value)
    assert f"parameter '{parameter}'" in message and "fmi2EnterInitializationMode returned error" in message
    assert "\n" not in message and not inst.fatal
    inst.close()


def test_tunable_parameter_is_honoured_at_the_next_step(fmu_dir, tmp_path):
    inst = open_instance(fmu_dir, "RobotPlant", tmp_path)
    inst.call("enterInitializationMode")
    inst.call("exitInitializationMode")
    inst.initialized = True
    inst.set_value("tau_left", 1.0)
    inst.set_value("tau_right", 1.0)
    inst.call("doStep", 0.0, 1e-3)
    assert inst.get_value("rolling_resistance_active") == pytest.approx(0.03)
    inst.set_value("rolling_resistance", 0.06)
    inst.call("doStep", 1e-3, 1e-3)
    assert inst.get_value("rolling_resistance_active") == pytest.approx(0.06)
    inst.close()


def test_plant_fmu_reproduces_the_in_process_pose(fmu_dir, tmp_path):
    """Drive the plant FMU with the torques of an in-process run: same pose, bit for bit."""
    scenario = load_scenario(SCENARIOS / "paper_case1.toml").with_overrides(stop_time=3.0)
    run = run_in_process(scenario)
    s = run.signals
    inst = open_instance(fmu_dir, "RobotPlant", tmp_path)
    inst.call("enterInitializationMode")
    inst.call("exitInitializationMode")
    inst.initialized = True
    h = scenario.step
    for k in range(scenario.steps):
        inst.set_value("tau_left", s["fuzzy.tau_left"][k + 1])
        inst.set_value("tau_right", s["fuzzy.tau_right"][k + 1])
        inst.call("doStep", k * h, h)
    pose = (inst.get_value("x"), inst.get_value("y"), inst.get_value("phi"))
    inst.close()
    assert pose == (s["plant.x"][-1], s["plant.y"][-1], s["plant.phi"][-1])


def test_each_fmu_runs_standalone_in_simulate_fmu(fmu_dir):
    ref = simulate_fmu(
        str(fmu_dir / "ReferenceTrajectory.fmu"), stop_time=23.0, output_interval=0.5, output=["x_d", "y_d", "phi_d"]
    )
    assert (ref["x_d"][-1], ref["y_d"][-1]) == pytest.approx((2.93276, -3.83276), abs=1e-4)
    torques = np.array(
        [(0.0, 1.0, 1.0), (2.0, 1.0, 1.0)], dtype=[("time", float), ("tau_left", float), ("tau_right", float)]
    )
    for plant in ("RobotPlant", "ReducedPlant"):
        out = simulate_fmu(
            str(fmu_dir / f"{plant}.fmu"),
            stop_time=2.0,
            output_interval=0.001,
            input=torques,
            output=["x", "y", "phi", "v_meas"],
        )
        assert out["x"][-1] > 0.2 and abs(out["y"][-1]) < 1e-9 and abs(out["phi"][-1]) < 1e-9
    kin = simulate_fmu(
        str(fmu_dir / "KinematicController.fmu"),
        stop_time=0.1,
        output_interval=0.001,
        start_values={"k_F": 10.0},
        output=["v_cmd"],
        input=np.array([(0.0, 0.3, 0.01)], dtype=[("time", float), ("v_d", float), ("x_d", float)]),
    )
    assert kin["v_cmd"][-1] == pytest.approx(0.3 + 10 * 0.01)
    fuzzy = simulate_fmu(
        str(fmu_dir / "AdaptiveFuzzyController.fmu"),
        stop_time=0.1,
        output_interval=0.001,
        output=["tau_left", "gamma_norm"],
        input=np.array([(0.0, 0.3, 0.2)], dtype=[("time", float), ("v_cmd", float), ("v_meas", float)]),
    )
    assert fuzzy["gamma_norm"][-1] > 0 and fuzzy["tau_left"][-1] > 20 * 0.1


def test_info_command_lists_variables(fmu_dir):
    proc = run_cli("info", fmu_dir / "RobotPlant.fmu")
    assert proc.returncode == 0, proc.stderr
    assert "rolling_resistance" in proc.stdout and "tunable" in proc.stdout and "N.m" in proc.stdout
    assert "co-simulation" in proc.stdout


def test_native_plant_reports_fmi2error_not_fatal(fmu_dir, tmp_path):
    inst = open_instance(fmu_dir, "NativePlant", tmp_path, start={"track_width": -0.2})
    with pytest.raises(FuzzyslipError, match="returned error: parameter 'track_width' = -0.2 is invalid"):
        inst.call("enterInitializationMode")
    assert not inst.fatal
    inst.close()


def test_native_plant_matches_the_python_plant_on_the_paper_run(fmu_dir, tmp_path):
    from fuzzyslip.cosim.log_reader import read_log
    from fuzzyslip.paper.run import run_fmi

    scenario = load_scenario(SCENARIOS / "paper_case1.toml")
    python = run_in_process(scenario)
    native = read_log(run_fmi(with_plant(scenario, "NativePlant"), tmp_path / "n.mcap", fmu_dir).log_path)
    for name in ("plant.x", "plant.y", "plant.phi", "plant.v_x", "plant.omega_wheel_left", "fuzzy.tau_left"):
        difference = float(np.max(np.abs(native.signals[name] - python.signals[name])))
        print(name, difference)
        assert difference < 1e-9, name
