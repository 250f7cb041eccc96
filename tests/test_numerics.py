"""Error-controlled plant integration, the parameter box and the consistent mapping's gains."""

import math

import numpy as np
import pytest
from conftest import SCENARIOS, run_cli

from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.scenarios import load_scenario
from fuzzyslip.studies.robustness import box_points, parameter_box
from fuzzyslip_models import integrate
from fuzzyslip_models.components import FuzzySettings
from fuzzyslip_models.fuzzy import consistent_gains

# Box runs cover the start-up transient, the acceleration and the entry into the arc, where
# the fixed-step integrator of 0.1 blew up (6.38 s at peak_slip = 0.05); the full-length box
# is `fuzzyslip robustness --box` (docs/model.md).
BOX_HORIZON_S = 7.0


def paper(case=1, stop_time=None, **plant):
    return load_scenario(SCENARIOS / f"paper_case{case}.toml").with_overrides(
        stop_time=stop_time, start_values=[("plant", k, v) for k, v in plant.items()]
    )


class TrialCounter:
    """Counts the integrator's substep trials and rejections (read-only wrap of Ros2._trial)."""

    def __init__(self, monkeypatch):
        self.trials = 0
        original = integrate.Ros2._trial

        def counted(integrator, *args, **kwargs):
            self.trials += 1
            return original(integrator, *args, **kwargs)

        monkeypatch.setattr(integrate.Ros2, "_trial", counted)


def test_default_paper_run_takes_one_substep_per_step(monkeypatch):
    counter = TrialCounter(monkeypatch)
    scenario = paper(stop_time=3.0)
    run_in_process(scenario)
    assert counter.trials == scenario.steps


def test_stiff_tyre_stays_finite_and_converges(monkeypatch):
    """peak_slip = 0.05 blew up with fixed steps; now substeps are rejected and shrunk."""
    counter = TrialCounter(monkeypatch)
    default = run_in_process(paper(stop_time=BOX_HORIZON_S, peak_slip=0.05))
    assert counter.trials > paper(stop_time=BOX_HORIZON_S).steps  # the control did act
    tight = run_in_process(paper(stop_time=BOX_HORIZON_S, peak_slip=0.05, rtol=1e-6, atol=1e-8))
    for run in (default, tight):
        assert all(np.isfinite(v).all() for v in run.signals.values())
    gap = np.hypot(
        default.signals["plant.x"] - tight.signals["plant.x"], default.signals["plant.y"] - tight.signals["plant.y"]
    )
    assert gap.max() < 1e-3


