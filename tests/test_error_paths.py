"""Error paths no other test reached, each with the message it must give, and the runs that went
untested: an FMI run that starts at t0 != 0, ramp events through both stepping loops, the Python
loop where no C compiler is found."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENARIOS, assert_one_line_error, run_cli

from fuzzyslip.cosim.errors import FuzzyslipError
from fuzzyslip.cosim.execution import RunOptions, run_system
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.scenario_reader import load_scenario as load_engine_scenario
from fuzzyslip.cosim.system import resolve_fmu_paths
from fuzzyslip.models.trivial_fmus import algebraic, build_trivial_fmu
from fuzzyslip.studies.calibrate import calibration_from_dict

BLOCKS = """
name = "{name}"
connections = ["a.y -> b.u"]
[run]
start_time = {start}
stop_time = {stop}
step = 0.01
{run}
[instances.a]
fmu = "BlockA.fmu"
start = {{ k = 0.0, b = 1.0, w = 2.0 }}
[instances.b]
fmu = "BlockB.fmu"
{extra}
"""


@pytest.fixture(scope="module")
def blocks(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blocks")
    for name in ("BlockA", "BlockB"):
        build_trivial_fmu(algebraic(name), folder)
    return folder


def scenario_file(folder, name, start=0.0, stop=1.0, run="", extra=""):
    path = folder / f"{name}.toml"
    path.write_text(BLOCKS.format(name=name, start=start, stop=stop, run=run, extra=extra))
    return path


@pytest.mark.parametrize(
    "run, extra, fragment",
    [
        ('order = ["a", "c"]', "", "[run].order names unknown instance 'c'"),
        ('order = ["a"]', "", "[run].order must list every instance exactly once (missing or repeated: b)"),
        ('order = ["a", "a"]', "", "[run].order must list every instance exactly once (missing or repeated: b)"),
        (
            "",
            '[[events]]\ntime = 0.5\nvariable = "c.u"\nvalue = 1.0\n',
            "events[0].variable names unknown instance 'c'",
        ),
        (
            "",
            '[[events]]\ntime = 0.5\nvariable = "b.k"\naction = "ramp"\nvalue = 1.0\nduration = 0.0\n',
            "events[0] is a ramp and needs duration > 0",
        ),
        (
            "",
            '[[events]]\ntime = 0.5\nvariable = "b.k"\naction = "ramp"\nvalue = 1.0\nduration = -1.0\n',
            "events[0] is a ramp and needs duration > 0",
        ),
    ],
)
def test_scenario_mistakes_name_what_is_wrong(blocks, run, extra, fragment):
    path = scenario_file(blocks, "mistake", run=run, extra=extra)
    with pytest.raises(FuzzyslipError) as error:
        load_engine_scenario(path)
    assert fragment in str(error.value) and str(error.value).startswith(f"{path}: "), error.value
    assert error.value.exit_code == 2


def test_a_scenario_without_instances(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text('name = "empty"\n[run]\nstop_time = 1.0\nstep = 0.1\n[instances]\n')
    assert_one_line_error(run_cli("run", path), "[instances] must define at least one instance")


@pytest.mark.parametrize(
    "parameters, targets, fragment",
    [
        ('"plant.rolling_resistance" = { low = 0.1, high = 0.1 }', True, "needs bounds low < high"),
        ('"plant.rolling_resistance" = { low = 0.2, high = 0.1 }', True, "needs bounds low < high"),
        ("", True, "the calibration has no [parameters] to fit"),
        ('"plant.rolling_resistance" = { low = 0.01, high = 0.1 }', False, "the calibration has no [[targets]]"),
    ],
)
def test_calibration_mistakes(tmp_path, parameters, targets, fragment):
    text = f"[calibrate]\nname = 'x'\n[parameters]\n{parameters}\n"
    if targets:
        text += f'[[targets]]\nscenario = "{(SCENARIOS / "paper_case1.toml").as_posix()}"\npaper = 1\n'
    path = tmp_path / "calibrate.toml"
    path.write_text(text)
    assert_one_line_error(run_cli("calibrate", path, "--out", tmp_path / "fit"), fragment, str(path))
    with pytest.raises(FuzzyslipError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        import tomllib

        calibration_from_dict(tomllib.loads(text), path)


def test_an_fmi_run_that_starts_later_keeps_its_time_grid(blocks, tmp_path):
    """t0 = 1.5: the points are 1.5 + k h (never accumulated) and the block's output is
    sin(2 t) at each of them, b.y = a.y at once."""
    path = scenario_file(blocks, "later", start=1.5, stop=2.5)
    scenario = load_engine_scenario(path)
    log = tmp_path / "later.mcap"
    run_system(scenario, resolve_fmu_paths(scenario), RunOptions(log))
    data = read_log(log)
    t = data.times["a"]
    assert t.tolist() == [1.5 + k * 0.01 for k in range(101)]
    assert np.max(np.abs(data.signals["a.y"] - np.sin(2.0 * t))) < 1e-12
    assert np.array_equal(data.signals["b.y"], data.signals["a.y"])


@pytest.mark.parametrize("compiled", [True, False])
def test_a_ramp_event_in_both_loops(blocks, tmp_path, compiled):
    """b's gain ramps from 1 to 3 over 0.2 s from t = 0.3: at each point t in the ramp the gain
    written is 1 + 2 (t - 0.3) / 0.2, and b.y = gain a.y there (b recomputes at once)."""
    event = '[[events]]\ntime = 0.3\nvariable = "b.k"\naction = "ramp"\nvalue = 3.0\nduration = 0.2\n'
    path = scenario_file(blocks, f"ramp_{compiled}", extra=event)
    scenario = load_engine_scenario(path)
    log = tmp_path / f"ramp_{compiled}.mcap"
    outcome = run_system(scenario, resolve_fmu_paths(scenario), RunOptions(log, compiled=compiled))
    assert outcome.loop == ("compiled" if compiled else "python (not asked for)")
    data = read_log(log)
    t, a, b = data.times["a"], data.signals["a.y"], data.signals["b.y"]
    # the gain written at point k holds over the step: b.y at point k + 1 is that gain times a.y
    gain = np.clip(1.0 + 2.0 * (t[:-1] - 0.3) / 0.2, 1.0, 3.0)
    gain[t[:-1] < 0.3 - 1e-12] = 1.0
    assert np.max(np.abs(b[1:] - gain * a[1:])) < 1e-9
    assert np.max(np.abs(b[t > 0.51] - 3.0 * a[t > 0.51])) < 1e-12


def test_without_a_c_compiler_the_python_loop_runs_and_says_why(blocks, tmp_path):
    """No gcc or cc on PATH: the compiled loop cannot be built; the run takes the Python loop and
    its log says why (the FMUs are built already)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    path = scenario_file(blocks, "no_compiler", stop=0.1)
    log = tmp_path / "no_compiler.mcap"
    proc = run_cli("run", path, "--log", log, env={"PATH": str(bin_dir), "XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert proc.returncode == 0, proc.stderr  # the interpreter itself is run by its full path (conftest)
    assert read_log(log).metadata["fuzzyslip.result"]["loop"] == "python (no C compiler)"


def test_resume_against_a_table_of_other_columns(tmp_path):
    design = tmp_path / "design.toml"
    design.write_text(
        f'[sweep]\nscenario = "{(SCENARIOS / "paper_case1.toml").as_posix()}"\nstop_time = 0.05\n'
        '[parameters]\n"kinematic.k_F" = [10.0, 12.0]\n'
    )
    out = tmp_path / "study"
    out.mkdir()
    (out / "results.csv").write_text("point,something_else\n0,1\n")
    proc = run_cli("sweep", design, "--out", out, "--resume", "--workers", "1")
    assert_one_line_error(proc, "results.csv: its columns are not this design's", "not a sweep of it")
    assert (out / "results.csv").read_text() == "point,something_else\n0,1\n"  # nothing a user made is touched
    (out / "results.csv").unlink()
    proc = run_cli("sweep", design, "--out", out, "--resume", "--workers", "1")
    assert_one_line_error(proc, "--resume:", "results.csv does not exist (nothing to resume)")


def test_an_unreachable_dask_scheduler(tmp_path):
    design = tmp_path / "design.toml"
    design.write_text(
        f'[sweep]\nscenario = "{(SCENARIOS / "paper_case1.toml").as_posix()}"\nstop_time = 0.05\n'
        '[parameters]\n"kinematic.k_F" = [10.0]\n'
    )
    proc = run_cli("sweep", design, "--out", tmp_path / "study", "--dask", "tcp://127.0.0.1:9")
    assert_one_line_error(proc, "--dask tcp://127.0.0.1:9: cannot reach the scheduler")


def _file_size_limit():
    """The child process may write files of at most 1 MB (a full disk, as a write sees it): a
    write beyond fails with EFBIG instead of raising SIGXFSZ."""
    import resource
    import signal

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (1_000_000, 1_000_000))


def test_a_log_write_failing_mid_run_stops_the_run_with_one_line_and_a_readable_log(tmp_path, fmu_dir):
    """The disk fills mid-run: one line naming the log and the failure, exit 3, no internal error
    and no panic of the SDK at exit; the log is read as far as it was written, the loss named."""
    import os
    import subprocess
    import sys

    log = tmp_path / "full.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "fuzzyslip", "run", "paper_case1", "--native", "--fmu-dir", fmu_dir, "--log", log],
        capture_output=True,
        text=True,
        preexec_fn=_file_size_limit,
        env=os.environ,
        timeout=600,
    )
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") == 1 and "panicked" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith(f"error: {log}: writing the log failed by t = ")
    assert "(File too large); the run stopped, the log holds the steps written before" in proc.stderr
    assert log.stat().st_size == 1_000_000  # everything up to the limit was written
    data = read_log(log)
    assert 0.5 < data.times["plant"][-1] < 23.0  # the steps before the failure, not the run's end
    np.testing.assert_array_equal(np.diff(data.times["plant"]) > 0, True)
    metrics = run_cli("metrics", log)
    assert metrics.returncode == 0 and "is incomplete" in metrics.stderr, metrics.stderr
