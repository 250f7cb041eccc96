"""Model Exchange FMUs integrated by the engine (CVODE from fmpy.sundials), against fmpy's own
Model Exchange runs of the same small C FMUs (fuzzyslip.models.me_fmus); NativePlant's own Model
Exchange interface, in the paper case and against fmpy."""

import json
import math

import numpy as np
import pytest
from conftest import SCENARIOS, assert_one_line_error, run_cli
from fmpy import simulate_fmu

from fuzzyslip.cosim import RunOptions, load_scenario, read_log, resolve_fmu_paths, run_system
from fuzzyslip.cosim.fmu_info import load_model_description
from fuzzyslip.models.me_fmus import BOUNCING_BALL, TIME_EVENT, VAN_DER_POL, build_me_fmu
from fuzzyslip.models.native import NATIVE_TWINS

G = 9.81


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmus(tmp_path_factory, request):
    """The Model Exchange test FMUs of one FMI version."""
    folder = tmp_path_factory.mktemp(f"me_fmus_{request.param}")
    return {
        model.name: build_me_fmu(model, folder, request.param) for model in (BOUNCING_BALL, VAN_DER_POL, TIME_EVENT)
    }


def scenario_file(folder, name, text):
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def run(path, log):
    system = load_scenario(path)
    return read_log(run_system(system, resolve_fmu_paths(system), RunOptions(log_path=log)).log_path)


def single(folder, fmu, name, stop, step, extra=""):
    return scenario_file(
        folder, name, f'[run]\nstop_time = {stop}\nstep = {step}\n[instances.{name}]\nfmu = "{fmu.as_posix()}"\n{extra}'
    )


def test_the_test_fmus_offer_model_exchange_only(fmus):
    for name in ("BouncingBall", "VanDerPol", "TurningRamp"):
        md = load_model_description(fmus[name])
        assert md.coSimulation is None and md.modelExchange is not None and md.numberOfContinuousStates >= 1


def test_the_bouncing_ball_bounces_when_fmpy_says(fmus, tmp_path):
    tight = 'interface = "me"\nrtol = 1e-9\n'  # fmpy's absolute tolerance: rtol times the nominal, as ours
    log = run(single(tmp_path, fmus["BouncingBall"], "ball", 3.0, 0.01, tight), tmp_path / "ball.mcap")
    ours = {k: log.signals[f"ball.{k}"] for k in ("h", "v")}
    fmpy = simulate_fmu(
        fmus["BouncingBall"],
        stop_time=3.0,
        output_interval=0.01,
        output=["h", "v"],
        record_events=False,
        relative_tolerance=1e-9,
    )
    assert np.allclose(log.times["ball"], fmpy["time"], rtol=0, atol=1e-12)
    assert np.max(np.abs(ours["h"] - fmpy["h"])) < 1e-9 and np.max(np.abs(ours["v"] - fmpy["v"])) < 1e-9
    assert abs(ours["h"][-1] - fmpy["h"][-1]) < 1e-5
    # the bounce times: fmpy records each event; ours follow from the first point after each
    # bounce (t, h, v on the parabola since the bounce: g/2 d^2 + v d - h = 0, d = t - t_bounce)
    events = simulate_fmu(
        fmus["BouncingBall"], stop_time=3.0, output_interval=0.01, output=["v"], relative_tolerance=1e-9
    )
    t, v = events["time"], events["v"]
    theirs = [t[i] for i in range(1, len(t)) if t[i] == t[i - 1] and v[i] > v[i - 1]]
    after = np.flatnonzero(np.diff(ours["v"]) > 0.5) + 1
    bounces = []
    for i in after:
        ti, hi, vi = log.times["ball"][i], ours["h"][i], ours["v"][i]
        bounces.append(ti - (-vi + math.sqrt(vi * vi + 2.0 * G * hi)) / G)
    assert len(theirs) >= 5 and len(bounces) >= 5
    assert abs(bounces[0] - math.sqrt(2.0 / G)) < 1e-6  # the first: a fall from 1 m
    for ours_time, their_time in zip(bounces, theirs):
        assert abs(ours_time - their_time) < 1e-6


