"""Fault injection: crashing, discarding, NaN-emitting, hanging and killed runs keep their log."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, SCENARIOS, run_cli
from faulty import build_faulty, faulty_scenario

# Imported at collection, before any FMU is loaded in this process: pythonfmu3's loader puts an
# FMU's resources folder (a partial copy of pythonfmu3, without binaries) first on sys.path, and
# a first import after that would build FMUs without binaries (models/build.py does the same).
from pythonfmu3 import FmuBuilder

from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.models.build import rewrite_model_description
from fuzzyslip.models.exit_guard import build_exit_guard
from fuzzyslip.models.trivial_fmus import INTEGRATOR, TrivialModel, build_trivial_fmu


@pytest.fixture(scope="module")
def faulty_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("faulty")
    build_faulty(folder)
    return folder


def run_faulty(faulty_dir, tmp_path, mode, options=(), **kwargs):
    scenario = faulty_scenario(faulty_dir, mode, **kwargs)
    log = tmp_path / f"{mode}.mcap"
    proc = run_cli("run", scenario, "--log", log, *options, env={"TMPDIR": str(tmp_path)}, timeout=120)
    return proc, log


def assert_log_holds_steps_until(log, t_last, complete=True, instance="faulty"):
    data = read_log(log)
    t = data.times[instance]
    assert data.complete is complete
    np.testing.assert_allclose(t, np.arange(len(t)) * 0.001, atol=1e-12)  # every step, no gap
    assert t[-1] == pytest.approx(t_last, abs=1e-9)
    return data


def no_leftovers(tmp_path):
    return [p.name for p in tmp_path.iterdir() if p.name.startswith("fuzzyslip_run_")] == []


@pytest.mark.parametrize(
    "mode, fragment",
    [
        ("raise", "fmi2DoStep returned fatal at t = 0.5: RuntimeError: injected failure at t = 0.5"),
        ("nan", "output 'y' is nan at t = 0.501"),
    ],
)
def test_faults_stop_the_run_with_a_clear_message_and_keep_the_log(faulty_dir, tmp_path, mode, fragment):
    proc, log = run_faulty(faulty_dir, tmp_path, mode)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: ") and fragment in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    data = assert_log_holds_steps_until(log, 0.5)
    assert data.metadata["fuzzyslip.result"]["status"] == "failed"
    assert fragment.split(":")[0] in data.metadata["fuzzyslip.result"]["message"]
    assert no_leftovers(tmp_path)


def test_a_discarded_step_ends_the_run_cleanly_at_the_last_completed_point(faulty_dir, tmp_path):
    """fmi2Discard (the FMU cannot complete the step): not an input error; exit 4, one line
    naming the instance and the time, the log finished and marked stopped."""
    proc, log = run_faulty(faulty_dir, tmp_path, "discard")
    assert proc.returncode == 4, proc.stderr
    assert proc.stderr.startswith(
        "stopped: instance 'faulty' (Faulty.fmu): fmi2DoStep returned discard at t = 0.5: "
        "the FMU cannot complete the step; the run ends at t = 0.5"
    ), proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    data = assert_log_holds_steps_until(log, 0.5)
    assert data.metadata["fuzzyslip.result"]["status"] == "stopped"
    assert data.incomplete.startswith("the run stopped at t = 0.5 s of 2 s")
    assert no_leftovers(tmp_path)


TERMINATING = """
from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3StepResult, Fmi3Variability, Float64


class Terminating(Fmi3Slave):
    description = "asks to end the simulation from t = 0.5 on"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "fuzzyslip tests"
        self.time = 0.0
        self.y = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, description="time"))
        self.register_variable(Float64("y", causality=Fmi3Causality.output, description="time after the step"))

    def do_step(self, current_time, step_size):
        self.y = current_time + step_size
        return Fmi3StepResult(terminateSimulation=self.y >= 0.5 - 1e-12)
