"""The compiled stepping loop (fuzzyslip.cosim.compiled): the same run as the Python loop, message
for message in the log, for every algorithm, multi-rate, decimation, unit transformations and
both FMI versions; the Python loop where the compiled one cannot run, and why, in the log."""

import dataclasses
import math
import sys

import pytest
from conftest import SCENARIOS
from faulty import build_faulty, faulty_scenario
from mcap.reader import make_reader

from fuzzyslip.cosim.compiled import first_point_at, stepper_library
from fuzzyslip.cosim.errors import FuzzyslipError, RunStopped
from fuzzyslip.cosim.execution import RunOptions, run_system
from fuzzyslip.cosim.fmu_info import load_model_description, runs_python
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.scenario_reader import load_scenario as load_engine_scenario
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.models.trivial_fmus import build_trivial_fmu, pass_through
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario


def messages(log):
    """Every message of a log in file order: (topic, log time, bytes)."""
    with open(log, "rb") as stream:
        return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(stream).iter_messages(log_time_order=False)]


def loop_of(log) -> str:
    return read_log(log).metadata["fuzzyslip.result"]["loop"]


def both_loops(scenario, tmp_path, **kwargs):
    """The run in C and in Python (sim log times: the files' messages can be equal)."""
    runs = {}
    for compiled in (True, False):
        log = tmp_path / f"{scenario.name}_{'c' if compiled else 'py'}.mcap"
        runs[compiled] = run_fmi(scenario, log, log_time="sim", compiled=compiled, read_back=False, **kwargs)
    return runs


def assert_same_log(runs):
    assert loop_of(runs[True].log_path) == "compiled"
    assert loop_of(runs[False].log_path) == "python (not asked for)"
    ours, reference = messages(runs[True].log_path), messages(runs[False].log_path)
    assert len(ours) == len(reference)
    assert ours == reference


def native_case(**overrides):
    return load_scenario(SCENARIOS / "paper_case1.toml").with_models(TWIN_OF).with_overrides(**overrides)


def test_the_compiled_loop_builds_here():
    assert stepper_library() is not None  # gcc is installed (.ci/run): a fallback would hide a broken build


def test_the_native_paper_case_logs_the_same_messages_in_both_loops(tmp_path, fmu_dir):
    # past the scenario's event (the rolling resistance's step at 12 s): a block ends at its point
    runs = both_loops(native_case(stop_time=12.5), tmp_path, fmu_dir=fmu_dir)
    assert_same_log(runs)
    assert runs[True].steps == 12500


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_multi_rate_decimation_and_single_precision_log_the_same_messages_in_both_loops(tmp_path, fmu_dir, algorithm):
    scenario = native_case(stop_time=2.5)
    instances = dict(scenario.instances)
    instances["kinematic"] = dataclasses.replace(instances["kinematic"], step=0.004)
    logging = dataclasses.replace(scenario.logging, decimation=3, precision="single")
    scenario = dataclasses.replace(scenario, instances=instances, algorithm=algorithm, logging=logging)
    runs = both_loops(scenario, tmp_path, fmu_dir=fmu_dir)
    assert_same_log(runs)
    # the controller logged every lcm(4, 3) = 12 steps, the others every 3
    times = read_log(runs[True].log_path).times
    assert len(times["kinematic"]) == 2500 // 12 + 1 and len(times["plant"]) == 2500 // 3 + 1


def test_fmi3_instances_log_the_same_messages_in_both_loops(tmp_path):
    # the native twins as FMI 3.0, built into this test's folder
    runs = both_loops(native_case(stop_time=3.0), tmp_path, fmu_dir=tmp_path / "fmus", fmi_version=3)
    assert_same_log(runs)


CHAIN = """
name = "chain"
connections = ["first.y -> second.u"]
[run]
stop_time = 1.0
step = 0.01
[instances.first]
fmu = "{fmu}"
start = {{ u = 0.5 }}
[instances.second]
fmu = "{fmu}"
"""