def test_van_der_pol_stiff_equals_fmpy(fmus, tmp_path):
    path = single(tmp_path, fmus["VanDerPol"], "vdp", 2.0, 0.01, "start = { mu = 1000.0 }\n")
    log = run(path, tmp_path / "vdp.mcap")
    fmpy = simulate_fmu(
        fmus["VanDerPol"],
        stop_time=2.0,
        output_interval=0.01,
        start_values={"mu": 1000.0},
        output=["x0", "x1"],
        record_events=False,
    )
    assert abs(log.signals["vdp.x0"][-1] - fmpy["x0"][-1]) < 1e-4
    assert np.max(np.abs(log.signals["vdp.x0"] - fmpy["x0"])) < 1e-4
    assert "vdp.x1" not in log.signals  # a state that is no output: logged on request
    states = single(
        tmp_path, fmus["VanDerPol"], "vdp", 2.0, 0.01, 'start = { mu = 1000.0 }\ninterface = "me"\nlog_states = true\n'
    )
    log = run(states, tmp_path / "states.mcap")
    assert np.max(np.abs(log.signals["vdp.x1"] - fmpy["x1"])) < 1e-4 and log.units["vdp.x1"] == "1"


def test_a_time_event_is_hit_exactly_and_inputs_hold_over_the_step(fmus, tmp_path):
    log = run(single(tmp_path, fmus["TurningRamp"], "ramp", 3.0, 0.01), tmp_path / "ramp.mcap")
    t, x, rate = log.times["ramp"], log.signals["ramp.x"], log.signals["ramp.rate"]
    turn = 1.2345
    assert np.max(np.abs(x - np.where(t < turn, t, 2.0 * turn - t))) < 1e-9  # the kink where the event is
    assert rate[t < turn].min() == 1.0 and rate[t > turn].max() == -1.0
    # driven by another ramp's x, held over each step (x' = rate + u): two Model Exchange
    # instances, Jacobi (the inputs at t_k are the outputs at t_k)
    path = scenario_file(
        tmp_path,
        "driven",
        f"""
connections = ["source.x -> ramp.u"]
[run]
stop_time = 2.0
step = 0.01
algorithm = "jacobi"
[instances.source]
fmu = "{fmus["TurningRamp"].as_posix()}"
start = {{ t_turn = 10.0 }}
[instances.ramp]
fmu = "{fmus["TurningRamp"].as_posix()}"
interface = "me"
rtol = 1e-9
atol = 1e-12
""",
    )
    log = run(path, tmp_path / "driven.mcap")
    t, source, ramp = log.times["ramp"], log.signals["source.x"], log.signals["ramp.x"]
    assert np.max(np.abs(source - t)) < 1e-9
    # x(t_k+1) - x(t_k) = h (rate + u(t_k)), away from the step holding the turn
    increments = np.diff(ramp) - 0.01 * np.where(t[1:] <= turn, 1.0, -1.0)
    away = np.abs(t[1:] - turn) >= 0.01
    assert np.max(np.abs(increments - 0.01 * source[:-1])[away]) < 1e-9


def test_model_exchange_runs_multi_rate(fmus, tmp_path):
    path = single(tmp_path, fmus["BouncingBall"], "ball", 1.0, 0.01, "step = 0.05\n")
    log = run(path, tmp_path / "slow.mcap")
    fmpy = simulate_fmu(fmus["BouncingBall"], stop_time=1.0, output_interval=0.05, output=["h"], record_events=False)
    assert np.allclose(log.times["ball"], fmpy["time"], rtol=0, atol=1e-12)
    assert np.max(np.abs(log.signals["ball.h"] - fmpy["h"])) < 1e-9


