"""Refusals the coverage report found no test reaching (docs/testing.md, "Coverage"): each given
the input that makes it, and its message checked. They are called in-process where the refusal
lives (the command line's one-line form of a FuzzyslipError is tested by the bad-input suite).
"""

from __future__ import annotations

import copy
import dataclasses
import html
import json
import os
import re
import shutil
import socket
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from conftest import REPO
from mcap.reader import make_reader
from mcap.records import Schema
from mcap.writer import Writer

from fuzzyslip.api.result import import_pandas, result_of_log
from fuzzyslip.api.run import run
from fuzzyslip.api.scenario import as_scenario
from fuzzyslip.cli import main
from fuzzyslip.cosim.archives import checked_xml, open_archive, read_member, safe_extract
from fuzzyslip.cosim.c_build import compile_c
from fuzzyslip.cosim.csv_export import export_csv
from fuzzyslip.cosim.errors import FuzzyslipError
from fuzzyslip.cosim.execution import RunOptions, run_system
from fuzzyslip.cosim.executors import DaskCluster, LocalPool
from fuzzyslip.cosim.fmu import FmuInstance
from fuzzyslip.cosim.fmu_info import load_model_description
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.mcap_log import LiveView, LogLayout, TimeBase
from fuzzyslip.cosim.model_exchange import ModelExchangeOptions
from fuzzyslip.cosim.scenario import Connection, Event, MapEntry, check_time_grid
from fuzzyslip.cosim.scenario_reader import (
    check_event_target,
    check_keys,
    check_start_value,
    load_scenario,
    read_toml,
    scenario_from_dict,
)
from fuzzyslip.cosim.signal_codec import decode_messages
from fuzzyslip.cosim.ssp import export_ssp, scenario_from_ssp
from fuzzyslip.cosim.system import build_system, resolve_fmu_paths
from fuzzyslip.models.build import build_fmus, build_slave_fmu
from fuzzyslip.models.catalogue import CATALOGUE
from fuzzyslip.models.contract import resolve_plant_map
from fuzzyslip.models.model_description import complete_model_description
from fuzzyslip.models.native_host import format_environment
from fuzzyslip.models.trivial_fmus import algebraic, build_trivial_fmu
from fuzzyslip.models.typed_fmus import FEEDTHROUGH, build_typed_fmu
from fuzzyslip.models.wine import wine_command
from fuzzyslip.paper.foxglove_layout import paper_layout
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.log_indices import log_indices
from fuzzyslip.paper.report import update_document
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import file_named_in, paper_case
from fuzzyslip.paper.scenarios import load_scenario as paper_load_scenario
from fuzzyslip.studies.calibrate import calibrated_scenario_text, calibration_from_dict, reference_trajectory
from fuzzyslip.studies.compare import PlantChoice, compare_plants
from fuzzyslip.studies.sweep import design_from_dict, prepared_point, run_point


def refused(call, *fragments):
    """``call()`` raises a FuzzyslipError of the user's kind (exit 2) whose one line holds
    every fragment; returns the message."""
    with pytest.raises(FuzzyslipError) as error:
        call()
    message = str(error.value)
    assert "\n" not in message, message
    for fragment in fragments:
        assert fragment in message, message
    return message


# --- archives: FMUs and SSP archives as a user may hand them ---------------------------------


def zip_of(path: Path, members: dict, symlinks=()) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        for name in symlinks:
            info = zipfile.ZipInfo(name)
            info.external_attr = 0o120777 << 16  # a symbolic link's mode
            archive.writestr(info, "/etc/passwd")
    return path


def test_an_archive_that_is_not_a_regular_file(tmp_path):
    fifo = tmp_path / "pipe.fmu"
    os.mkfifo(fifo)
    refused(lambda: open_archive(fifo, "modelDescription.xml", "FMU"), f"{fifo}: not a regular file, so not an FMU")
    refused(lambda: safe_extract(fifo, tmp_path / "x"), f"{fifo}: not a regular file, so not an archive to extract")


def test_an_archive_holding_a_member_twice(tmp_path):
    path = tmp_path / "twice.fmu"
    with pytest.warns(UserWarning, match="Duplicate name"):
        zip_of(path, {"modelDescription.xml": "<a/>", "binaries/x.so": "1"} | {})
        with zipfile.ZipFile(path, "a") as archive:
            archive.writestr("binaries/x.so", "2")
    refused(
        lambda: open_archive(path, "modelDescription.xml", "FMU"),
        f"{path}: the archive holds 'binaries/x.so' more than once",
    )


