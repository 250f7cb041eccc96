"""Refusals of the Python API, the command line's option checks, the executors, FMUs, our
builders, the paper layer and of machines without a tool, that the coverage report found no test
reaching (docs/testing.md, "Coverage"), each with its message."""

from __future__ import annotations

import dataclasses
import re
import shutil
import socket
import sysconfig
from pathlib import Path

import pytest
from conftest import REPO
from crafted import (
    SOURCE,
    edited,
    fmu_with_model_description,
    on_blocks,
    refused,
    remade,
)
from mcap.reader import make_reader
from mcap.records import Schema

from fuzzyslip.api.run import run
from fuzzyslip.api.scenario import as_scenario
from fuzzyslip.cli import main
from fuzzyslip.cosim.c_build import compile_c
from fuzzyslip.cosim.execution import RunOptions, run_system
from fuzzyslip.cosim.executors import DaskCluster, LocalPool
from fuzzyslip.cosim.fmu import FmuInstance
from fuzzyslip.cosim.fmu_info import load_model_description
from fuzzyslip.cosim.mcap_log import LiveView, LogLayout, TimeBase
from fuzzyslip.cosim.scenario import MapEntry
from fuzzyslip.cosim.scenario_reader import (
    scenario_from_dict,
)
from fuzzyslip.cosim.signal_codec import decode_messages
from fuzzyslip.cosim.system import resolve_fmu_paths
from fuzzyslip.models.build import build_fmus, build_slave_fmu
from fuzzyslip.models.catalogue import CATALOGUE
from fuzzyslip.models.contract import resolve_plant_map
from fuzzyslip.models.model_description import complete_model_description
from fuzzyslip.models.native_host import format_environment
from fuzzyslip.models.wine import wine_command
from fuzzyslip.paper.foxglove_layout import paper_layout
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.log_indices import log_indices
from fuzzyslip.paper.report import update_document
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import file_named_in, paper_case
from fuzzyslip.paper.scenarios import load_scenario as paper_load_scenario
from fuzzyslip.studies.compare import compare_plants

# --- the Python API and the command line's option checks ---------------------------------------