def test_model_exchange_bad_input_and_failures_are_one_line(fmus, tmp_path):
    assert_one_line_error(
        run_cli("run", single(tmp_path, fmus["VanDerPol"], "vdp", 1.0, 0.01, 'interface = "cs"\n')),
        "interface = 'cs'",
        "no co-simulation interface",
    )
    assert_one_line_error(
        run_cli("run", single(tmp_path, fmus["VanDerPol"], "vdp", 1.0, 0.01, "rtol = 1e-6\n")),
        "rtol applies to a Model Exchange instance",
    )
    assert_one_line_error(
        run_cli("run", single(tmp_path, fmus["VanDerPol"], "vdp", 1.0, 0.01, 'interface = "me"\nsolver = "rk4"\n')),
        "solver = 'rk4'",
        "cvode",
    )
    # derivatives that turn infinite: the solver's failure, named, after every step before is logged
    bad = single(tmp_path, fmus["VanDerPol"], "vdp", 1.0, 0.01, "start = { mu = 1e308 }\n")
    proc = run_cli("run", bad, "--log", tmp_path / "bad.mcap")
    assert_one_line_error(proc, "instance 'vdp' (VanDerPol.fmu)", "CVODE solver failed", "derivatives are not finite")
    assert read_log(tmp_path / "bad.mcap").metadata["fuzzyslip.result"]["status"] == "failed"


def test_an_ssp_archive_keeps_the_model_exchange_interface(fmus, tmp_path):
    from fuzzyslip.cosim import export_ssp, scenario_from_ssp

    path = single(tmp_path, fmus["BouncingBall"], "ball", 1.0, 0.01, 'interface = "me"\n')
    system = load_scenario(path)
    archive = export_ssp(system, tmp_path / "ball.ssp", resolve_fmu_paths(system))
    again = scenario_from_ssp(archive, tmp_path / "extracted")
    assert again.instances["ball"].interface == "me"
    proc = run_cli("run", archive, "--log", tmp_path / "ssp.mcap")
    assert proc.returncode == 0, proc.stderr
    direct = run(path, tmp_path / "direct.mcap")
    assert np.array_equal(read_log(tmp_path / "ssp.mcap").signals["ball.h"], direct.signals["ball.h"])


def test_an_fmu_that_asks_to_end_stops_the_run_cleanly(fmus, tmp_path):
    path = single(tmp_path, fmus["TurningRamp"], "ramp", 3.0, 0.01, "start = { t_end = 2.005 }\n")
    proc = run_cli("run", path, "--log", tmp_path / "ended.mcap")
    assert proc.returncode == 4, proc.stderr
    assert proc.stderr.startswith("stopped: instance 'ramp' (TurningRamp.fmu): the FMU asked to end the simulation")
    assert "the run ends at t = 2, the last completed point" in proc.stderr and proc.stderr.count("\n") == 1
    log = read_log(tmp_path / "ended.mcap")
    assert log.metadata["fuzzyslip.result"]["status"] == "stopped" and log.times["ramp"][-1] == 2.0
    assert abs(log.signals["ramp.x"][-1] - (2 * 1.2345 - 2.0)) < 1e-9


# -- NativePlant's Model Exchange interface ------------------------------------------------
PLANT_STATES = list(NATIVE_TWINS["NativePlant"].states)  # the C state vector X, in its order


def test_native_plant_offers_model_exchange_beside_co_simulation(fmu_dir):
    md = load_model_description(fmu_dir / "NativePlant.fmu")
    assert md.coSimulation is not None and md.modelExchange is not None
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier == "NativePlant"  # one binary
    assert [d.variable.derivative.name for d in md.derivatives] == PLANT_STATES
    assert PLANT_STATES[:3] == ["x", "y", "phi"] and len(PLANT_STATES) == 10
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in PLANT_STATES]
    units = {d.variable.derivative.name: d.variable.unit for d in md.derivatives}
    assert units["x"] == "m/s" and units["v_x"] == "m/s2" and units["omega"] == "rad/s2"
    for twin in ("NativeReferenceTrajectory", "NativeKinematicController", "NativeAdaptiveFuzzyController"):
        assert load_model_description(fmu_dir / f"{twin}.fmu").modelExchange is None


def paper_case_with_me_plant(folder):
    """paper_case1 with ``interface = "me"`` on its plant (run with --native: NativePlant)."""
    text = (SCENARIOS / "paper_case1.toml").read_text()
    path = folder / "paper_case1_me.toml"
    path.write_text(text.replace('model = "RobotPlant"\n', 'model = "RobotPlant"\ninterface = "me"\n'))
    return path