def test_a_member_larger_than_read(tmp_path):
    path = zip_of(tmp_path / "big.fmu", {"modelDescription.xml": "<a>" + "x" * 5000 + "</a>"})
    with zipfile.ZipFile(path) as archive:
        refused(
            lambda: read_member(archive, path, "modelDescription.xml", limit=100),
            "declares 5007 bytes, more than the 100 read",
        )


def test_a_member_whose_declared_size_lies(tmp_path):
    # zipfile stops a member at its declared size and then checks its CRC: a size that lies is a
    # member that does not decompress (so "holds more than the bytes read" is only a guard)
    path = zip_of(tmp_path / "lies.fmu", {"modelDescription.xml": "<a>" + "x" * 5000 + "</a>"})
    with zipfile.ZipFile(path) as archive:
        archive.getinfo("modelDescription.xml").file_size = 10  # what a crafted central directory says
        refused(
            lambda: read_member(archive, path, "modelDescription.xml", limit=100),
            "modelDescription.xml does not decompress (Bad CRC-32",
        )


def corrupted(path: Path, member: str) -> Path:
    """``path`` with the compressed bytes of ``member`` overwritten (its CRC then fails)."""
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo(member)
    data = bytearray(path.read_bytes())
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    data[start : start + info.compress_size] = bytes(info.compress_size)
    path.write_bytes(bytes(data))
    return path


def test_a_member_that_does_not_decompress(tmp_path):
    path = corrupted(
        zip_of(tmp_path / "bad.fmu", {"modelDescription.xml": "<a>" + "xy" * 500 + "</a>"}), "modelDescription.xml"
    )
    with zipfile.ZipFile(path) as archive:
        refused(
            lambda: read_member(archive, path, "modelDescription.xml"),
            f"{path}: modelDescription.xml does not decompress",
        )
    refused(lambda: safe_extract(path, tmp_path / "x"), f"{path}: modelDescription.xml does not decompress")


@pytest.mark.parametrize(
    "xml, fragment",
    [
        (b"\xef\xbb\xbf<?xml version='1.0' encoding='utf-8'?>\x00<a/>", "modelDescription.xml is not"),
        (b"<?xml version='1.0'?>\n<!DOCTYPE a [<!ENTITY e 'x'>]>\n<a>&e;</a>", "declares a DTD (entities)"),
        (b"<?xml version='1.0'?>\n<!DOCTYPE a SYSTEM 'a.dtd'>\n<a/>", "declares a DTD (entities)"),
    ],
)
def test_xml_members_refused(tmp_path, xml, fragment):
    path = zip_of(tmp_path / "x.fmu", {"modelDescription.xml": xml})
    with zipfile.ZipFile(path) as archive:
        refused(lambda: checked_xml(archive, path, "modelDescription.xml"), f"{path}: ", fragment)


def test_xml_that_lxml_refuses_as_a_value_error(tmp_path):
    # a str document with an encoding declaration is a ValueError in lxml, not a syntax error
    path = zip_of(tmp_path / "x.fmu", {"modelDescription.xml": "<a/>"})
    from lxml import etree

    with zipfile.ZipFile(path) as archive, pytest.MonkeyPatch.context() as patch:
        patch.setattr(etree, "fromstring", lambda data, parser: (_ for _ in ()).throw(ValueError("bad")))
        refused(
            lambda: checked_xml(archive, path, "modelDescription.xml"), "modelDescription.xml is not readable XML (bad)"
        )


def test_an_unreadable_archive_to_extract(tmp_path):
    path = tmp_path / "junk.fmu"
    path.write_bytes(b"PK\x03\x04 not a zip at all")
    refused(lambda: safe_extract(path, tmp_path / "x"), f"{path}: not a readable zip archive")