def test_api_refusals(tmp_path):
    case = as_scenario("paper_case1")
    refused(lambda: run(case, fmi_version=4), "fmi_version = 4: must be one of 2, 3")
    refused(lambda: run(case, log=tmp_path), f"log = '{tmp_path}': is a folder; give the log file's path")
    refused(
        lambda: case.save(tmp_path),
        f"{tmp_path}: is a folder; give the scenario file's path (e.g. {tmp_path / 'paper_case1'}.toml)",
    )
    (tmp_path / "Their.fmu").write_bytes(b"")  # only named: to_toml reads no FMU
    refused(
        lambda: case.with_plant(tmp_path / "Their.fmu", plant_map={"x": "pos_x"}).to_toml(),
        "instance 'plant' was swapped in with a variable map, which a scenario file holds only as "
        "[instances.plant] with fmu and map",
    )
    first, *rest = case.connections
    scaled = as_scenario(dataclasses.replace(case, connections=(dataclasses.replace(first, factor=2.0), *rest)))
    refused(
        lambda: scaled.to_toml(), f"connection '{first}' has factor 2 and offset 0, which a scenario file cannot hold"
    )


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["bench", "--long-run", "2"], "--long-run 2: must be 0 (none) or at least 5 simulated seconds"),
        (
            ["run", "paper_case1", "--plant-map", "x=pos_x"],
            "--plant-map needs --plant FMU (the plant whose variables it maps)",
        ),
        (["run", "paper_case1", "--native", "--in-process"], "--native and --in-process exclude each other"),
        (
            ["robustness", "--box", "--resume"],
            "--dask, --resume and --keep-logs apply to the robustness sweep, not to --box",
        ),
    ],
)
def test_option_checks_of_the_command_line(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and fragment in err, err


def test_reproduce_refuses_its_folders_before_it_builds_or_runs(tmp_path, capsys):
    """A wrong --scenarios or --out is named at once: no FMU is built (the --fmu-dir folder is not
    made), no run starts."""
    a_file = tmp_path / "a_file"
    a_file.write_text("a file\n")
    (tmp_path / "empty").mkdir()
    fmus = tmp_path / "fmus"
    for options, fragment in (
        (
            ["--scenarios", str(tmp_path / "empty")],
            f"{tmp_path / 'empty' / 'paper_case1.toml'}: scenario file not found",
        ),
        (["--out", str(a_file)], f"--out {a_file}: is a file; give a folder for the logs and the report"),
        (
            ["--out", str(a_file / "x")],
            f"--out {a_file / 'x'}: cannot make the folder (a part of its folder is a file)",
        ),
    ):
        assert main(["reproduce", "--fmu-dir", str(fmus), *options]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1 and fragment in err, err
        assert not fmus.exists()


def test_run_options_that_do_not_apply_to_an_ssp_archive(blocks_ssp, capsys):
    assert main(["run", str(blocks_ssp), "--native"]) == 2
    err = capsys.readouterr().err
    assert (
        f"{blocks_ssp}: --in-process, --plant, --plant-map, --native and --fmi-version apply to scenario files" in err
    )


# --- executors, FMUs and our builders --------------------------------------------------------------


def test_executor_sizes_refused():
    refused(lambda: LocalPool(0), "--workers: must be >= 1, got 0")
    refused(lambda: DaskCluster("local:0"), "--dask local:0: a local cluster needs at least one worker")


def test_a_model_description_fmpy_cannot_read(blocks_ssp, tmp_path):
    block = blocks_ssp.parent / "BlockA.fmu"
    broken = fmu_with_model_description(
        block, tmp_path / "Broken.fmu", lambda t: re.sub(r'valueReference="\d+"', 'valueReference="first"', t, count=1)
    )
    refused(lambda: load_model_description(broken), f"{broken}: broken modelDescription.xml (invalid literal for int()")


def test_an_fmu_whose_instantiate_returns_null(blocks_ssp, tmp_path):
    block = blocks_ssp.parent / "BlockA.fmu"
    other = fmu_with_model_description(
        block, tmp_path / "BlockA.fmu", lambda t: re.sub(r'guid="[^"]*"', 'guid="{not-its-guid}"', t)
    )
    message = refused(
        lambda: FmuInstance("a", other, tmp_path / "x").instantiate(),
        "instance 'a' (BlockA.fmu): fmi2Instantiate failed: ",
    )
    assert "GUID" in message, message


def test_a_contract_variable_of_another_type(feedthrough):
    folder, _ = feedthrough
    fmu = folder / "Feedthrough.fmu"
    md = load_model_description(fmu)
    refused(
        lambda: resolve_plant_map(md, [MapEntry.parse("tau_left", "Int32_input", "--plant-map tau_left")], fmu),
        "--plant-map tau_left: 'Int32_input' is Int32, the contract needs Real (FMI 2.0) or Float64 (FMI 3.0)",
    )


def test_a_slave_declaring_a_unit_no_one_knows():
    xml = (
        b'<fmiModelDescription fmiVersion="2.0" modelName="x" guid="g"><ModelVariables>'
        b'<ScalarVariable name="v" valueReference="0" causality="output"><Real/></ScalarVariable>'
        b"</ModelVariables><ModelStructure/></fmiModelDescription>"
    )
    refused(lambda: complete_model_description(xml, {"v": "blorbs"}), "variable 'v': ", "give an SI symbol such as m")


def test_a_live_view_on_a_busy_port():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        refused(
            lambda: LiveView(LogLayout({}, {}, {}), TimeBase("sim", 0.0), port),
            f"--live {port}: cannot serve the live view on 127.0.0.1:{port} (",
        )


def test_a_schema_that_is_not_protobuf():
    schema = Schema(id=1, name="fuzzyslip.a", encoding="jsonschema", data=b"{}")
    refused(
        lambda: decode_messages(schema, [b"{}"]), "schema 'fuzzyslip.a': not a protobuf schema (encoding 'jsonschema')"
    )


def test_builder_and_host_options_refused(tmp_path):
    script = tmp_path / "slave.py"
    script.write_bytes(b"class S(Fmi2Slave):\n    name = '\xff'\n")
    refused(lambda: build_slave_fmu(script, tmp_path), f"{script}: not a Python slave script (not UTF-8 text)")
    refused(lambda: build_fmus(tmp_path, fmi_version=4), "--fmi-version: 4 is not one of 2, 3")
    refused(lambda: format_environment({"A": "1"}, "tcsh"), "--shell 'tcsh' is not one of")


# --- the paper layer ---------------------------------------------------------------------------------


def test_paper_scenario_refusals(tmp_path):
    refused(
        lambda: file_named_in(Path("/studies/d.toml"), 3, "[sweep].scenario"),
        "/studies/d.toml: [sweep].scenario must be a file name (a string), got 3",
    )
    case = paper_load_scenario(REPO / "scenarios" / "paper_case1.toml")
    refused(
        lambda: paper_case(dataclasses.replace(case, report={"paper_case": "one"})),
        "[report].paper_case must be of type int, got 'one'",
    )
    mapped = tmp_path / "mapped.toml"
    text = (REPO / "scenarios" / "paper_case1.toml").read_text()
    theirs = '[instances.kinematic]\nfmu = "Their.fmu"\nmap = { k_F = "gain" }'
    mapped.write_text(text.replace('[instances.kinematic]\nmodel = "KinematicController"', theirs))
    refused(
        lambda: paper_load_scenario(mapped),
        f"{mapped}: [instances.kinematic].map applies to an FMU file with role plant",
    )
    no_roles = dataclasses.replace(
        case, instances={n: dataclasses.replace(s, role=None) for n, s in case.instances.items()}
    )
    refused(lambda: paper_layout(no_roles), "the layout needs instances with role 'plant' and 'trajectory'")


def test_in_process_refusals(tmp_path):
    case = paper_load_scenario(REPO / "scenarios" / "paper_case1.toml")
    as_file = dataclasses.replace(case.instances["plant"], model=None, fmu=tmp_path / "Plant.fmu")
    refused(
        lambda: run_in_process(dataclasses.replace(case, instances=case.instances | {"plant": as_file})),
        "[instances.plant] uses an FMU file; the in-process run needs 'model' = one of",
    )
    unknown = dataclasses.replace(case.instances["plant"], model="RobotPlnt")
    refused(
        lambda: run_in_process(dataclasses.replace(case, instances=case.instances | {"plant": unknown})),
        "[instances.plant].model = 'RobotPlnt' is not one of",
    )
    event = dataclasses.replace(case.events[0], variable="f_rr")
    refused(
        lambda: run_in_process(dataclasses.replace(case, events=(event,))),
        f"event at t = {event.time} targets unknown variable 'plant.f_rr'",
    )


def test_documents_to_update_refused(tmp_path):
    refused(
        lambda: update_document(tmp_path, tmp_path / "missing.md"),
        f"{tmp_path / 'missing.md'}: document to update not found",
    )
    document = tmp_path / "doc.md"
    document.write_text("# no markers\n")
    refused(lambda: update_document(tmp_path, document), f"{document}: has no generated part (the markers")
    assert document.read_text() == "# no markers\n"


def test_a_comparison_whose_plant_does_not_run(fmu_dir, tmp_path):
    # the native plant's model description keeps the contract; its binary refuses the GUID it is given
    native = build_fmus(tmp_path / "native", ["NativePlant"])["NativePlant"]
    plant = fmu_with_model_description(
        native, tmp_path / "Other.fmu", lambda t: re.sub(r'guid="[^"]*"', 'guid="{other}"', t)
    )
    out = tmp_path / "compare"
    refused(
        lambda: compare_plants(
            REPO / "scenarios" / "paper_case1.toml", [str(plant)], out, fmu_dir, 0.1, 1, report=None
        ),
        f"{out / 'summary.md'}: 1 of 1 plants did not run (see the summary)",
    )
    assert "fmi2Instantiate failed" in (out / "summary.md").read_text()


def test_a_log_that_cannot_be_opened(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    scenario = scenario_from_dict(on_blocks(folder), folder / "blocks.toml")
    a_file = tmp_path / "file"
    a_file.write_text("")
    log = a_file / "run.mcap"
    refused(
        lambda: run_system(scenario, resolve_fmu_paths(scenario), RunOptions(log)),
        f"{log}: cannot write the log (a part of its folder is a file)",
    )
    refused(
        lambda: run_system(scenario, resolve_fmu_paths(scenario), RunOptions(tmp_path)),
        f"{tmp_path}: cannot write the log (Is a directory)",
    )


def test_a_log_with_no_sample_after_its_start(fmu_dir, tmp_path):
    case = paper_load_scenario(REPO / "scenarios" / "paper_case1.toml").with_overrides(stop_time=0.01)
    log = run_fmi(case, tmp_path / "case.mcap", fmu_dir, read_back=False).log_path
    with open(log, "rb") as stream:
        first = min(message.log_time for _, _, message in make_reader(stream).iter_messages())
    start_only = remade(log, tmp_path / "start.mcap", messages={first})
    refused(
        lambda: log_indices(start_only),
        f"{start_only}: the log holds no sample of both the plant and the trajectory after the start",
    )


def test_a_role_model_with_a_variable_map():
    scenario = scenario_from_dict(edited(a__role="plant"), SOURCE, CATALOGUE)
    entry = MapEntry.parse("x", "pos_x", "--plant-map x")
    refused(
        lambda: scenario.with_role_model("plant", "NativePlant", "--plant", variable_map=(entry,)),
        "--plant-map x: a variable map applies to an FMU file, not to the model NativePlant",
    )


def test_c_builds_refused(tmp_path, monkeypatch):
    broken = tmp_path / "broken.c"
    broken.write_text("int main(void) { return }\n")
    refused(lambda: compile_c(broken, tmp_path / "x", "a test"), f"{broken}: ", "failed: ")
    refused(
        lambda: compile_c(tmp_path / "missing.c", tmp_path / "x", "a test"),
        f"{tmp_path / 'missing.c'}: C source of a test not found",
    )
    monkeypatch.setattr(shutil, "which", lambda name: None)  # a machine without gcc or cc
    refused(
        lambda: compile_c(broken, tmp_path / "x", "a test"), "building a test needs a C compiler (gcc or cc) on PATH"
    )


def test_a_slave_script_pythonfmu_cannot_build(tmp_path):
    script = tmp_path / "slave.py"
    script.write_text(
        "from pythonfmu import Fmi2Slave\n\n\nclass Slave(Fmi2Slave):\n"
        "    def __init__(self, **kw):\n        raise RuntimeError('no')\n"
    )
    refused(lambda: build_slave_fmu(script, tmp_path / "out"), f"{script}: pythonfmu could not build it: ")


# --- machines without a tool (fault injection: the tools are there on this one) -------------------


def test_machines_without_the_tools(tmp_path, monkeypatch):
    import fuzzyslip.models.mujoco as mujoco
    import fuzzyslip.models.native_host as native_host

    refused(
        lambda: mujoco.installed_file("no/such/file.h"), "the installed mujoco-core wheel has no mujoco/no/such/file.h"
    )
    monkeypatch.setattr(mujoco, "installed_mujoco_version", lambda: None)
    refused(
        lambda: mujoco.mujoco_version(),
        "building MujocoPlant needs the mujoco-core wheel: pip install 'fuzzyslip[mujoco]'",
    )
    monkeypatch.setattr(native_host, "win64_compiler", lambda: None)
    refused(
        lambda: native_host.build_host(tmp_path, windows=True),
        "building the Windows C host needs x86_64-w64-mingw32-gcc on PATH",
    )
    monkeypatch.setattr(sysconfig, "get_config_var", lambda name: None)
    refused(lambda: native_host.libpython(), "this Python is built without a shared libpython")
    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.setattr(Path, "exists", lambda self: False)
    refused(lambda: wine_command(), "running the win64 binaries needs Wine (apt-get install wine64)")


def test_a_role_key_naming_no_model():
    data = edited(a__role="plant") | {"plant": "RobotPlnt"}
    refused(
        lambda: scenario_from_dict(data, SOURCE, CATALOGUE), f"{SOURCE}: plant RobotPlnt: neither one of the models ("
    )
