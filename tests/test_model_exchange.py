"""Model Exchange FMUs integrated by the engine (CVODE from fmpy.sundials), against fmpy's own
Model Exchange runs of the same small C FMUs (fuzzyslip.models.me_fmus)."""

import math

import numpy as np
import pytest
from conftest import assert_one_line_error, run_cli
from fmpy import simulate_fmu

from fuzzyslip.cosim import RunOptions, load_scenario, read_log, resolve_fmu_paths, run_system
from fuzzyslip.cosim.fmu_info import load_model_description
from fuzzyslip.models.me_fmus import BOUNCING_BALL, TIME_EVENT, VAN_DER_POL, build_me_fmu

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
    fmu = fmus["VanDerPol"].as_posix()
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
    assert fmu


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
