"""The FMI master: equivalence with the oracle, MCAP log, metrics from the log, CLI, errors."""

import json
import textwrap

import numpy as np
import pytest
from conftest import SCENARIOS, assert_one_line_error, run_cli
from mcap.reader import make_reader

from fuzzyslip import FuzzyslipError
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario


def short_scenario(tmp_path, case, stop=2.0, event_time=1.0, algorithm="gauss-seidel"):
    text = (SCENARIOS / f"paper_case{case}.toml").read_text()
    text = text.replace("time = 12.0", f"time = {event_time}").replace("stop_time = 23.0", f"stop_time = {stop}")
    text = text.replace('algorithm = "gauss-seidel"', f'algorithm = "{algorithm}"')
    path = tmp_path / f"case{case}_{algorithm}.toml"
    path.write_text(text)
    return load_scenario(path)


@pytest.mark.parametrize("case, algorithm", [(1, "gauss-seidel"), (2, "gauss-seidel"), (1, "jacobi")])
def test_fmi_run_matches_in_process_run(tmp_path, fmu_dir, case, algorithm):
    scenario = short_scenario(tmp_path, case, algorithm=algorithm)
    oracle = run_in_process(scenario)
    fmi = run_fmi(scenario, tmp_path / "run.mcap", fmu_dir)
    log = read_log(fmi.log_path)
    assert set(log.signals) == set(oracle.signals)
    worst = max(float(np.max(np.abs(log.signals[k] - oracle.signals[k]))) for k in oracle.signals)
    assert worst <= 1e-9
    np.testing.assert_array_equal(log.times["plant"], oracle.times)
    assert fmi.indices == oracle.indices
    f_r = log.signals["plant.rolling_resistance_active"]
    assert f_r[0] == pytest.approx(0.03) and f_r[-1] == pytest.approx(0.06)


def test_cli_run_metrics_and_csv_agree(tmp_path, fmu_dir):
    scenario = short_scenario(tmp_path, 2, stop=1.0, event_time=0.5)
    log = tmp_path / "cli.mcap"
    run = run_cli("run", scenario.source, "--json", "--log", log, "--fmu-dir", fmu_dir)
    assert run.returncode == 0, run.stderr
    metrics = run_cli("metrics", log, "--json")
    assert metrics.returncode == 0, metrics.stderr
    ran, measured = json.loads(run.stdout), json.loads(metrics.stdout)
    assert ran["mode"] == "fmi" and ran["log"] == str(log) and ran["stop_time"] == 1.0
    assert ran == measured  # one shape, the same values, from the run and from its log alone
    table = run_cli("run", scenario.source, "--log", log, "--fmu-dir", fmu_dir)
    assert table.returncode == 0 and "log: " in table.stdout
    # a 1 s run is not set beside the paper's 23 s table
    assert "paper case 2" not in table.stdout
    assert "(the paper's row is not shown: it covers t = 0..1 s, the paper's run 0..23 s)" in table.stdout
    exported = run_cli("export-csv", log, "--out", tmp_path / "x.csv")
    assert exported.returncode == 0, exported.stderr
    lines = (tmp_path / "x.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert header[0] == "time" and "plant.x" in header and "fuzzy.tau_left" in header
    assert len(lines) == 1 + 1001
    last = dict(zip(header, map(float, lines[-1].split(","))))
    assert last["time"] == pytest.approx(1.0)


THIRD_PARTY = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {name}(Fmi2Slave):
    description = "third-party style test FMU"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.{inp} = 0.0
        self.{out} = 0.0
        self.gain = {gain}
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable,
                                    description="gain"))
        self.register_variable(Real("{inp}", causality=Fmi2Causality.input, description="input"))
        self.register_variable(Real("{out}", causality=Fmi2Causality.output, description="output"))

    def do_step(self, t, h):
        self.{out} = {body}
        return True
