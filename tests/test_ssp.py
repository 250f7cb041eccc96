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


def test_export_is_a_valid_ssp(tmp_path, fmu_dir):
    archive = export(short(), tmp_path, fmu_dir)
    with zipfile.ZipFile(archive) as z:
        names = set(z.namelist())
        root = etree.fromstring(z.read("SystemStructure.ssd"))
        ssv = etree.fromstring(z.read(SSV_PATH))
    assert {"SystemStructure.ssd", SSV_PATH, "resources/RobotPlant.fmu"} <= names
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


def test_linear_transformation_is_honoured(tmp_path, fmu_dir):
    archive = export(short(2, stop=0.5), tmp_path, fmu_dir)
    with zipfile.ZipFile(archive) as z:
        members = {n: z.read(n) for n in z.namelist()}
    text = members["SystemStructure.ssd"].decode()
    old = 'startElement="fuzzy" startConnector="tau_left" endElement="plant" endConnector="tau_left"/>'
    assert old in text
    text = text.replace(old, old[:-2] + '><ssc:LinearTransformation factor="0.0" offset="1.5"/></ssd:Connection>')
    members["SystemStructure.ssd"] = text.encode()
    edited = tmp_path / "edited.ssp"
    with zipfile.ZipFile(edited, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)
    scenario = scenario_from_ssp(edited, tmp_path / "x", catalogue=CATALOGUE)
    result = read_log(run_fmi(scenario, tmp_path / "t.mcap", fmu_dir).log_path)
    # the plant's left torque is the constant 1.5 N m whatever the controller says
    f = result.signals
    assert not np.allclose(f["fuzzy.tau_left"][1:], 1.5)
    assert f["plant.force_long_1"][-1] != 0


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
