"""SSP 1.0 export and import, and the cross-check with fmpy's own simulate_ssp."""

import zipfile

import numpy as np
from conftest import SCENARIOS, run_cli
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd, read_ssv, validate_tree
from lxml import etree

from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.ssp import SSV_PATH, export_ssp, scenario_from_ssp
from fuzzyslip.models.catalogue import CATALOGUE
from fuzzyslip.paper.run import fmu_paths, run_fmi
from fuzzyslip.paper.scenarios import load_scenario


def export(scenario, tmp_path, fmu_dir):
    """``scenario`` as tmp_path/p.ssp, with our models built into ``fmu_dir``."""
    return export_ssp(scenario, tmp_path / "p.ssp", fmu_paths(scenario, fmu_dir))


def short(case=1, stop=1.0):
    return load_scenario(SCENARIOS / f"paper_case{case}.toml").with_overrides(stop_time=stop)


SSD_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
}


def test_export_is_a_valid_ssp(tmp_path, fmu_dir):
    """The layout docs/ssp.md gives (its names written out here: another tool reads them)."""
    archive = export(short(), tmp_path, fmu_dir)
    with zipfile.ZipFile(archive) as z:
        names = set(z.namelist())
        root = etree.fromstring(z.read("SystemStructure.ssd"))
        ssv = etree.fromstring(z.read("resources/start_values.ssv"))
    assert {"SystemStructure.ssd", "resources/start_values.ssv", "resources/RobotPlant.fmu"} <= names
    binding = root.find("ssd:System/ssd:ParameterBindings/ssd:ParameterBinding", SSD_NS)
    assert binding.get("source") == "resources/start_values.ssv"
    plant_x = root.find(
        "ssd:System/ssd:Elements/ssd:Component[@name='plant']/ssd:Connectors/ssd:Connector[@name='x']", SSD_NS
    )
    assert plant_x.find("ssc:Real", SSD_NS).get("unit") == "m"  # a connector carries its variable's unit
    annotation = root.find("ssd:Annotations/ssc:Annotation[@type='org.fuzzyslip.scenario']", SSD_NS)
    assert annotation is not None and annotation[0].tag == "{https://fuzzyslip.invalid/ssp/1}Scenario"
    validate_tree(root, "SystemStructureDescription.xsd")
    validate_tree(ssv, "SystemStructureParameterValues.xsd")
    ssd = read_ssd(str(archive))
    assert [e.name for e in ssd.system.elements] == ["trajectory", "kinematic", "fuzzy", "plant"]
    assert len(ssd.system.connections) == 16
    params = {p.name: p.value for p in read_ssv(str(archive), resource=SSV_PATH).parameters}
    assert params["kinematic.k_F"] == "10.0" and params["fuzzy.compensation"] == "true"


def test_our_master_runs_the_exported_ssp_like_the_scenario(tmp_path, fmu_dir):
    scenario = short(1, stop=2.0).with_overrides()
    archive = export(load_scenario(SCENARIOS / "paper_case1.toml"), tmp_path, fmu_dir)
    proc = run_cli("run", archive, "--stop-time", "2", "--log", tmp_path / "ssp.mcap", "--fmu-dir", fmu_dir, "--json")
    assert proc.returncode == 0, proc.stderr
    direct = run_fmi(scenario, tmp_path / "toml.mcap", fmu_dir)
    from_ssp, from_toml = read_log(tmp_path / "ssp.mcap"), read_log(direct.log_path)
    for key in from_toml.signals:
        np.testing.assert_array_equal(from_ssp.signals[key], from_toml.signals[key])


def test_fmpy_simulate_ssp_agrees_with_our_jacobi_master(tmp_path, fmu_dir):
    archive = export(short(1, stop=1.0), tmp_path, fmu_dir)
    parameters = read_ssv(str(archive), resource=SSV_PATH)
    # fmpy's simulate_ssp cannot set String parameters (ours are at their defaults here)
    parameters.parameters = [p for p in parameters.parameters if p.type != "String"]
    theirs = simulate_ssp(str(archive), stop_time=1.0, step_size=0.001, parameter_set=parameters)
    scenario = scenario_from_ssp(archive, tmp_path / "x", stop_time=1.0, catalogue=CATALOGUE)
    import dataclasses

    scenario = dataclasses.replace(scenario, algorithm="jacobi")
    ours = read_log(run_fmi(scenario, tmp_path / "jacobi.mcap", fmu_dir).log_path)
    assert len(theirs) == 1000
    # simulate_ssp stores, at row k (time t_k), the outputs after the step from t_k
    for name in ("plant.x", "plant.y", "plant.phi", "fuzzy.tau_left", "kinematic.v_cmd"):
        # not bit-equal: simulate_ssp advances time by repeated addition (t += h), we use t0 + k h
        np.testing.assert_allclose(theirs[name], ours.signals[name][1:], rtol=1e-9, atol=1e-12)