def test_the_paper_case_with_native_plant_as_model_exchange_is_within_1_percent(fmu_dir, tmp_path):
    me = run_cli(
        "run",
        paper_case_with_me_plant(tmp_path),
        "--native",
        "--fmu-dir",
        fmu_dir,
        "--json",
        "--log",
        tmp_path / "me.mcap",
    )
    assert me.returncode == 0, me.stderr
    cs = run_cli("run", "paper_case1", "--native", "--fmu-dir", fmu_dir, "--json", "--log", tmp_path / "cs.mcap")
    assert cs.returncode == 0, cs.stderr
    ours, theirs = json.loads(me.stdout), json.loads(cs.stdout)
    assert ours["samples"] == theirs["samples"] == 23000
    for kind in ("rmse", "max"):
        for name, value in theirs[kind].items():
            assert ours[kind][name] == pytest.approx(value, rel=0.01), (kind, name)
            assert ours[kind][name] != value  # really another integration (CVODE, not the plant's ROS2)
    log = read_log(tmp_path / "me.mcap")
    assert json.loads(log.metadata["fuzzyslip.fmus"]["plant"])["modelName"] == "NativePlant" and log.incomplete is None


@pytest.mark.parametrize("version", [2, 3])
def test_native_plant_as_model_exchange_equals_fmpys_model_exchange_run(tmp_path, version):
    from fuzzyslip.models.native import build_native_fmu

    fmu = build_native_fmu(NATIVE_TWINS["NativePlant"], tmp_path / f"v{version}", "me-test", fmi_version=version)
    torques = {"tau_left": 2.0, "tau_right": 2.5}
    extra = 'interface = "me"\nrtol = 1e-8\nstart = { tau_left = 2.0, tau_right = 2.5 }\n'
    log = run(single(tmp_path, fmu, "plant", 1.0, 0.01, extra), tmp_path / "plant.mcap")
    theirs = simulate_fmu(
        fmu,
        fmi_type="ModelExchange",
        stop_time=1.0,
        output_interval=0.01,
        start_values=torques,
        relative_tolerance=1e-8,
        output=PLANT_STATES,
    )
    for name in PLANT_STATES:
        ours = log.signals[f"plant.{name}"]
        scale = max(np.max(np.abs(theirs[name])), 1.0)  # both CVODE at rtol 1e-8, their own absolute tolerances
        assert np.max(np.abs(ours - theirs[name])) < 1e-5 * scale, name
    assert log.signals["plant.x"][-1] > 0.5  # it drove


def test_restoring_the_native_plants_state_restarts_the_solver_from_it(fmu_dir, tmp_path):
    """get/set FMU state on a Model Exchange instance: after the state of t = 0.5 is restored,
    stepping on again gives what the first pass gave from there (CVODE restarted on it)."""
    from fuzzyslip.cosim.fmu import FmuInstance

    plant = FmuInstance("plant", fmu_dir / "NativePlant.fmu", tmp_path, interface="me")
    try:
        plant.instantiate()
        plant.setup_experiment(0.0, 1.0)
        for name, value in (("tau_left", 2.0), ("tau_right", 2.5)):
            plant.set_value(name, value)
        plant.enter_initialization()
        plant.exit_initialization()
        h = 0.01

        def drive(first, last):
            poses = []
            for k in range(first, last):
                plant.do_step(k * h, h)
                poses.append([plant.get_value(v) for v in ("x", "y", "phi", "omega_wheel_left")])
            return np.array(poses)

        drive(0, 50)
        state = plant.get_state()
        first = drive(50, 100)
        plant.set_state(state)
        assert plant.get_value("x") == pytest.approx(first[0, 0], abs=0.02) and plant.get_value("x") < first[-1, 0]
        again = drive(50, 100)
        np.testing.assert_allclose(again, first, rtol=1e-5, atol=1e-8)
        plant.free_state(state)
    finally:
        plant.close()
