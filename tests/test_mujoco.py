"""MujocoPlant (docs/plants.md, "A physics-engine plant"): the robot in the MuJoCo physics engine,
checked against MuJoCo's own compiler, against the slip model's NativePlant and against closed-form
physics, and run by fmpy, our master (FMI 2.0 and 3.0 alike), libcosim and valgrind. (The C host
against fmpy, FMU states, parameter checks and fmpy's validation: the per-model tests of
test_native_host.py and test_fmus.py, which cover MujocoPlant as every model.)"""

import json
import shutil
import subprocess
import zipfile

import mujoco
import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

from fuzzyslip.cosim.archives import safe_extract
from fuzzyslip.models.catalogue import model_variables
from fuzzyslip.models.native_host import build_host

DEFAULTS = {v.name: v.start for v in model_variables("MujocoPlant")}
MASS = DEFAULTS["mass_platform"] + 4 * DEFAULTS["mass_wheel"] + 2 * DEFAULTS["mass_belt"]
R = DEFAULTS["wheel_radius"]
SIDE_SPIN_INERTIA = (DEFAULTS["mass_wheel"] + DEFAULTS["mass_belt"]) * R**2  # plant.md's I_s
ROLLING = R * DEFAULTS["rolling_resistance"] * MASS * DEFAULTS["gravity"]  # both sides' torque at full tanh


def torques(*rows):
    """Piecewise-constant side torques: (time, tau_left, tau_right) rows for fmpy's input."""
    return np.array(list(rows), dtype=[("time", float), ("tau_left", float), ("tau_right", float)])


def simulate(fmu, inputs, stop, start=None, outputs=("x", "y", "phi", "v_x")):
    return simulate_fmu(
        str(fmu), stop_time=stop, output_interval=0.001, input=inputs, output=list(outputs), start_values=start or {}
    )


@pytest.fixture(scope="module")
def mujoco_fmu(fmu_dir):
    return fmu_dir / "MujocoPlant.fmu"


def test_the_shipped_mjcf_compiles_in_mujoco_to_the_robot_of_the_parameters(mujoco_fmu):
    """resources/robot.xml, as MuJoCo's own compiler sees it: RobotPlant's mass, yaw inertia about
    R, side spin inertia (wheels and belt), contact points and friction."""
    with zipfile.ZipFile(mujoco_fmu) as fmu:
        model = mujoco.MjModel.from_xml_string(fmu.read("resources/robot.xml").decode())
    chassis = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")
    assert model.body_subtreemass[chassis] == pytest.approx(MASS, rel=1e-12)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    yaw = 0.0
    for body in range(1, model.nbody):  # every body's inertia about the vertical through R
        offset = data.xipos[body] - data.xpos[chassis]
        yaw += model.body_inertia[body][2] + model.body_mass[body] * (offset[0] ** 2 + offset[1] ** 2)
    assert yaw == pytest.approx(DEFAULTS["yaw_inertia"], rel=1e-9)
    centre_height = data.xipos[chassis][2] - data.xpos[chassis][2] + R
    assert centre_height == pytest.approx(DEFAULTS["cog_height"], rel=1e-12)
    spins = []
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1)), start=1):
        wheel = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{i}")
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"wheel_{i}")
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"wheel_{i}")
        np.testing.assert_allclose(
            model.body_pos[wheel], [sx * DEFAULTS["wheelbase"] / 2, sy * DEFAULTS["track_width"] / 2, 0], atol=1e-15
        )
        assert model.geom_size[geom][0] == R and model.geom_friction[geom][0] == DEFAULTS["peak_adhesion"]
        spins.append(model.body_inertia[wheel][1] + model.dof_armature[model.jnt_dofadr[joint]])
    assert spins[0] + spins[2] == pytest.approx(SIDE_SPIN_INERTIA, rel=1e-12)