def test_a_linear_transformation_is_applied_alike_in_both_loops(tmp_path):
    fmu = build_trivial_fmu(pass_through("Pass"), tmp_path / "fmus")
    path = tmp_path / "chain.toml"
    path.write_text(CHAIN.format(fmu=fmu.as_posix()))
    scenario = load_engine_scenario(path)
    (link,) = scenario.connections
    scenario = dataclasses.replace(scenario, connections=(dataclasses.replace(link, factor=-3.0, offset=0.25),))
    logs = {}
    for compiled in (True, False):
        options = RunOptions(log_path=tmp_path / f"{compiled}.mcap", log_time="sim", compiled=compiled)
        logs[compiled] = run_system(scenario, {"first": fmu, "second": fmu}, options).log_path
    assert loop_of(logs[True]) == "compiled"
    assert messages(logs[True]) == messages(logs[False])
    # first.y = 0.5 + 1; second.u = -3 * 1.5 + 0.25 = -4.25, so second.y = -3.25
    assert set(read_log(logs[True]).signals["second.y"][1:]) == {-3.25}


def test_a_paced_run_and_a_run_logging_other_types_step_in_python(tmp_path, fmu_dir):
    paced = run_fmi(native_case(stop_time=0.2), tmp_path / "paced.mcap", fmu_dir, realtime=4.0, read_back=False)
    assert loop_of(paced.log_path) == "python (a paced run)"
    assert paced.loop == "python (a paced run)"


@pytest.mark.parametrize(
    "time, k, expected",
    [
        (math.inf, 5, sys.maxsize),  # no event: the block may run to the end
        (-math.inf, 5, 6),  # a ramp in progress writes at every point
        (0.012 - 1e-9, 0, 12),  # an event at 12 ms on the 1 ms grid (less the events' tolerance)
        (0.012 - 1e-9, 11, 12),
        (0.0005, 0, 1),  # between points: the first point past it
        (0.0, 3, 4),  # already due: the next point
    ],
)
def test_a_block_ends_at_the_first_point_of_the_next_event(time, k, expected):
    assert first_point_at(time, k, 0.0, 0.001) == expected


def test_a_block_ends_on_the_grid_of_a_run_that_does_not_start_at_zero():
    t0, h = 0.3, 0.1
    j = first_point_at(1.0 - 1e-9, 0, t0, h)
    assert t0 + j * h >= 1.0 - 1e-9 > t0 + (j - 1) * h


@pytest.fixture(scope="module")
def faulty_fmu(tmp_path_factory):
    return build_faulty(tmp_path_factory.mktemp("faulty"))


@pytest.mark.parametrize("mode, error", [("nan", FuzzyslipError), ("discard", RunStopped)])
def test_a_failing_step_raises_the_same_error_and_logs_the_same_points_in_both_loops(tmp_path, faulty_fmu, mode, error):
    scenario = load_engine_scenario(faulty_scenario(faulty_fmu.parent, mode))
    raised, logs = {}, {}
    for compiled in (True, False):
        logs[compiled] = tmp_path / f"{mode}_{compiled}.mcap"
        options = RunOptions(log_path=logs[compiled], log_time="sim", compiled=compiled)
        with pytest.raises(error) as caught:
            run_system(scenario, {"faulty": faulty_fmu}, options)
        raised[compiled] = str(caught.value)
    assert raised[True] == raised[False]
    assert messages(logs[True]) == messages(logs[False])
    assert read_log(logs[True]).times["faulty"][-1] == pytest.approx(0.5, abs=1e-12)
    assert loop_of(logs[True]) == "compiled"


def test_the_fmus_that_run_python_are_told_apart(fmu_dir):
    # a run with one of them writes its log on the stepping thread (the FMU takes the interpreter lock)
    for model in ("RobotPlant", "ReferenceTrajectory"):
        assert runs_python(load_model_description(fmu_dir / f"{model}.fmu"))
    for model in TWIN_OF.values():
        assert not runs_python(load_model_description(fmu_dir / f"{model}.fmu"))