"""


def build_third_party(tmp_path, name, inp, out, gain, body):
    from pythonfmu.builder import FmuBuilder

    script = tmp_path / f"{name}.py"
    script.write_text(THIRD_PARTY.format(name=name, inp=inp, out=out, gain=gain, body=body))
    return FmuBuilder.build_FMU(script, dest=tmp_path)


def test_runs_fmus_that_are_not_ours(tmp_path):
    build_third_party(tmp_path, "Clock", "unused_in", "signal", 2.0, "self.gain * (t + h)")
    build_third_party(tmp_path, "Accumulator", "u", "total", 1.0, "self.total + self.gain * self.u * h")
    (tmp_path / "third.toml").write_text(
        textwrap.dedent("""
        name = "third_party"
        connections = ["clock.signal -> acc.u"]
        [run]
        stop_time = 1.0
        step = 0.01
        [instances.clock]
        fmu = "Clock.fmu"
        [instances.acc]
        fmu = "Accumulator.fmu"
        start = { gain = 3.0 }
        [[events]]
        time = 0.5
        variable = "acc.gain"
        action = "set"
        value = 0.0
    """)
    )
    scenario = load_scenario(tmp_path / "third.toml")
    result = run_fmi(scenario, tmp_path / "third.mcap", tmp_path / "unused")
    assert result.indices is None
    log = read_log(result.log_path)
    total = log.signals["acc.total"]
    # total accumulates 3 * (2 t) * h until the gain is set to 0 at t = 0.5
    expected = sum(3.0 * 2.0 * (k * 0.01) * 0.01 for k in range(1, 51))
    assert total[-1] == pytest.approx(expected, rel=1e-12)
    assert total[50] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "old, new, fragment",
    [
        ('"plant.x -> kinematic.x"', '"plant.xx -> kinematic.x"', "has no variable 'xx' (did you mean 'x'?)"),
        ('"plant.x -> kinematic.x"', '"plant.x -> fuzzy.tau_left"', "from an output to an input"),
        ('"plant.phi -> kinematic.phi"', '"plant.x -> kinematic.phi"', "units differ ('m' -> 'rad')"),
        ('"plant.x -> kinematic.x"', '"plant.x -> kinematic.x",\n    "plant.y -> kinematic.x"', "driven twice"),
        ('model = "RobotPlant"', 'fmu = "missing/Nope.fmu"', "file not found"),
        ('start = { shape = "paper" }', 'start = { shap = "paper" }', "did you mean 'shape'"),
        ('variable = "plant.rolling_resistance"', 'variable = "plant.mass_platform"', "not an input or tunable"),
    ],
)
def test_system_errors_are_one_line_with_close_matches(tmp_path, fmu_dir, old, new, fragment):
    text = (SCENARIOS / "paper_case1.toml").read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    proc = run_cli("run", path, "--fmu-dir", fmu_dir, "--log", tmp_path / "bad.mcap")
    assert_one_line_error(proc, fragment)


def test_failed_initialization_still_finishes_the_log(tmp_path, fmu_dir):
    scenario = short_scenario(tmp_path, 1, stop=0.1, event_time=0.05).with_overrides(
        start_values=[("plant", "mass_platform", -3.0)]
    )
    with pytest.raises(FuzzyslipError, match="instance 'plant'.*fmi2EnterInitializationMode.*mass_platform"):
        run_fmi(scenario, tmp_path / "fail.mcap", fmu_dir)
    with open(tmp_path / "fail.mcap", "rb") as handle:
        meta = {m.name: m.metadata for m in make_reader(handle).iter_metadata()}
    assert meta["fuzzyslip.result"]["status"] == "failed"
    assert "mass_platform" in meta["fuzzyslip.result"]["message"]


def test_logging_selection_and_decimation(tmp_path, fmu_dir):
    text = (
        (SCENARIOS / "paper_case1.toml")
        .read_text()
        .replace("[report]", '[logging]\ndecimation = 10\nvariables = ["fuzzy.tau_*", "plant.slip_long_?"]\n\n[report]')
    )
    path = tmp_path / "selected.toml"
    path.write_text(text)
    scenario = load_scenario(path).with_overrides(stop_time=0.5)
    result = run_fmi(scenario, tmp_path / "sel.mcap", fmu_dir)
    log = read_log(result.log_path)
    assert set(log.times) == {"fuzzy", "plant", "trajectory"}
    assert {k for k in log.signals if k.startswith("plant.")} == {
        "plant.x",
        "plant.y",
        "plant.phi",
        "plant.slip_long_1",
        "plant.slip_long_2",
        "plant.slip_long_3",
        "plant.slip_long_4",
    }
    assert {k for k in log.signals if k.startswith("fuzzy.")} == {
        "fuzzy.tau_left",
        "fuzzy.tau_right",
        "fuzzy.tau_fuzzy_left",
        "fuzzy.tau_fuzzy_right",
        "fuzzy.tau_p_left",
        "fuzzy.tau_p_right",
        "fuzzy.tau_robust_left",
        "fuzzy.tau_robust_right",
    }
    assert len(log.times["plant"]) == 51 and result.indices["samples"] == 50