def test_linear_transformation_is_honoured(tmp_path):
    """A standard ``ssc:LinearTransformation`` (SSP 1.0 puts it in the SystemStructureCommon
    namespace, where fmpy's reader does not look) is imported, applied exactly and exported again:
    a.y -> b.u with factor 2 and offset 3 into an algebraic block b (y = u) gives b.y = 2 a.y + 3 at
    every point."""
    from fuzzyslip.cosim.execution import RunOptions, run_system
    from fuzzyslip.cosim.scenario_reader import load_scenario as load_engine_scenario
    from fuzzyslip.cosim.system import resolve_fmu_paths
    from fuzzyslip.models.trivial_fmus import algebraic, build_trivial_fmu

    for name in ("SourceBlock", "TargetBlock"):
        build_trivial_fmu(algebraic(name), tmp_path)
    (tmp_path / "scaled.toml").write_text(
        'name = "scaled"\nconnections = ["a.y -> b.u"]\n[run]\nstop_time = 0.5\nstep = 0.01\n'
        '[instances.a]\nfmu = "SourceBlock.fmu"\nstart = { k = 0.0, b = 1.0, w = 3.0 }\n'
        '[instances.b]\nfmu = "TargetBlock.fmu"\n'
    )
    plain = load_engine_scenario(tmp_path / "scaled.toml")
    archive = export_ssp(plain, tmp_path / "plain.ssp", resolve_fmu_paths(plain))
    with zipfile.ZipFile(archive) as z:
        members = {n: z.read(n) for n in z.namelist()}
    old = 'startElement="a" startConnector="y" endElement="b" endConnector="u"/>'
    text = members["SystemStructure.ssd"].decode()
    assert old in text
    text = text.replace(old, old[:-2] + '><ssc:LinearTransformation factor="2.0" offset="3.0"/></ssd:Connection>')
    members["SystemStructure.ssd"] = text.encode()
    edited = tmp_path / "edited.ssp"
    with zipfile.ZipFile(edited, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    validate_tree(etree.fromstring(members["SystemStructure.ssd"]), "SystemStructureDescription.xsd")
    (fmpy_view,) = read_ssd(str(edited)).system.connections
    assert getattr(fmpy_view, "linearTransformation", None) is None  # what fmpy's reader misses

    scenario = scenario_from_ssp(edited, tmp_path / "x")
    assert [(c.factor, c.offset) for c in scenario.connections] == [(2.0, 3.0)]
    log = tmp_path / "scaled.mcap"
    run_system(scenario, {n: s.fmu for n, s in scenario.instances.items()}, RunOptions(log))
    data = read_log(log)
    a, b = data.signals["a.y"], data.signals["b.y"]
    assert len(a) == 51 and np.array_equal(b, 2.0 * a + 3.0)
    # and exported again, the transformation stays
    again = export_ssp(scenario, tmp_path / "again.ssp", {n: s.fmu for n, s in scenario.instances.items()})
    reread = scenario_from_ssp(again, tmp_path / "y")
    assert [(c.factor, c.offset) for c in reread.connections] == [(2.0, 3.0)]


def test_ssp_with_a_dangling_connection_is_refused(tmp_path, fmu_dir):
    archive = export(short(1, stop=0.5), tmp_path, fmu_dir)
    with zipfile.ZipFile(archive) as z:
        members = {n: z.read(n) for n in z.namelist()}
    members["SystemStructure.ssd"] = members["SystemStructure.ssd"].replace(
        b'endElement="plant" endConnector="tau_left"', b'endElement="plnt" endConnector="tau_left"'
    )
    bad = tmp_path / "dangling.ssp"
    with zipfile.ZipFile(bad, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    proc = run_cli("run", bad, "--fmu-dir", fmu_dir, "--log", tmp_path / "d.mcap")
    assert proc.returncode == 2
    assert "dangling connection" in proc.stderr and "did you mean 'plant'" in proc.stderr
    assert proc.stderr.count("\n") == 1


def test_not_an_ssp(tmp_path):
    junk = tmp_path / "junk.ssp"
    junk.write_text("nope")
    proc = run_cli("run", junk)
    assert proc.returncode == 2 and "not an SSP archive" in proc.stderr


def test_export_ssp_native_puts_the_twins_in_the_archive_and_runs_like_run_native(tmp_path, fmu_dir):
    archive = tmp_path / "native.ssp"
    proc = run_cli("export-ssp", "paper_case1", archive, "--native", "--fmu-dir", fmu_dir)
    assert proc.returncode == 0, proc.stderr
    with zipfile.ZipFile(archive) as z:
        fmus = sorted(name for name in z.namelist() if name.endswith(".fmu"))
    assert fmus == [
        "resources/NativeAdaptiveFuzzyController.fmu",
        "resources/NativeKinematicController.fmu",
        "resources/NativePlant.fmu",
        "resources/NativeReferenceTrajectory.fmu",
    ]
    from_ssp = run_cli("run", archive, "--stop-time", "1", "--log", tmp_path / "ssp.mcap", "--json")
    direct = run_cli(
        "run",
        "paper_case1",
        "--native",
        "--stop-time",
        "1",
        "--log",
        tmp_path / "native.mcap",
        "--fmu-dir",
        fmu_dir,
        "--json",
    )
    assert from_ssp.returncode == 0 and direct.returncode == 0, from_ssp.stderr + direct.stderr
    ssp_log, native_log = read_log(tmp_path / "ssp.mcap"), read_log(tmp_path / "native.mcap")
    for key in native_log.signals:
        np.testing.assert_array_equal(ssp_log.signals[key], native_log.signals[key])
