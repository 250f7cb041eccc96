"""The public Python API (fuzzyslip.__all__): pinned, documented, and equal to the CLI and files."""

import csv
import inspect
import json

import numpy as np
import pytest
from conftest import SCENARIOS, run_cli

import fuzzyslip
from fuzzyslip import FuzzyslipError, Result, Scenario

PUBLIC = [
    "CalibrationResult",
    "FuzzyslipError",
    "Result",
    "RunStopped",
    "Scenario",
    "Signal",
    "__version__",
    "build",
    "build_fmu",
    "calibrate",
    "compare_plants",
    "export_ssp",
    "read_log",
    "run",
    "sweep",
]

CONNECTIONS = [
    "trajectory.x_d -> kinematic.x_d",
    "trajectory.y_d -> kinematic.y_d",
    "trajectory.phi_d -> kinematic.phi_d",
    "trajectory.v_d -> kinematic.v_d",
    "trajectory.omega_d -> kinematic.omega_d",
    "plant.x -> kinematic.x",
    "plant.y -> kinematic.y",
    "plant.phi -> kinematic.phi",
    "kinematic.v_cmd -> fuzzy.v_cmd",
    "kinematic.omega_cmd -> fuzzy.omega_cmd",
    "kinematic.v_cmd_dot -> fuzzy.v_cmd_dot",
    "kinematic.omega_cmd_dot -> fuzzy.omega_cmd_dot",
    "plant.v_meas -> fuzzy.v_meas",
    "plant.omega_meas -> fuzzy.omega_meas",
    "fuzzy.tau_left -> plant.tau_left",
    "fuzzy.tau_right -> plant.tau_right",
]


def paper_case1_in_python() -> Scenario:
    return Scenario.create(
        "paper_case1",
        description="Paper path (straight - clockwise arc - straight, 23 s), f_r + 0.03 at t = 12 s, fuzzy + robust",
        stop_time=23.0,
        step=0.001,
        order=["trajectory", "kinematic", "fuzzy", "plant"],
        instances={
            "trajectory": {"model": "ReferenceTrajectory", "start": {"shape": "paper"}},
            "kinematic": {"model": "KinematicController", "start": {"k_F": 10.0, "k_L": 15.0, "k_o": 5.0}},
            "fuzzy": {
                "model": "AdaptiveFuzzyController",
                "start": {"compensation": True, "robust": True, "torque_mapping": "paper"},
            },
            "plant": {"model": "RobotPlant", "role": "plant"},
        },
        connections=CONNECTIONS,
        events=[{"time": 12.0, "variable": "plant.rolling_resistance", "action": "bias", "value": 0.03}],
        report={"paper_case": 1},
    )


def test_the_public_names_are_pinned():
    assert fuzzyslip.__all__ == PUBLIC


def test_every_public_name_imports_and_has_a_docstring():
    for name in PUBLIC:
        value = getattr(fuzzyslip, name)
        if name == "__version__":
            assert value.count(".") == 2
            continue
        assert inspect.getdoc(value), f"fuzzyslip.{name} has no docstring"
        if inspect.isclass(value):  # and so has every public method and property of a public class
            for member, attribute in vars(value).items():
                if not member.startswith("_") and (
                    callable(attribute) or isinstance(attribute, property) or isinstance(attribute, classmethod)
                ):
                    assert inspect.getdoc(getattr(value, member)), f"fuzzyslip.{name}.{member} has no docstring"


def test_a_scenario_built_in_python_equals_the_shipped_file():
    built, loaded = paper_case1_in_python(), Scenario.load("paper_case1")
    assert built == loaded
    assert built != loaded.with_stop_time(2.0) and built != loaded.with_start("fuzzy.robust", False)


@pytest.mark.parametrize(
    "name",
    sorted(p.stem for p in SCENARIOS.glob("*.toml") if p.stem != "robustness" and not p.stem.startswith("calibrate_")),
)
def test_to_toml_loads_back_equal(tmp_path, name):
    scenario = Scenario.load(name)
    path = scenario.save(tmp_path / f"{name}.toml")
    assert Scenario.load(path) == scenario
    assert Scenario.from_dict(scenario.to_dict()) == scenario