def test_a_straight_torque_step_from_rest_travels_as_the_slip_model_and_newton(fmu_dir, mujoco_fmu):
    """1 N.m a side for 3 s, low slip: MuJoCo's distance within 10 % of NativePlant's (the issue's
    figure) and within 1 % of (m + 2 I_s / r^2) a = 2 tau / r - f_r m g, rolling without slip."""
    inputs = torques((0.0, 1.0, 1.0), (3.0, 1.0, 1.0))
    ours = simulate(mujoco_fmu, inputs, 3.0)
    slip_model = simulate(fmu_dir / "NativePlant.fmu", inputs, 3.0)
    acceleration = (2 * 1.0 / R - ROLLING / R) / (MASS + 2 * SIDE_SPIN_INERTIA / R**2)
    assert ours["x"][-1] == pytest.approx(slip_model["x"][-1], rel=0.10)
    assert ours["x"][-1] == pytest.approx(acceleration * 3.0**2 / 2, rel=0.01)
    assert abs(ours["y"][-1]) < 1e-6 and abs(ours["phi"][-1]) < 1e-6  # a symmetric robot runs straight


def test_the_steady_speed_under_a_torque_matches_the_slip_model_and_the_closed_form(fmu_dir, mujoco_fmu):
    """Below the rolling resistance's full value the robot creeps at the speed where
    r f_r N tanh(v / v_eps) balances the torque: v = v_eps atanh(2 tau / (r f_r m g))."""
    tau = 0.15
    inputs = torques((0.0, tau, tau), (5.0, tau, tau))
    ours = simulate(mujoco_fmu, inputs, 5.0)
    slip_model = simulate(fmu_dir / "NativePlant.fmu", inputs, 5.0)
    steady = DEFAULTS["slip_velocity_floor"] * np.arctanh(2 * tau / ROLLING)
    assert ours["v_x"][-1] == pytest.approx(slip_model["v_x"][-1], rel=0.05)
    assert ours["v_x"][-1] == pytest.approx(steady, rel=0.01)
    assert np.ptp(ours["v_x"][-500:]) < 1e-4 * steady  # steady: the last 0.5 s at one speed


def test_a_spin_in_place_does_not_drift(mujoco_fmu):
    inputs = torques((0.0, -6.0, 6.0), (5.0, -6.0, 6.0))
    ours = simulate(mujoco_fmu, inputs, 5.0)
    assert ours["phi"][-1] > 10.0  # it spins, counter-clockwise ...
    assert np.abs(ours["x"]).max() < 1e-3 and np.abs(ours["y"]).max() < 1e-3  # ... on the spot


def test_halving_the_timestep_moves_a_straight_and_gently_steered_run_by_under_a_millimetre(mujoco_fmu):
    """Accelerate, then steer with a torque difference below the yaw breakaway: the poses with
    MuJoCo's time step halved stay within 1 mm over 5 s (a sliding turn does not: docs/plants.md)."""
    inputs = torques((0.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 2.0, 0.0), (5.0, 2.0, 0.0))
    default = simulate(mujoco_fmu, inputs, 5.0)
    halved = simulate(mujoco_fmu, inputs, 5.0, {"timestep": DEFAULTS["timestep"] / 2})
    assert default["x"][-1] > 5.0
    for name in ("x", "y"):
        assert np.abs(default[name] - halved[name]).max() < 1e-3, name


