"""Refusals of damaged or hostile input files the coverage report found no test reaching
(docs/testing.md, "Coverage"): archives, scenario files, SSP archives; each given the input that
makes it, and its message checked, in-process where the refusal lives (the command line's
one-line form of a FuzzyslipError is tested by the bad-input suite). And what the mutation
campaign found untested in the same readers."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import zipfile
from pathlib import Path

import pytest
from crafted import (
    SCENARIO,
    SOURCE,
    block_paths,
    edited,
    on_blocks,
    refused,
    rewritten,
    with_keys,
    zip_of,
)

from fuzzyslip.cosim.archives import checked_xml, open_archive, read_member, safe_extract
from fuzzyslip.cosim.model_exchange import ModelExchangeOptions
from fuzzyslip.cosim.scenario import Connection, Event, check_time_grid
from fuzzyslip.cosim.scenario_reader import (
    check_event_target,
    check_keys,
    check_start_value,
    load_scenario,
    read_toml,
    scenario_from_dict,
)
from fuzzyslip.cosim.ssp import export_ssp, scenario_from_ssp
from fuzzyslip.cosim.system import build_system, resolve_fmu_paths
from fuzzyslip.models.catalogue import CATALOGUE

# --- archives: FMUs and SSP archives as a user may hand them ---------------------------------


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


@pytest.mark.parametrize(
    "data, catalogue, fragment",
    [
        (edited(a__interface="fmi"), None, "[instances.a].interface = 'fmi' must be one of cs, me"),
        (edited(a__interface="me", a__rtol=0.0), None, "[instances.a].rtol must be > 0, got 0.0"),
        (edited(a__interface="me", a__max_step=-1.0), None, "[instances.a].max_step must be > 0, got -1.0"),
        (edited(a__role="plnt"), CATALOGUE, f"[instances.a].role = 'plnt' must be one of {', '.join(CATALOGUE.roles)}"),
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
        "here: event at t = 0.5 targets 'b.u' (Float64): its value must be a number, got 'fast'",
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


def test_an_fmu_file_that_is_not_there(tmp_path):
    (tmp_path / "A.fmu").write_bytes(b"")  # a is there (resolving reads no FMU), b is not
    missing = tmp_path / "Gone.fmu"
    scenario = scenario_from_dict(edited(a__fmu=str(tmp_path / "A.fmu"), b__fmu=str(missing)), SOURCE)
    message = f"{SOURCE}: [instances.b].fmu: file not found: {missing}"
    assert refused(lambda: resolve_fmu_paths(scenario)) == message


def test_models_without_a_builder(tmp_path):
    data = edited(instances={"a": {"model": "RobotPlant"}, "b": {"model": "RobotPlant"}})
    scenario = scenario_from_dict(data, SOURCE, CATALOGUE)
    refused(
        lambda: resolve_fmu_paths(scenario), f"{SOURCE}: names models (RobotPlant) but no builder for them was given"
    )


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


def test_start_values_the_fmus_refuse_name_where_they_were_written(blocks_ssp, tmp_path):
    """A start value is named by the table it came from, or by the --set that gave it."""
    folder = blocks_ssp.parent
    source = folder / "blocks.toml"
    scenario = scenario_from_dict(on_blocks(folder, a={"start": {"kk": 1.0}}), source)
    message = f"{source}: [instances.a.start]: instance 'a' (BlockA.fmu) has no variable 'kk' (did you mean 'k'?)"
    assert refused(lambda: build_system(scenario, tmp_path / "file", block_paths(folder)), prefix=message) == message
    typed = scenario_from_dict(on_blocks(folder), source).with_overrides(start_values=[("a", "k", "fast")])
    # its own extraction folder: the first system's libraries may still be mapped from the first
    refused(lambda: build_system(typed, tmp_path / "set", block_paths(folder)), prefix="--set a.k=fast: ")


@pytest.mark.parametrize(
    "connection, wrong", [("a.u -> b.u", "'a.u' is an input"), ("a.y -> b.y", "'b.y' is an output")]
)
def test_a_connection_against_the_flow_is_named_whole(blocks_ssp, tmp_path, connection, wrong):
    folder = blocks_ssp.parent
    source = folder / "blocks.toml"
    scenario = scenario_from_dict(on_blocks(folder, connections=[connection]), source)
    message = f"{source}: connection '{connection}': {wrong}, a connection must go from an output to an input"
    assert refused(lambda: build_system(scenario, tmp_path, block_paths(folder))) == message


# --- SSP archives -------------------------------------------------------------------------------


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
    refused(lambda: scenario_from_ssp(archive, tmp_path / "x"), fragment, prefix=f"{archive}: ")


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
            lambda t: t.replace('endElement="b" endConnector="u"', 'endElement="c" endConnector="u"'),
            None,
            "connection a.y -> c.u names no component 'c' (dangling connection)",
        ),
        (
            lambda t: re.sub(r'<ssd:Component name="b".*?</ssd:Component>', '<ssd:System name="b"/>', t, flags=re.S),
            None,
            "element 'b' is not an FMU component (nested systems and signal dictionaries are not supported)",
        ),
    ],
)
def test_ssp_structures_refused(blocks_ssp, tmp_path, ssd, members, fragment):
    archive = rewritten(blocks_ssp, tmp_path / "edited.ssp", ssd=ssd, members=members)
    refused(lambda: scenario_from_ssp(archive, tmp_path / "x"), fragment, prefix=f"{archive}: ")


def test_an_ssp_parameter_naming_no_component(blocks_ssp, tmp_path):
    with zipfile.ZipFile(blocks_ssp) as source:
        ssv = source.read("resources/start_values.ssv").decode()
    archive = rewritten(
        blocks_ssp,
        tmp_path / "edited.ssp",
        members={"resources/start_values.ssv": ssv.replace('name="a.k"', 'name="c.k"').encode()},
    )
    refused(lambda: scenario_from_ssp(archive, tmp_path / "x"), f"{archive}: parameter 'c.k' names no component")


def test_an_export_under_a_file(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    scenario = scenario_from_dict(on_blocks(folder), folder / "blocks.toml")
    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "x.ssp"
    refused(
        lambda: export_ssp(scenario, out, block_paths(folder)),
        f"{out}: cannot write the SSP archive (a part of its folder is a file)",
    )


def test_an_export_naming_a_variable_the_fmu_lacks(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    scenario = scenario_from_dict(on_blocks(folder, connections=["a.yy -> b.u"]), folder / "blocks.toml")
    refused(
        lambda: export_ssp(scenario, tmp_path / "x.ssp", block_paths(folder)),
        "connection 'a.yy -> b.u': instance 'a' has no variable 'yy'",
        "did you mean 'y'",
    )


# --- what the mutation campaign found untested: keys read, the SSP round trip -------------------------------


def test_events_and_description_survive_the_ssp_round_trip(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    events = [
        {"time": 0.25, "variable": "b.k", "value": 2.0},
        {"time": 0.5, "variable": "b.k", "action": "ramp", "value": 3.0, "duration": 0.1},
    ]
    data = on_blocks(folder, events=events, description="two blocks, two events")
    scenario = scenario_from_dict(data, folder / "blocks.toml")
    back = scenario_from_ssp(export_ssp(scenario, tmp_path / "events.ssp", block_paths(folder)), tmp_path / "x")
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
    scenario = scenario_from_dict(on_blocks(folder, a={"interface": "cs"}), folder / "blocks.toml")
    archive = export_ssp(scenario, tmp_path / "cs.ssp", block_paths(folder))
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


def test_roles_report_steps_and_loop_options_survive_the_ssp_round_trip(blocks_ssp, tmp_path):
    folder = blocks_ssp.parent
    run = {"stop_time": 1.0, "step": 0.01, "loops": "solve", "loop_tolerance": 1e-6, "loop_max_iterations": 7}
    data = on_blocks(
        folder,
        a={"role": "plant", "step": 0.02},
        b={"role": "trajectory"},
        report={"paper_case": 2},
        run=run | {"loop_bound": 5.0},
    )
    scenario = scenario_from_dict(data, folder / "blocks.toml", CATALOGUE)
    archive = export_ssp(
        scenario, tmp_path / "new" / "folder" / "roles.ssp", block_paths(folder)
    )  # made with its folders
    back = scenario_from_ssp(archive, tmp_path / "x", catalogue=CATALOGUE)
    assert back.roles() == {"plant": "a", "trajectory": "b"} and back.report == {"paper_case": 2}
    assert (back.instances["a"].step, back.instances["b"].step) == (0.02, None)
    assert (back.loops, back.loop_tolerance, back.loop_max_iterations, back.loop_bound) == ("solve", 1e-6, 7, 5.0)
    # an archive of 0.1 carries paper_case at the top of the annotation
    old = rewritten(
        archive,
        tmp_path / "old.ssp",
        annotation=lambda extra: json.dumps({k: v for k, v in extra.items() if k != "report"} | {"paper_case": 1}),
    )
    assert scenario_from_ssp(old, tmp_path / "y", catalogue=CATALOGUE).report == {"paper_case": 1}


def test_set_events_of_other_types_logging_keys_and_the_instances_an_order_misses():
    events = [{"time": 0.5, "variable": "b.on", "value": True}, {"time": 0.6, "variable": "b.name", "value": "x"}]
    data = edited(events=events, logging={"compression": "none", "precision": "single"})
    scenario = scenario_from_dict(data, SOURCE)
    assert [e.value for e in scenario.events] == [True, "x"]
    assert (scenario.logging.compression, scenario.logging.precision) == ("none", "single")
    three = edited(
        run={"stop_time": 1.0, "step": 0.01, "order": ["a"]}, instances=SCENARIO["instances"] | {"c": {"fmu": "C.fmu"}}
    )
    refused(
        lambda: scenario_from_dict(three, SOURCE),
        "[run].order must list every instance exactly once (missing or repeated: b, c)",
    )