def test_copies_change_one_thing_and_keep_the_checks(tmp_path):
    case1 = Scenario.load("paper_case1")
    assert case1.with_native().instances["plant"].model == "NativePlant"
    ideal = case1.with_plant("IdealPlant")
    assert ideal.instances["plant"].model == "IdealPlant" and Scenario.from_dict(ideal.to_dict()) == ideal
    assert case1.with_start("fuzzy.gamma_v", 900.0).instances["fuzzy"].start["gamma_v"] == 900.0
    assert case1.with_step(0.002).steps == 11500
    with pytest.raises(FuzzyslipError, match=r"stop_time - start_time .* whole number of steps"):
        case1.with_stop_time(1.0005)
    with pytest.raises(FuzzyslipError, match=r"no instance 'fuzy'.*did you mean 'fuzzy'"):
        case1.with_start("fuzy.gamma_v", 1.0)
    with pytest.raises(FuzzyslipError, match=r"unknown key 'stoptime' in \[run\].*stop_time"):
        Scenario.from_dict({"run": {"stoptime": 1.0, "step": 0.1}, "instances": {}}, "mine")
    with pytest.raises(FuzzyslipError, match="exists; pass overwrite=True"):
        case1.save(case1.save(tmp_path / "a.toml"))
    with pytest.raises(FuzzyslipError, match="'instance.variable'"):
        case1.with_start("gamma_v", 1.0)


def test_run_gives_the_indices_of_the_command_line_to_the_bit(tmp_path, fmu_dir):
    scenario = paper_case1_in_python().with_stop_time(2.0)
    result = fuzzyslip.run(scenario, log=tmp_path / "api.mcap", fmu_dir=fmu_dir)
    proc = run_cli(
        "run", "paper_case1", "--stop-time", "2", "--json", "--log", tmp_path / "cli.mcap", "--fmu-dir", fmu_dir
    )
    assert proc.returncode == 0, proc.stderr
    cli = json.loads(proc.stdout)
    assert {k: result.indices[k] for k in ("rmse", "max")} == {k: cli[k] for k in ("rmse", "max")}
    # the log read back is the same result
    again = fuzzyslip.read_log(result.log_path)
    assert again.indices == result.indices and again.complete
    assert np.array_equal(again["plant.x"].values, result["plant.x"].values)


def test_a_result_has_signals_with_units_a_dataframe_and_a_plot(tmp_path):
    result = fuzzyslip.run("paper_case1", native=True, log=tmp_path / "native.mcap")
    x = result["plant.x"]
    assert (x.unit, len(x), x.times[-1]) == ("m", 23001, 23.0)
    assert result.signals["fuzzy"]["tau_left"].unit == "N.m"
    assert np.array_equal(result.times, x.times) and result.log_path == tmp_path / "native.mcap"
    frame = result.to_pandas()
    assert frame.shape[0] == 23001 and frame.index.name == "time"
    assert frame.attrs["units"]["plant.phi"] == "rad"
    assert np.array_equal(frame["plant.x"].to_numpy(), x.values)
    errors = result.tracking_errors()
    assert np.isclose(np.sqrt(np.mean(errors["e_x"][1:] ** 2)), result.indices["rmse"]["e_x"], rtol=1e-12)
    figure = result.plot()
    assert [len(a.lines) for a in figure.axes] == [3, 2]
    with pytest.raises(FuzzyslipError, match="plant.nope: no such signal"):
        result["plant.nope"]


def test_an_in_process_run_is_a_result_too():
    scenario = Scenario.load("paper_case1").with_stop_time(0.5)
    result = fuzzyslip.run(scenario, in_process=True)
    assert isinstance(result, Result) and result.log_path is None and result.scenario == scenario
    assert result["plant.v_meas"].unit == "m/s" and len(result.times) == 501
    assert result.tracking_errors()["e_phi"].shape == (501,)
    with pytest.raises(FuzzyslipError, match="in_process=True .* drop native, log"):
        fuzzyslip.run(scenario, in_process=True, native=True, log="x.mcap")


def test_studies_give_dataframes(tmp_path, fmu_dir):
    design = {
        "sweep": {
            "scenario": str(SCENARIOS / "paper_case1.toml"),
            "stop_time": 0.1,
            "runner": "in-process",
            "mode": "grid",
        },
        "parameters": {"fuzzy.gamma_v": [500.0, 1500.0]},
    }
    rows = fuzzyslip.sweep(design, out=tmp_path / "sweep", workers=1)
    assert list(rows["run"]) == [0, 1] and list(rows["status"]) == ["ok", "ok"]
    assert list(rows["fuzzy.gamma_v"]) == [500.0, 1500.0] and (tmp_path / "sweep" / "summary.md").exists()
    table = fuzzyslip.compare_plants(
        Scenario.load("paper_case1").with_native(),
        ["NativePlant", "IdealPlant"],
        out=tmp_path / "compare",
        stop_time=0.2,
        workers=1,
        fmu_dir=fmu_dir,
    )
    assert list(table["plant"]) == ["NativePlant", "IdealPlant"] and table["rmse_e_x"].gt(0).all()