@pytest.mark.parametrize("where", [("--in-process",), ("--plant", "RobotPlant"), ("--plant", "NativePlant")])
def test_tolerance_floor_is_a_clear_error(where, tmp_path, fmu_dir):
    log = () if where == ("--in-process",) else ("--log", tmp_path / "t.mcap")  # in-process runs write no log
    proc = run_cli(
        "run",
        SCENARIOS / "paper_case1.toml",
        *where,
        "--fmu-dir",
        fmu_dir,
        *log,
        "--stop-time",
        "0.05",
        "--set",
        "plant.rtol=1e-12",
        "--set",
        "plant.atol=1e-14",
        "--set",
        "plant.max_substeps=2",
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")
    assert "the plant could not meet its tolerance at t = 0 s" in lines[0] and "max_substeps" in lines[0]


def test_native_plant_equals_python_plant_under_error_control(fmu_dir, tmp_path, monkeypatch):
    """Same torques, error control active (substeps of every size, rejections): same bits.

    Open loop from rest with torques that change every step, on a stiff tyre (the closed
    paper loop at peak_slip = 0.05 turns unstable after 6.3 s). Both sides use one operation
    order (docs/model.md), so the outputs agree to the last bit; the bound leaves room for
    a compiler that contracts multiply-adds.
    """
    from fuzzyslip.cosim.fmu import FmuInstance
    from fuzzyslip_models.components import RobotPlant

    counter = TrialCounter(monkeypatch)
    # atol below the default keeps the error control busy from rest (rejections, replans),
    # which is what the two implementations must agree on
    settings = {"peak_slip": 0.05, "atol": 1e-5}
    python = RobotPlant()
    native = FmuInstance("plant", fmu_dir / "NativePlant.fmu", tmp_path / "x")
    native.instantiate()
    native.call("setupExperiment", None, 0.0)
    for name, value in settings.items():
        python.set(name, value)
        native.set_value(name, value)
    python.enter_initialization(0.0)
    native.call("enterInitializationMode")
    native.call("exitInitializationMode")
    native.initialized = True
    names = ("x", "y", "phi", "v_x", "v_y", "omega", "omega_wheel_left", "omega_wheel_right", "slip_long_1")
    worst = dict.fromkeys(names, 0.0)
    h, steps = 1e-3, 1500
    for k in range(steps):
        torques = (3.0 + math.sin(7.0 * k * h), 2.0 * math.cos(3.0 * k * h))
        python.tau_left, python.tau_right = torques
        native.set_value("tau_left", torques[0])
        native.set_value("tau_right", torques[1])
        python.do_step(k * h, h)
        native.call("doStep", k * h, h)
        for name in names:
            reference = python.get(name)
            worst[name] = max(worst[name], abs(native.get_value(name) - reference) / max(abs(reference), 1.0))
    native.close()
    print(f"{counter.trials} substep trials in {steps} steps; native vs Python, max relative difference:", worst)
    assert counter.trials > 1.5 * steps and python._integrator.rejected > 0
    assert max(worst.values()) < 1e-12, worst


def test_parameter_box_never_gives_nan_or_an_internal_error():
    # every corner once, the case in a checkerboard over the corners (each case meets every
    # parameter at its low and its high end 8 times), the centre in both cases: the full box
    # (66 runs) is `fuzzyslip robustness --box`; the plant's numerics are the same in both
    # cases, and this halves the suite's longest test
    *corners, centre = box_points()
    runs = [(1 + bin(i).count("1") % 2, point) for i, point in enumerate(corners)] + [(1, centre), (2, centre)]
    rows = parameter_box(SCENARIOS, stop_time=BOX_HORIZON_S, workers=2, runs=runs)
    assert len(rows) == len(box_points()) + 1 == 34
    outcomes = {row["outcome"] for row in rows}
    assert outcomes <= {"tracks", "lost", "stopped"}, outcomes
    for row in rows:
        if row["outcome"] == "stopped":
            assert "could not meet its tolerance" in row["message"], row
    centre = [row for row in rows if row["mass_scale"] == 1.0]
    assert [row["outcome"] for row in centre] == ["tracks", "tracks"]


def test_consistent_gains_follow_the_rule():
    r, w, k_p = 0.0965, 0.386, 20.0
    k_q_v, k_q_omega = consistent_gains(k_p, k_p, r, w)
    # same torque-sum response to s_v as the paper mapping: tau_L + tau_R = r k_q_v s_v = k_p s_v
    assert r * k_q_v == pytest.approx(k_p)
    # same determinant as the paper mapping's generalised gain J^T K_p
    jacobian_transpose = np.array([[1 / r, 1 / r], [-w / (2 * r), w / (2 * r)]])
    assert k_q_v * k_q_omega == pytest.approx(abs(np.linalg.det(jacobian_transpose * k_p)))
    settings = FuzzySettings()
    assert (settings.k_q_v, settings.k_q_omega) == consistent_gains(20.0, 20.0, r, w)
    assert (settings.robust_gain_q_v, settings.robust_gain_q_omega) == consistent_gains(0.1, 0.1, r, w)


def test_consistent_case2_is_within_1_2_of_the_paper_mapping():
    base = load_scenario(SCENARIOS / "paper_case2.toml")
    paper_mapping = run_in_process(base).indices["rmse"]
    consistent = run_in_process(base.with_overrides(start_values=[("fuzzy", "torque_mapping", "consistent")])).indices[
        "rmse"
    ]
    ratios = {name: consistent[name] / paper_mapping[name] for name in paper_mapping}
    print("consistent / paper, case 2 RMSE:", ratios)
    assert all(math.isfinite(r) and r <= 1.2 for r in ratios.values()), ratios


@pytest.mark.parametrize("plant", ["RobotPlant", "NativePlant"])
def test_a_torque_step_from_rest_runs_at_any_communication_step_in_fmpy(plant, fmu_dir):
    """A host's coarse steps from standstill: fmpy's simulate_fmu steps co-simulation FMUs by
    its output interval (0.008 s for a 5 s run by default), which the atol of version 0.3
    (1e-5: substeps of ~3 us from rest) failed at the substep floor from 4 ms on."""
    from fmpy import simulate_fmu

    # held torques that step at t = 1 s, a communication point of every step size below, so
    # the runs differ by their integration only (fmpy interpolates between rows otherwise)
    torques = np.array(
        [(0.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 1.2, 0.6), (2.0, 1.2, 0.6)],
        dtype=[("time", float), ("tau_left", float), ("tau_right", float)],
    )
    runs = {
        h: simulate_fmu(
            str(fmu_dir / f"{plant}.fmu"), stop_time=2.0, output_interval=h, input=torques, output=["x", "y", "phi"]
        )
        for h in (0.001, 0.004, 0.01, 0.05)
    }
    fine = runs[0.001]
    assert fine["x"][-1] > 1.0 and fine["phi"][-1] < -0.01  # it drove off and turned right
    for h, run in runs.items():
        assert run["time"][-1] == pytest.approx(2.0)
        assert math.hypot(run["x"][-1] - fine["x"][-1], run["y"][-1] - fine["y"][-1]) < 1e-4, h
        assert abs(run["phi"][-1] - fine["phi"][-1]) < 1e-5, h
