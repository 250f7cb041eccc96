"""Refusals of logs, CSV exports, design and calibration files and plant choices the coverage
report found no test reaching (docs/testing.md, "Coverage"), each with its message."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from conftest import REPO
from crafted import (
    block_paths,
    refused,
    remade,
    with_roles,
    without_scenario,
)

from fuzzyslip.api.result import import_pandas, result_of_log
from fuzzyslip.cosim.csv_export import export_csv
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.mcap_log import TimeBase
from fuzzyslip.paper.log_indices import log_indices
from fuzzyslip.studies.calibrate import (
    calibrated_scenario_text,
    calibration_from_dict,
    reference_trajectory,
    run_calibration,
)
from fuzzyslip.studies.compare import PlantChoice
from fuzzyslip.studies.sweep import design_from_dict, prepared_point, run_point

# --- logs -----------------------------------------------------------------------------------------


def test_logs_without_the_scenario_record(block_log, tmp_path):
    log = remade(block_log, tmp_path / "foreign.mcap", metadata=without_scenario)
    not_ours = f"{log}: not a fuzzyslip log (no fuzzyslip.scenario metadata)"
    for reading in (lambda: export_csv(log, tmp_path / "x.csv"), lambda: read_log(log), lambda: log_indices(log)):
        assert refused(reading) == not_ours
    assert refused(lambda: result_of_log(log)) == not_ours


def test_a_log_whose_scenario_record_is_damaged(block_log, tmp_path):
    def damaged(name, record):
        return {k: v for k, v in record.items() if k != "stop_time"} if name == "fuzzyslip.scenario" else record

    log = remade(block_log, tmp_path / "damaged.mcap", metadata=damaged)
    refused(lambda: read_log(log), f"{log}: its fuzzyslip.scenario record is damaged (no valid stop_time)")


def test_a_channel_whose_signal_table_is_damaged(block_log, tmp_path):
    def bad(topic, record):
        return record | {"fuzzyslip.signals": "[{"} if topic == "/a" else record

    log = remade(block_log, tmp_path / "bad.mcap", channel_metadata=bad)
    refused(lambda: read_log(log), f"{log}: channel '/a' is not readable (")


def test_a_log_without_messages(block_log, tmp_path):
    log = remade(
        block_log, tmp_path / "empty.mcap", metadata=with_roles({"plant": "a", "trajectory": "b"}), messages=False
    )
    refused(lambda: export_csv(log, tmp_path / "x.csv"), f"{log}: the log holds no messages to export")
    refused(lambda: log_indices(log), f"{log}: the log holds no messages of 'a.x' for the indices")


@pytest.mark.parametrize(
    "roles, fragment",
    [
        ({}, "the logged system has no plant and trajectory roles; no quality indices"),
        ({"plant": "a", "trajectory": "a"}, "the plant and trajectory roles name one instance, 'a'"),
    ],
)
def test_indices_of_a_log_without_two_roles(block_log, tmp_path, roles, fragment):
    log = remade(block_log, tmp_path / "roles.mcap", metadata=with_roles(roles))
    refused(lambda: log_indices(log), f"{log}: {fragment}")
    if not roles:
        refused(
            lambda: result_of_log(log).tracking_errors(),
            "this run has no plant and trajectory roles: no tracking errors",
        )


def test_csv_exports_that_cannot_be_written(block_log, tmp_path):
    refused(lambda: export_csv(block_log, tmp_path), f"--out {tmp_path}: is a folder; give the CSV file's path")
    a_file = tmp_path / "file"
    a_file.write_text("")
    refused(
        lambda: export_csv(block_log, a_file / "sub" / "x.csv"),
        f"--out {a_file / 'sub' / 'x.csv'}: cannot make its folder (a part of its folder is a file)",
    )
    (tmp_path / ".x.csv.partial").mkdir()  # where the table is written before it takes its name
    refused(lambda: export_csv(block_log, tmp_path / "x.csv"), f"--out {tmp_path / 'x.csv'}: cannot write the table (")


def test_a_log_path_that_is_not_a_regular_file(tmp_path):
    fifo = tmp_path / "run.mcap"
    os.mkfifo(fifo)
    refused(lambda: read_log(fifo), f"{fifo}: not a regular file, so not an MCAP log")


def test_log_time_bases_refused(tmp_path):
    refused(lambda: TimeBase("utc", 0.0), "--log-time: 'utc' is not one of")
    refused(lambda: TimeBase("sim", -1.0), "--log-time sim: the run starts at t = -1 s")


def test_pandas_missing(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # what import finds when the extra is not installed
    refused(lambda: import_pandas("Result.to_pandas"), "Result.to_pandas needs pandas: pip install 'fuzzyslip[pandas]'")


# --- studies: design and calibration files, plant choices ----------------------------------------

CASE1 = (REPO / "scenarios" / "paper_case1.toml").as_posix()


def design(**sweep_keys):
    sweep = {"scenario": CASE1} | sweep_keys
    return {"sweep": {k: v for k, v in sweep.items() if v is not None}, "parameters": {"fuzzy.gamma": [1.0, 2.0]}}


def with_parameters(data, **parameters):
    return data | {"parameters": parameters}


@pytest.mark.parametrize(
    "data, fragment",
    [
        (design(stop_time="long"), "[sweep].stop_time = 'long' has the wrong type"),
        (design(scenario=None), "[sweep] is missing the key 'scenario'"),
        (design(samples=4), "[sweep].samples and seed apply to random mode only"),
        (
            with_parameters(design(mode="random", samples=4), **{"fuzzy.gamma": {"low": 2.0, "high": 1.0}}),
            "a range needs numbers low < high, got low = 2.0, high = 1.0",
        ),
        (
            with_parameters(
                design(mode="random", samples=4), **{"fuzzy.gamma": {"low": 1.0, "high": 2.0, "scale": "cubic"}}
            ),
            "scale = 'cubic' must be one of",
        ),
        (
            with_parameters(
                design(mode="random", samples=4), **{"fuzzy.gamma": {"low": 0.0, "high": 2.0, "scale": "log"}}
            ),
            "a log range needs low > 0, got 0.0",
        ),
        (
            with_parameters(design(), plant=["NativePlant", 3]),
            '[parameters]."plant": must list model names or file paths',
        ),
        (
            with_parameters(design(), **{"fuzzy.gamma": []}),
            '[parameters]."fuzzy.gamma": must be a non-empty list of values',
        ),
    ],
)
def test_design_refusals(data, fragment):
    message = refused(lambda: design_from_dict(data, Path("/studies/d.toml")), fragment)
    assert message.startswith("/studies/d.toml: "), message


def test_a_design_point_naming_an_event_the_scenario_lacks():
    data = with_parameters(design(), **{"events[3].time": [12.0]})
    study = design_from_dict(data, Path("/studies/d.toml"))
    scenario, error = prepared_point(study, {"events[3].time": 12.0})
    assert scenario is None
    assert error == f'/studies/d.toml: [parameters]."events[3].time": {CASE1} has 1 events', error
    row = run_point((study, 0, {"events[3].time": 12.0}, (None, error), {}, "/nowhere", None))
    assert row["status"] == error and row["run"] == 0


def test_a_design_point_whose_system_has_no_roles(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    text = 'name = "blocks"\nconnections = ["a.y -> b.u"]\n[run]\nstop_time = 0.1\nstep = 0.01\n' + "".join(
        f'[instances.{name}]\nfmu = "{(folder / f"Block{name.upper()}.fmu").as_posix()}"\n' for name in "ab"
    )
    (tmp_path / "blocks.toml").write_text(text)
    study = design_from_dict({"sweep": {"scenario": "blocks.toml"}, "parameters": {"a.k": [1.0]}}, tmp_path / "d.toml")
    prepared = prepared_point(study, {"a.k": 1.0})
    staged = {str(path): str(path) for path in block_paths(folder).values()}
    row = run_point((study, 0, {"a.k": 1.0}, prepared, staged, str(tmp_path / "no_models"), None))
    assert row["status"] == f"{tmp_path / 'blocks.toml'}: no plant and trajectory roles, so no quality indices"


def calibration(**changes):
    data = {
        "calibrate": {"name": "fit"},
        "parameters": {"plant.rolling_resistance": {"low": 0.01, "high": 0.1}},
        "targets": [{"scenario": CASE1, "paper": 1}],
    }
    for key, value in changes.items():
        section, _, name = key.partition("__")
        if section == "targets":
            data["targets"][0] = {k: v for k, v in (data["targets"][0] | {name: value}).items() if v is not None}
        elif section == "parameters":
            data["parameters"] = value
        else:
            data["calibrate"][name] = value
    return data


@pytest.mark.parametrize(
    "data, fragment",
    [
        (calibration(calibrate__runner="cluster"), "[calibrate].runner = 'cluster' must be fmi or in-process"),
        (calibration(calibrate__maxiter=0), "[calibrate].maxiter must be a whole number >= 1"),
        (calibration(calibrate__popsize=2.5), "[calibrate].popsize must be a whole number >= 1"),
        (
            calibration(parameters={"rolling_resistance": {"low": 0.01, "high": 0.1}}),
            "[parameters].\"rolling_resistance\": a parameter is 'instance.variable'",
        ),
        (calibration(targets__scenario=None), "targets[0] is missing the key 'scenario'"),
        (
            calibration(targets__scenario="/nowhere/s.toml"),
            "targets[0].scenario: /nowhere/s.toml: scenario file not found",
        ),
        (calibration(calibrate__seed=1.5), "[calibrate].seed must be a whole number, got 1.5"),
        (calibration(calibrate__name=3), "[calibrate].name must be a string, got 3"),
        (
            calibration(targets__heading_weight=float("nan")),
            "targets[0].heading_weight must be a finite number, got nan",
        ),
    ],
)
def test_calibration_refusals(data, fragment):
    message = refused(lambda: calibration_from_dict(data, Path("/studies/c.toml")), fragment)
    assert message.startswith("/studies/c.toml: "), message


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("t,x,y\n0,0,0\n", "a reference trajectory needs the columns t, x, y, phi (missing: phi)"),
        (
            "t,x,y,phi\n0,0,0,north\n",
            "a reference trajectory holds numbers only (could not convert string to float: 'north')",
        ),
    ],
)
def test_reference_trajectories_refused(tmp_path, text, fragment):
    reference = tmp_path / "ref.csv"
    reference.write_text(text)
    data = calibration(targets__paper=None, targets__reference=str(reference))
    refused(lambda: calibration_from_dict(data, tmp_path / "c.toml"), f"{reference}: {fragment}")


def test_reference_logs_without_a_plant_pose(block_log, tmp_path):
    no_plant = remade(block_log, tmp_path / "noplant.mcap")
    refused(
        lambda: reference_trajectory(no_plant), f"{no_plant}: the log has no plant-role instance to take x, y, phi from"
    )
    plant_a = remade(block_log, tmp_path / "planta.mcap", metadata=with_roles({"plant": "a"}))
    refused(lambda: reference_trajectory(plant_a), f"{plant_a}: the log holds no x, y, phi of its plant 'a'")


def test_a_calibrated_value_with_no_table_to_go_into(tmp_path):
    scenario = tmp_path / "inline.toml"
    text = Path(CASE1).read_text()
    scenario.write_text(
        text.replace("[instances.plant]", "[instances.plant]\n# the table header above is moved").replace(
            "[instances.plant]\n", "[instances . plant]\n", 1
        )
    )
    fit = calibration_from_dict(calibration(targets__scenario=str(scenario)), tmp_path / "c.toml")
    message = f"{scenario}: no [instances.plant] table to write plant.rolling_resistance into"
    refused(lambda: calibrated_scenario_text(fit.targets[0], {"plant.rolling_resistance": 0.05}, fit), message)
    # said before the fit: no evaluation ran, nothing was written
    refused(lambda: run_calibration(fit, tmp_path / "out"), message)
    assert not (tmp_path / "out").exists()


def test_plant_choices_refused(tmp_path):
    refused(lambda: PlantChoice.parse("Plnt"), "plant 'Plnt': neither an FMU file (.fmu) nor one of our models (")
    refused(
        lambda: PlantChoice.parse("NativePlant,v=speed"),
        "plant 'NativePlant,v=speed': a plant map applies to an FMU file, not to our model NativePlant",
    )