def test_build_and_export(tmp_path, fmu_dir):
    paths = fuzzyslip.build(["NativePlant", "NativeReferenceTrajectory"], fmu_dir=tmp_path / "fmus")
    assert sorted(paths) == ["NativePlant", "NativeReferenceTrajectory"] and all(p.is_file() for p in paths.values())
    archive = fuzzyslip.export_ssp("paper_case1", tmp_path / "case1.ssp", native=True, fmu_dir=tmp_path / "fmus")
    assert archive.is_file()
    with pytest.raises(FuzzyslipError, match="not a Python slave script"):
        fuzzyslip.build_fmu(archive)


def test_calibrate_gives_its_result(tmp_path):
    from test_calibrate import config

    path = config(tmp_path, "rmse = { e_x = 0.0001 }", stop_time=0.1, maxiter=1, popsize=2, polish_evaluations=0)
    found = fuzzyslip.calibrate(path, out=tmp_path / "fit", workers=1)
    assert set(found.values) == {"plant.rolling_resistance"}
    assert found.status == "ok" and found.evaluations >= 2 and (found.out / "calibration.md").exists()
    # the result is the search's best evaluation in the history (its value and objective); the two
    # sensitivity probes about it (+-5 %) come after it and are not part of the search
    with open(found.out / "history.csv", newline="") as handle:
        rows = [row for row in csv.DictReader(handle) if row["status"] == "ok"]
    assert len(rows) == found.evaluations
    assert [row["stage"] for row in rows].count("sensitivity") == 2
    best = min((row for row in rows if row["stage"] != "sensitivity"), key=lambda row: float(row["objective"]))
    assert float(best["objective"]) == found.objective
    assert float(best["plant.rolling_resistance"]) == found.values["plant.rolling_resistance"]
    with pytest.raises(FuzzyslipError, match="history.csv: exists"):
        fuzzyslip.calibrate(path, out=tmp_path / "fit", workers=1)


# every copy-with-a-change method, and one change each makes (tests/test_api.py: all of them)
WITH_CHANGES = {
    "with_start": lambda s: s.with_start("fuzzy.gamma_v", 900.0),
    "with_stop_time": lambda s: s.with_stop_time(3.0),  # its f_r event at 12 s now lies after the stop
    "with_step": lambda s: s.with_step(0.002),
    "with_plant": lambda s: s.with_plant("IdealPlant"),
    "with_native": lambda s: s.with_native(),
    "with_models": lambda s: s.with_models(
        {"RobotPlant": "NativePlant", "ReferenceTrajectory": "NativeReferenceTrajectory"}
    ),
    "with_interface": lambda s: s.with_native().with_interface("plant", "me"),
    "with_logging": lambda s: s.with_logging(decimation=5, precision="single", compression="lz4"),
    "with_overrides": lambda s: s.with_overrides(
        stop_time=2.0, step=0.002, start_values=[("plant", "mass_platform", 12.0)]
    ),
    "with_role_model": lambda s: s.with_role_model("plant", "IdealPlant", "--plant"),
}


def test_every_with_change_round_trips_through_to_toml(tmp_path):
    """One rule for a scenario and its copies: each with_* change written by to_toml loads back
    equal (an event after a shortened run's stop is kept, as the file keeps it, and not applied)."""
    assert set(WITH_CHANGES) == {name for name in dir(Scenario) if name.startswith("with_")}
    case1 = Scenario.load("paper_case1")
    for name, change in WITH_CHANGES.items():
        changed = change(case1)
        assert changed != case1, name
        again = Scenario.load(changed.save(tmp_path / f"{name}.toml"))
        assert again == changed, name
        assert Scenario.from_dict(changed.to_dict()) == changed, name
    short = Scenario.load(case1.with_stop_time(3.0).save(tmp_path / "short.toml", overwrite=True))
    assert [e.time for e in short.events] == [12.0] and short.stop_time == 3.0


def test_an_event_after_a_shortened_run_is_noted_and_not_applied(tmp_path, fmu_dir):
    short = Scenario.load("paper_case1").with_stop_time(0.5).save(tmp_path / "short.toml")
    proc = run_cli("run", short, "--native", "--fmu-dir", fmu_dir, "--log", tmp_path / "short.mcap")
    assert proc.returncode == 0, proc.stderr
    assert "note: events[0] (t = 12 s) at or after the run's end (0.5 s): not applied in this run" in proc.stdout
    f_r = fuzzyslip.read_log(tmp_path / "short.mcap")["plant.rolling_resistance_active"].values
    assert set(f_r.tolist()) == {0.03}