def test_extraction_refuses_bombs_and_links(tmp_path, monkeypatch):
    import fuzzyslip.cosim.archives as archives

    monkeypatch.setattr(archives, "MAX_EXTRACTED_BYTES", 1000)
    declared = zip_of(tmp_path / "declared.fmu", {"a": "x" * 600, "b": "y" * 600})
    refused(lambda: safe_extract(declared, tmp_path / "d"), "its members declare", "FUZZYSLIP_MAX_EXTRACT_MB")
    lying = zip_of(tmp_path / "lying.fmu", {"a": "x" * 5000})
    data = bytearray(lying.read_bytes())
    central = data.rindex(b"PK\x01\x02")  # the central directory's entry of "a": its uncompressed size
    data[central + 24 : central + 28] = (10).to_bytes(4, "little")
    lying.write_bytes(bytes(data))
    refused(lambda: safe_extract(lying, tmp_path / "l"), f"{lying}: a does not decompress (Bad CRC-32")
    link = zip_of(tmp_path / "link.fmu", {"modelDescription.xml": "<a/>"}, symlinks=["binaries/libx.so"])
    refused(lambda: safe_extract(link, tmp_path / "k"), "refused to extract 'binaries/libx.so', a symbolic link")


def test_extraction_that_cannot_write(tmp_path):
    path = zip_of(tmp_path / "ok.fmu", {"modelDescription.xml": "<a/>"})
    target = tmp_path / "target"
    target.mkdir()
    (target / "modelDescription.xml").mkdir()  # a folder where the member must go
    refused(lambda: safe_extract(path, target), f"{path}: cannot extract modelDescription.xml")


# --- scenario files ---------------------------------------------------------------------------

SCENARIO = {
    "name": "s",
    "run": {"stop_time": 1.0, "step": 0.01},
    "instances": {"a": {"fmu": "A.fmu"}, "b": {"fmu": "B.fmu"}},
    "connections": ["a.y -> b.u"],
}


def edited(**changes):
    """A copy of SCENARIO: ``key=value`` replaces a top-level key, ``a__key=value`` a key of
    instance a."""
    data = copy.deepcopy(SCENARIO)
    for key, value in changes.items():
        if "__" in key:
            instance, field = key.split("__")
            data["instances"][instance][field] = value
        else:
            data[key] = value
    return data


SOURCE = Path("/scenarios/s.toml")


@pytest.mark.parametrize(
    "data, catalogue, fragment",
    [
        (edited(a__interface="fmi"), None, "[instances.a].interface = 'fmi' must be one of cs, me"),
        (edited(a__interface="me", a__rtol=0.0), None, "[instances.a].rtol must be > 0, got 0.0"),
        (edited(a__interface="me", a__max_step=-1.0), None, "[instances.a].max_step must be > 0, got -1.0"),
        (edited(a__role="plnt"), CATALOGUE, "[instances.a].role = 'plnt' must be one of"),
        (edited(a__start={"k": {"x": 1}}), None, "[instances.a.start].k must be a number, boolean or string"),
        (
            edited(instances={"a": {"model": "RobotPlant", "map": {"v": "speed"}}, "b": {"fmu": "B.fmu"}}),
            CATALOGUE,
            "[instances.a].map applies to an FMU file, not to a model",
        ),
        (edited(events=[{"time": 0.5, "variable": "bu", "value": 1.0}]), None, "events[0].variable = 'bu' must read"),
        (edited(a__map={"v": 3}), None, "[instances.a.map].v: must read OURS=THEIRS[:UNIT], got 3"),
        (edited(a__map={"v": ":m/s"}), None, "must read OURS=THEIRS[:UNIT], got ':m/s'"),
    ],
)
def test_scenario_refusals(data, catalogue, fragment):
    message = refused(lambda: scenario_from_dict(data, SOURCE, *([catalogue] if catalogue else [])), fragment)
    assert message.startswith(str(SOURCE)), message


def test_start_values_and_events_of_the_wrong_kind():
    refused(
        lambda: check_start_value("blob", "Binary", "parameter", "zz", "here"),
        "here: blob is Binary, give its bytes in hex, got 'zz'",
    )
    assert check_start_value("blob", "Binary", "parameter", "0aff", "here") == b"\x0a\xff"
    event = Event(0.5, "b", "u", "set", "fast", 0.0)
    refused(
        lambda: check_event_target(event, "Float64", "input", False, "here"),
        "here: event at t = 0.5 targets 'b.u', a Float64: its value must be a number, got 'fast'",
    )
    refused(lambda: check_keys([1], ("a",), "[logging]", "f.toml"), "f.toml: [logging] must be a table")