def test_the_rolling_resistance_is_tunable_and_acts_at_the_next_step(mujoco_fmu):
    """The paper's disturbance: f_r raised during the run slows the robot down from then on."""
    inputs = torques((0.0, 1.0, 1.0), (2.0, 1.0, 1.0))
    plain = simulate(mujoco_fmu, inputs, 2.0, outputs=("v_x", "rolling_resistance_active"))

    md = read_model_description(str(mujoco_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid, unzipDirectory=extract(str(mujoco_fmu)), modelIdentifier=md.coSimulation.modelIdentifier
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.setReal([vr["tau_left"], vr["tau_right"]], [1.0, 1.0])
    speeds = []
    for k in range(2000):
        if k == 1000:
            slave.setReal([vr["rolling_resistance"]], [0.06])
        slave.doStep(k * 0.001, 0.001)
        speeds.append(slave.getReal([vr["v_x"]])[0])
    slave.terminate()
    slave.freeInstance()
    assert speeds[999] == plain["v_x"][1000]  # the same run, to the bit, until the change
    assert speeds[-1] < plain["v_x"][-1] - 0.05  # then slower by what doubling f_r costs over 1 s


def test_the_paper_case_runs_on_mujoco_from_the_command_line_fmi3_as_fmi2(tmp_path, fmu_dir):
    """The issue's commands: build it, run case 1 with the native controllers on it, FMI 2.0 and 3.0
    (in the session's FMU folder, where the fixture built it from scratch with the same builder)."""
    env = {"FUZZYSLIP_FMU_DIR": str(fmu_dir)}
    built = run_cli("build", "MujocoPlant", env=env)
    assert built.returncode == 0 and f"{fmu_dir / 'MujocoPlant.fmu'}" in built.stdout, built.stderr
    indices = {}
    for version in ("2", "3"):
        args = ("run", "paper_case1", "--native", "--plant", "MujocoPlant", "--fmi-version", version)
        proc = run_cli(*args, "--json", "--log", tmp_path / f"fmi{version}.mcap", env=env)
        assert proc.returncode == 0, proc.stderr
        summary = json.loads(proc.stdout)
        assert summary["plant"]["model"] == "MujocoPlant" and summary["samples"] == 23000
        indices[version] = (summary["rmse"], summary["max"])
    assert indices["2"] == indices["3"]
    assert 0.001 < indices["2"][0]["e_x"] < 0.5  # it tracks, worse than on the slip model (the report)


def test_a_parameter_outside_its_range_stops_the_run_with_one_line(tmp_path):
    proc = run_cli(
        "run", "paper_case1_mujoco", "--native", "--stop-time", "0.1", "--set", "plant.timestep=0.1",
        "--log", tmp_path / "x.mcap",
    )  # fmt: skip
    assert_one_line_error(proc, "instance 'plant'", "parameter 'timestep' = 0.1 is invalid: must be in [1e-06, 0.01]")


def test_libcosim_runs_the_mujoco_plant_of_our_ssp_export(tmp_path, fmu_dir):
    """OSP's libcosim, the independent master, drives MujocoPlant with the native controllers as
    our Jacobi master does: to 1e-6 over 11 s (on the slip model the two differ by 1e-13 from
    t = 9 ms, the last bits of the controllers' arithmetic; the robot's turn in MuJoCo, sliding
    at its friction cones, amplifies them to 2e-7 rad)."""
    from test_libcosim import SIGNALS, libcosim_and_ours

    from fuzzyslip.models.native import TWIN_OF
    from fuzzyslip.paper.scenarios import load_scenario

    _, theirs, mine = libcosim_and_ours(load_scenario("paper_case1_mujoco").with_models(TWIN_OF), tmp_path, fmu_dir)
    for name in SIGNALS["plant"]:
        np.testing.assert_allclose(theirs[name], mine[name], rtol=0, atol=1e-6)


def test_the_c_host_runs_it_under_valgrind_without_an_error(tmp_path, mujoco_fmu):
    """Our C host (no Python in the process) steps it under memcheck: no invalid access, no leak."""
    assert shutil.which("valgrind"), "valgrind is needed (apt-get install valgrind; .ci/run installs it)"
    host = build_host(tmp_path / "host")
    unzipped = safe_extract(mujoco_fmu, tmp_path / "fmu")
    csv = tmp_path / "out.csv"
    proc = subprocess.run(
        ["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite"]
        + [str(host), str(unzipped), "0.05", "0.001", str(csv), "tau_left=1.0", "tau_right=1.5"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert rows.shape[0] == 51 and rows[-1, 1] > 0  # it drove forward (x, the first output)


def test_without_mujoco_core_the_others_are_built_and_the_line_says_what_to_install(monkeypatch):
    from fuzzyslip.cosim.errors import FuzzyslipError
    from fuzzyslip.models import build
    from fuzzyslip.models import mujoco as plant
    from fuzzyslip.models.catalogue import MODEL_NAMES

    monkeypatch.setattr(build, "installed_mujoco_version", lambda: None)  # fault injection: no wheel
    monkeypatch.setattr(plant, "installed_mujoco_version", lambda: None)
    lines = []
    assert build.buildable_models(lines.append) == tuple(m for m in MODEL_NAMES if m != "MujocoPlant")
    assert lines == ["MujocoPlant: not built, it needs the mujoco-core wheel (pip install 'fuzzyslip[mujoco]')"]
    with pytest.raises(FuzzyslipError, match=r"^building MujocoPlant needs the mujoco-core wheel: pip install"):
        plant.mujoco_version()


def test_the_log_moves_the_robot_s_body_and_wheels_for_foxglove(tmp_path, fmu_dir):
    """/plant/tf: the body frame at the plant's pose (3D: z, roll, pitch too) and each wheel's frame
    at its axle, turned by its own spin angle; /plant/scene: the box and wheels drawn in them, once."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from fuzzyslip.cosim.frames import quaternion
    from fuzzyslip.cosim.log_reader import read_log
    from fuzzyslip.models.native import TWIN_OF
    from fuzzyslip.paper.run import run_fmi
    from fuzzyslip.paper.scenarios import load_scenario

    scenario = load_scenario("paper_case1_mujoco").with_models(TWIN_OF).with_overrides(stop_time=2.0)
    log_path = run_fmi(scenario, tmp_path / "run.mcap", fmu_dir).log_path
    signals = read_log(log_path)
    times = signals.times["plant"]
    transforms, scenes = [], []
    with open(log_path, "rb") as handle:
        for _, channel, _, decoded in make_reader(handle, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=["/plant/tf", "/plant/scene"]
        ):
            (transforms if channel.topic == "/plant/tf" else scenes).append(decoded)
    assert len(transforms) == 51  # every 40 ms, t = 0 .. 2 s
    assert len(scenes) == 1 and {e.frame_id for e in scenes[0].entities} == {"plant"} | {
        f"plant/wheel_{i}" for i in range(1, 5)
    }
    last = transforms[-1].transforms
    k = np.searchsorted(times, 2.0)
    body = last[0]
    assert (body.parent_frame_id, body.child_frame_id) == ("world", "plant")
    assert (body.translation.x, body.translation.y, body.translation.z) == tuple(
        signals.signals[f"plant.{n}"][k] for n in ("x", "y", "z")
    )
    expected = quaternion(*(signals.signals[f"plant.{n}"][k] for n in ("roll", "pitch", "phi")))
    assert (body.rotation.x, body.rotation.y, body.rotation.z, body.rotation.w) == pytest.approx(expected, abs=1e-15)
    for i, wheel in enumerate(last[1:], start=1):
        assert (wheel.parent_frame_id, wheel.child_frame_id) == ("plant", f"plant/wheel_{i}")
        spin = signals.signals[f"plant.theta_wheel_{i}"][k]
        turned = 2 * np.arctan2(wheel.rotation.y, wheel.rotation.w)
        assert abs(np.angle(np.exp(1j * (turned - spin)))) < 1e-12 and abs(spin) > 1.0  # it turned
    assert abs(last[1].translation.x) == DEFAULTS["wheelbase"] / 2


def test_a_serialized_state_continues_in_another_instance_to_the_same_bits(tmp_path, mujoco_fmu):
    """The FMU state is MuJoCo's integration state inside the values: serialized in one instance,
    set into a second one (its own MuJoCo model and data), both go on identically."""
    from fuzzyslip.cosim.fmu import FmuInstance

    def started(name):
        inst = FmuInstance(name, mujoco_fmu, tmp_path / name)
        inst.instantiate()
        inst.call("setupExperiment", None, 0.0)
        inst.call("enterInitializationMode")
        inst.call("exitInitializationMode")
        inst.initialized = True
        return inst

    def drive(inst, steps):
        outputs = [o.variable.valueReference for o in inst.model_description.outputs]
        rows = []
        for k in steps:
            inst.set_value("tau_left", 3.0 * np.sin(0.01 * k))
            inst.set_value("tau_right", 2.0)
            inst.call("doStep", k * 1e-3, 1e-3)
            rows.append(inst.call("getReal", outputs))
        return rows

    first, second = started("a"), started("b")
    drive(first, range(300))
    state = first.call("getFMUstate")
    serialized = first.call("serializeFMUstate", state)
    first.call("freeFMUstate", state)
    restored = second.call("deSerializeFMUstate", serialized)
    second.call("setFMUstate", restored)
    second.call("freeFMUstate", restored)
    ahead, behind = drive(first, range(300, 800)), drive(second, range(300, 800))
    first.close()
    second.close()
    assert ahead == behind and ahead[0] != ahead[-1]