"""


def test_an_fmi3_request_to_terminate_ends_the_run_cleanly(tmp_path):
    script = tmp_path / "Terminating.py"
    script.write_text(TERMINATING)
    built = Path(FmuBuilder.build_FMU(script, dest=tmp_path))
    # behind our exit guard, as our FMI 3.0 FMUs are: pythonfmu3's own teardown at exit corrupts
    # the heap now and then (fuzzyslip.models.exit_guard)
    rewrite_model_description(built, {}, build_exit_guard(tmp_path), fmi_version=3)
    scenario = tmp_path / "terminating.toml"
    scenario.write_text(
        'name = "terminating"\n[run]\nstop_time = 2.0\nstep = 0.001\n[instances.faulty]\nfmu = "Terminating.fmu"\n'
    )
    log = tmp_path / "terminating.mcap"
    proc = run_cli("run", scenario, "--log", log, timeout=120)
    assert proc.returncode == 4, proc.stderr
    assert proc.stderr.startswith(
        "stopped: instance 'faulty' (Terminating.fmu): fmi3DoStep asked to end the "
        "simulation in the step from t = 0.499; the run ends at t = 0.499"
    ), proc.stderr
    data = read_log(log)
    assert data.metadata["fuzzyslip.result"]["status"] == "stopped"
    assert data.times["faulty"][-1] == pytest.approx(0.499, abs=1e-9)


@pytest.mark.parametrize("options", [(), ("--realtime", "50")], ids=["compiled loop", "python loop (paced)"])
def test_hanging_fmu_is_stopped_by_the_step_timeout(faulty_dir, tmp_path, options):
    start = time.monotonic()
    proc, log = run_faulty(faulty_dir, tmp_path, "hang", options, timeout=1.0)
    assert time.monotonic() - start < 30
    assert proc.returncode == 3, proc.stderr
    assert "instance 'faulty' did not finish the step from t = 0.5 within the step timeout of 1 s" in proc.stderr
    data = assert_log_holds_steps_until(log, 0.5)
    assert data.metadata["fuzzyslip.result"]["status"] == "failed"
    assert no_leftovers(tmp_path)


HANG3 = """
name = "hang3"
[run]
stop_time = 2.0
step = 0.001
step_timeout = 1.0
[instances.before]
fmu = "Integrator.fmu"
[instances.stuck]
fmu = "Hang.fmu"
"""


@pytest.mark.parametrize("options", [(), ("--realtime", "50")], ids=["compiled loop", "python loop (paced)"])
def test_a_hanging_fmi3_fmu_is_named_by_the_step_timeout(tmp_path, options):
    """An FMI 3.0 C FMU that spins from t = 0.5 on, after another instance in the order: the
    timeout names the one that hangs, in either loop (the Python loop steps FMI 3.0 through
    fmpy's own doStep)."""
    hang = TrivialModel(
        "Hang",
        "spins for ever from t = 0.5 s on",
        INTEGRATOR.variables,
        "R(x) = 0.0;",
        "if (t >= 0.5) { volatile int spinning = 1; while (spinning) {} }",
    )
    for model in (INTEGRATOR, hang):
        build_trivial_fmu(model, tmp_path, 3)
    (tmp_path / "hang3.toml").write_text(HANG3)
    log = tmp_path / "hang3.mcap"
    proc = run_cli("run", tmp_path / "hang3.toml", "--log", log, *options, env={"TMPDIR": str(tmp_path)}, timeout=120)
    assert proc.returncode == 3, proc.stderr
    assert "instance 'stuck' did not finish the step from t = 0.5 within the step timeout of 1 s" in proc.stderr
    assert_log_holds_steps_until(log, 0.5, instance="stuck")
    assert no_leftovers(tmp_path)


def test_an_event_write_that_hangs_is_stopped_by_the_step_timeout(faulty_dir, tmp_path):
    proc, log = run_faulty(faulty_dir, tmp_path, "hang_on_set", timeout=1.0, event_time=0.25)
    assert proc.returncode == 3, proc.stderr
    assert "instance 'faulty' did not finish the step from t = 0.25 within the step timeout of 1 s" in proc.stderr
    assert_log_holds_steps_until(log, 0.25)  # every point before the event's, written before the event
    assert no_leftovers(tmp_path)


def start_paper_run(tmp_path, fmu_dir):
    log = tmp_path / "killed.mcap"
    env = dict(os.environ, TMPDIR=str(tmp_path))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fuzzyslip",
            "run",
            str(SCENARIOS / "paper_case1.toml"),
            "--log",
            str(log),
            "--fmu-dir",
            str(fmu_dir),
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log.exists() or log.stat().st_size < 200_000):
        time.sleep(0.1)
    time.sleep(1.2)  # past at least two flush intervals
    assert proc.poll() is None, "the run finished before it could be interrupted"
    return proc, log


def contiguous_plant_times(log):
    data = read_log(log)
    t = data.times["plant"]
    assert len(t) > 100
    np.testing.assert_allclose(t, np.arange(len(t)) * 0.001, atol=1e-12)
    for name in ("trajectory", "kinematic", "fuzzy"):
        assert len(data.times[name]) >= len(t) - 1
    return data


def test_sigkill_leaves_a_readable_log_up_to_the_last_flush(tmp_path, fmu_dir):
    proc, log = start_paper_run(tmp_path, fmu_dir)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    data = contiguous_plant_times(log)
    assert data.complete is False and "fuzzyslip.result" not in data.metadata
    assert "fuzzyslip.scenario" in data.metadata


def test_sigint_finishes_the_log_with_its_summary(tmp_path, fmu_dir):
    proc, log = start_paper_run(tmp_path, fmu_dir)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    data = contiguous_plant_times(log)
    assert data.complete is True
    assert data.metadata["fuzzyslip.result"]["status"] == "interrupted"
    assert int(data.metadata["fuzzyslip.result"]["steps"]) == len(data.times["plant"]) - 1
    assert no_leftovers(tmp_path)


def test_failed_run_cleans_up_extraction_folders(tmp_path, fmu_dir):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        (SCENARIOS / "paper_case1.toml")
        .read_text()
        .replace("start = { k_F = 10.0, k_L = 15.0, k_o = 5.0 }", "start = { k_F = -1.0 }")
    )
    env_tmp = tmp_path / "tmp"
    env_tmp.mkdir()
    proc = run_cli(
        "run", bad, "--fmu-dir", fmu_dir, "--log", tmp_path / "b.mcap", env={"TMPDIR": str(env_tmp)}, timeout=120
    )
    assert proc.returncode == 2 and "k_F" in proc.stderr
    assert list(env_tmp.iterdir()) == []