def test_scenario_files_that_cannot_be_read(tmp_path):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    refused(lambda: read_toml(fifo, "scenario"), f"{fifo}: not a regular file, so not a scenario file")
    from fuzzyslip.cosim.scenario_reader import MAX_TEXT_BYTES

    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_TEXT_BYTES + 1))
    refused(lambda: read_toml(big, "scenario"), f"{big}: larger than the {MAX_TEXT_BYTES // 2**20} MiB a scenario file")
    under_a_file = big / "s.toml"  # a path through a file: not "not found", an OSError of its own
    refused(
        lambda: read_toml(under_a_file, "scenario"), f"{under_a_file}: cannot read the scenario file (Not a directory)"
    )


def test_an_fmu_given_as_the_scenario(tmp_path):
    fmu = tmp_path / "Plant.fmu"
    fmu.write_bytes(b"PK")
    refused(lambda: load_scenario(fmu), f"{fmu}: is an FMU, not a scenario: name it in a scenario's [instances]")


def test_time_grids_refused():
    refused(lambda: check_time_grid(0.0, 1e308, 1e-3, "here"), "here: the run would take", "more than the")


def test_role_and_interface_changes_refused():
    scenario = scenario_from_dict(edited(a__role="plant"), SOURCE, CATALOGUE)
    refused(
        lambda: scenario.with_role_model("controller", "RobotPlant", "--controller"),
        f"--controller: {SOURCE} has no instance with role 'controller' to replace",
    )
    refused(
        lambda: scenario.with_role_model("plant", "RobotPlnt", "--plant"),
        "--plant RobotPlnt: neither one of the models (",
        "nor an .fmu file",
        "did you mean 'RobotPlant'",
    )
    refused(lambda: scenario.with_interface("a", "fmu"), "interface 'fmu' must be one of cs, me")


def test_models_without_a_builder(tmp_path):
    data = edited(instances={"a": {"model": "RobotPlant"}, "b": {"model": "RobotPlant"}})
    scenario = scenario_from_dict(data, SOURCE, CATALOGUE)
    refused(
        lambda: resolve_fmu_paths(scenario), f"{SOURCE}: names models (RobotPlant) but no builder for them was given"
    )


@pytest.fixture(scope="module")
def feedthrough(tmp_path_factory):
    """Two instances of the FMI 3.0 FMU with an input and an output of every type."""
    folder = tmp_path_factory.mktemp("typed")
    fmu = build_typed_fmu(FEEDTHROUGH, folder)
    data = copy.deepcopy(SCENARIO) | {"instances": {"a": {"fmu": str(fmu)}, "b": {"fmu": str(fmu)}}}
    return folder, scenario_from_dict(data, folder / "typed.toml")


@pytest.mark.parametrize(
    "connection, fragment",
    [
        (Connection("a", "Binary_output", "b", "Binary_input"), "'Binary_output' is Binary; connections of Binary"),
        (
            Connection("a", "Int32_output", "b", "Int32_input", 2.0, 1.0),
            "a linear transformation needs floating-point variables, not Int32",
        ),
    ],
)
def test_connections_the_engine_does_not_make(feedthrough, tmp_path, connection, fragment):
    folder, scenario = feedthrough
    scenario = dataclasses.replace(scenario, connections=(connection,))
    refused(
        lambda: build_system(scenario, tmp_path, resolve_fmu_paths(scenario)), f"connection '{connection}'", fragment
    )


# --- SSP archives -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def blocks_ssp(tmp_path_factory):
    """Two algebraic blocks (a.y -> b.u, a start value) exported as an SSP archive."""
    folder = tmp_path_factory.mktemp("ssp")
    paths = {name: build_trivial_fmu(algebraic(name), folder) for name in ("BlockA", "BlockB")}
    data = copy.deepcopy(SCENARIO) | {
        "instances": {"a": {"fmu": str(paths["BlockA"]), "start": {"k": 2.0}}, "b": {"fmu": str(paths["BlockB"])}}
    }
    scenario = scenario_from_dict(data, folder / "blocks.toml")
    return export_ssp(scenario, folder / "blocks.ssp", {"a": paths["BlockA"], "b": paths["BlockB"]})


def rewritten(archive: Path, out: Path, ssd=None, annotation=None, members=None) -> Path:
    """``archive`` copied to ``out`` with SystemStructure.ssd's text passed through ``ssd``, the
    fuzzyslip annotation's JSON (a dict) through ``annotation``, other members replaced."""
    members = dict(members or {})
    with zipfile.ZipFile(archive) as source, zipfile.ZipFile(out, "w") as target:
        for info in source.infolist():
            data = members.pop(info.filename, source.read(info))
            if info.filename == "SystemStructure.ssd":
                text = data.decode()
                if annotation is not None:
                    start = text.index("json=") + 6
                    end = text.index('"', start)
                    extra = json.loads(html.unescape(text[start:end]))
                    text = text[:start] + html.escape(annotation(extra), quote=True) + text[end:]
                data = (ssd(text) if ssd else text).encode()
            if data is not None:
                target.writestr(info.filename, data)
        for name, data in members.items():
            target.writestr(name, data)
    return out


def with_keys(**changes):
    return lambda extra: json.dumps(extra | changes)


@pytest.mark.parametrize(
    "annotation, fragment",
    [
        (with_keys(algorithm="gauss"), "the fuzzyslip annotation's algorithm 'gauss' is not one of"),
        (with_keys(order=["a"]), "the fuzzyslip annotation's order ['a'] is not every component once (a, b)"),
        (with_keys(roles=["plant"]), "the fuzzyslip annotation's roles is not a table"),
        (with_keys(report="case 1"), "the fuzzyslip annotation's report is not a table"),
        (with_keys(steps=[0.01]), "the fuzzyslip annotation's steps is not a table"),
        (with_keys(roles={"plant": "c"}), "the fuzzyslip annotation's role 'plant' names no component ('c')"),
        (with_keys(steps={"a": 0}), "the fuzzyslip annotation's steps['a'] = 0 is not a step > 0 of a component"),
        (with_keys(loop_max_iterations=2.5), "the fuzzyslip annotation's loop_max_iterations = 2.5 is not of its kind"),
        (
            with_keys(events=[{"time": -1.0, "instance": "b", "variable": "u", "action": "set", "value": 1.0}]),
            "the fuzzyslip annotation's events[0].time = -1.0 is not a time of the run",
        ),
        (
            with_keys(events=[{"time": 0.5, "instance": "c", "variable": "u", "action": "set", "value": 1.0}]),
            "the fuzzyslip annotation's events[0] ('set' of 'c') does not read",
        ),
        (with_keys(events=[{"when": 0.5}]), "the fuzzyslip annotation's events do not read ("),
        (lambda extra: "{not json", "the fuzzyslip annotation of SystemStructure.ssd is not JSON ("),
        (lambda extra: "[1, 2]", "the fuzzyslip annotation of SystemStructure.ssd is not a JSON object"),
        (with_keys(step="fast"), "the annotation's step 'fast' is not a number"),
        (with_keys(step=None), "the archive gives no step size; pass --stop-time and --step"),
    ],
)
def test_ssp_annotations_refused(blocks_ssp, tmp_path, annotation, fragment):
    archive = rewritten(blocks_ssp, tmp_path / "edited.ssp", annotation=annotation)
    refused(lambda: scenario_from_ssp(archive, tmp_path / "x"), f"{archive}: ", fragment)


@pytest.mark.parametrize(
    "ssd, members, fragment",
    [
        (
            lambda t: t.replace('stopTime="1.0"', 'stopTime="INF"'),
            None,
            "DefaultExperiment stopTime = 'INF' is not a finite number",
        ),
        (
            lambda t: t.replace(
                'endConnector="u"/>', 'endConnector="u"><ssc:LinearTransformation factor="-INF"/></ssd:Connection>'
            ),
            None,
            "connection a.y -> b.u: LinearTransformation factor = '-INF' is not a finite number",
        ),
        (
            lambda t: t.replace('source="resources/BlockA.fmu"', 'source="../BlockA.fmu"'),
            None,
            "component 'a' names '../BlockA.fmu', outside the archive",
        ),
        (None, {"resources/BlockA.fmu": b"not a zip"}, "resources/BlockA.fmu (component 'a'): not an FMU"),
        (lambda t: t.replace("<ssd:Elements>", "<ssd:Elements><ssd:Bogus/>"), None, "invalid SystemStructure.ssd ("),
        (
            lambda t: re.sub(r'<ssd:Component name="b".*?</ssd:Component>', '<ssd:System name="b"/>', t, flags=re.S),
            None,
            "element 'b' is not an FMU component (nested systems and signal dictionaries are not supported)",
        ),
    ],
)
def test_ssp_structures_refused(blocks_ssp, tmp_path, ssd, members, fragment):
    archive = rewritten(blocks_ssp, tmp_path / "edited.ssp", ssd=ssd, members=members)
    refused(lambda: scenario_from_ssp(archive, tmp_path / "x"), f"{archive}: ", fragment)


def test_an_ssp_parameter_naming_no_component(blocks_ssp, tmp_path):
    with zipfile.ZipFile(blocks_ssp) as source:
        ssv = source.read("resources/start_values.ssv").decode()
    archive = rewritten(
        blocks_ssp,
        tmp_path / "edited.ssp",
        members={"resources/start_values.ssv": ssv.replace('name="a.k"', 'name="c.k"').encode()},
    )
    refused(lambda: scenario_from_ssp(archive, tmp_path / "x"), f"{archive}: parameter 'c.k' names no component")


def test_an_export_naming_a_variable_the_fmu_lacks(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    paths = {"a": folder / "BlockA.fmu", "b": folder / "BlockB.fmu"}
    data = copy.deepcopy(SCENARIO) | {"instances": {"a": {"fmu": str(paths["a"])}, "b": {"fmu": str(paths["b"])}}}
    data["connections"] = ["a.yy -> b.u"]
    scenario = scenario_from_dict(data, folder / "blocks.toml")
    refused(
        lambda: export_ssp(scenario, tmp_path / "x.ssp", paths),
        "connection 'a.yy -> b.u': instance 'a' has no variable 'yy'",
        "did you mean 'y'",
    )


# --- logs -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def block_log(tmp_path_factory, blocks_ssp):
    """A real fuzzyslip log of the two blocks (1 s, 100 steps), written by the engine."""
    folder = blocks_ssp.parent
    data = copy.deepcopy(SCENARIO) | {
        "instances": {"a": {"fmu": str(folder / "BlockA.fmu")}, "b": {"fmu": str(folder / "BlockB.fmu")}}
    }
    scenario = scenario_from_dict(data, folder / "blocks.toml")
    log = tmp_path_factory.mktemp("log") / "blocks.mcap"
    run_system(scenario, resolve_fmu_paths(scenario), RunOptions(log))
    return log


def remade(log: Path, out: Path, metadata=None, channel_metadata=None, messages=True) -> Path:
    """``log`` written again to ``out`` by the mcap library: each metadata record through
    ``metadata(name, dict)`` (None drops it), each channel's metadata through
    ``channel_metadata(topic, dict)``, the messages kept, dropped, or those of the log times
    ``messages`` (a set) kept."""
    with open(log, "rb") as stream, open(out, "wb") as sink:
        reader = make_reader(stream)
        summary = reader.get_summary()
        writer = Writer(sink)
        writer.start()
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channels = {
            cid: writer.register_channel(
                c.topic,
                c.message_encoding,
                schemas.get(c.schema_id, 0),
                channel_metadata(c.topic, dict(c.metadata)) if channel_metadata else dict(c.metadata),
            )
            for cid, c in summary.channels.items()
        }
        for record in reader.iter_metadata():
            kept = metadata(record.name, dict(record.metadata)) if metadata else dict(record.metadata)
            if kept is not None:
                writer.add_metadata(record.name, kept)
        for _, channel, message in reader.iter_messages() if messages else ():
            if messages is True or message.log_time in messages:
                writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()
    return out


def without_scenario(name, record):
    return None if name == "fuzzyslip.scenario" else record


def with_roles(roles):
    return lambda name, record: record | {"roles": json.dumps(roles)} if name == "fuzzyslip.scenario" else record


def test_logs_without_the_scenario_record(block_log, tmp_path):
    log = remade(block_log, tmp_path / "foreign.mcap", metadata=without_scenario)
    not_ours = f"{log}: not a fuzzyslip log (no fuzzyslip.scenario metadata)"
    refused(lambda: export_csv(log, tmp_path / "x.csv"), not_ours)
    refused(lambda: read_log(log), not_ours)
    refused(lambda: log_indices(log), not_ours)
    refused(lambda: result_of_log(log), not_ours)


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
        f"--out {a_file / 'sub' / 'x.csv'}: cannot make its folder",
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
    staged = {str(folder / name): str(folder / name) for name in ("BlockA.fmu", "BlockB.fmu")}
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
    refused(
        lambda: calibrated_scenario_text(fit.targets[0], {"plant.rolling_resistance": 0.05}, fit),
        f"{scenario}: no [instances.plant] table to write plant.rolling_resistance into",
    )


def test_plant_choices_refused(tmp_path):
    refused(lambda: PlantChoice.parse("Plnt"), "plant 'Plnt': neither an FMU file (.fmu) nor one of our models (")
    refused(
        lambda: PlantChoice.parse("NativePlant,v=speed"),
        "plant 'NativePlant,v=speed': a plant map applies to an FMU file, not to our model NativePlant",
    )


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


def fmu_with_model_description(source: Path, out: Path, edit) -> Path:
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            dst.writestr(info, edit(data.decode()).encode() if info.filename == "modelDescription.xml" else data)
    return out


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
    data = copy.deepcopy(SCENARIO) | {
        "instances": {"a": {"fmu": str(folder / "BlockA.fmu")}, "b": {"fmu": str(folder / "BlockB.fmu")}}
    }
    scenario = scenario_from_dict(data, folder / "blocks.toml")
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


# --- what the mutation campaign found untested: keys read, the SSP round trip -------------------------------


def test_events_and_description_survive_the_ssp_round_trip(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    events = [
        {"time": 0.25, "variable": "b.k", "value": 2.0},
        {"time": 0.5, "variable": "b.k", "action": "ramp", "value": 3.0, "duration": 0.1},
    ]
    instances = {"a": {"fmu": str(folder / "BlockA.fmu")}, "b": {"fmu": str(folder / "BlockB.fmu")}}
    data = SCENARIO | {"instances": instances, "events": events, "description": "two blocks, two events"}
    scenario = scenario_from_dict(data, folder / "blocks.toml")
    paths = {"a": folder / "BlockA.fmu", "b": folder / "BlockB.fmu"}
    back = scenario_from_ssp(export_ssp(scenario, tmp_path / "events.ssp", paths), tmp_path / "x")
    assert back.events == scenario.events and len(back.events) == 2
    assert back.description == "two blocks, two events"


@pytest.mark.parametrize(
    "start, fragment",
    [({"Binary_input": "0102"}, "Binary_input = '0102'"), ({"Int64_input": 2**40}, "Int64_input = 1099511627776")],
)
def test_start_values_ssp_cannot_hold(feedthrough, tmp_path, start, fragment):
    folder, scenario = feedthrough
    a = dataclasses.replace(scenario.instances["a"], start=start)
    scenario = dataclasses.replace(scenario, connections=(), instances={**scenario.instances, "a": a})
    fmu = folder / "Feedthrough.fmu"
    refused(
        lambda: export_ssp(scenario, tmp_path / "typed.ssp", {"a": fmu, "b": fmu}),
        f"[instances.a.start].{fragment} has no SSP 1.0 parameter value",
    )


def test_an_instance_interface_survives_the_ssp_round_trip(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    instances = {"a": {"fmu": str(folder / "BlockA.fmu"), "interface": "cs"}, "b": {"fmu": str(folder / "BlockB.fmu")}}
    scenario = scenario_from_dict(SCENARIO | {"instances": instances}, folder / "blocks.toml")
    archive = export_ssp(scenario, tmp_path / "cs.ssp", {"a": folder / "BlockA.fmu", "b": folder / "BlockB.fmu"})
    with zipfile.ZipFile(archive) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    # the standard's word for the interface (SSP 1.0, ssd:Component implementation); b gives none
    assert re.search(r'<ssd:Component name="a" [^>]*implementation="CoSimulation"', ssd), ssd
    assert not re.search(r'<ssd:Component name="b" [^>]*implementation=', ssd), ssd
    back = scenario_from_ssp(archive, tmp_path / "x")
    assert (back.instances["a"].interface, back.instances["b"].interface) == ("cs", None)


def test_model_exchange_and_loop_keys_are_read():
    solver = {"interface": "me", "solver": "cvode", "rtol": 1e-7, "atol": 1e-9, "max_step": 0.002, "log_states": True}
    run = {"stop_time": 1.0, "step": 0.01, "loops": "solve", "loop_tolerance": 1e-6, "loop_max_iterations": 7}
    data = edited(run=run | {"loop_bound": 5.0}, a__interface="me")
    data["instances"]["a"] |= solver
    scenario = scenario_from_dict(data, SOURCE)
    assert scenario.instances["a"].interface == "me"
    assert scenario.instances["a"].solver == ModelExchangeOptions("cvode", 1e-7, 1e-9, 0.002, True)
    assert (scenario.loops, scenario.loop_tolerance, scenario.loop_max_iterations, scenario.loop_bound) == (
        "solve",
        1e-6,
        7,
        5.0,
    )
