"""The generic engine (fuzzyslip.cosim): its imports, FMUs that are not ours of both FMI
versions in one system, multi-rate stepping, and our components as FMI 3.0 FMUs."""

import ast
import dataclasses
import json
import zipfile
from csv import reader
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, SCENARIOS, assert_one_line_error, run_cli
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import fuzzyslip
from fuzzyslip.cosim.csv_export import export_csv
from fuzzyslip.cosim.errors import FuzzyslipError
from fuzzyslip.cosim.execution import RunOptions, run_system
from fuzzyslip.cosim.fmu import FmuInstance
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.scenario_reader import load_scenario as load_engine_scenario
from fuzzyslip.cosim.system import VariableMap, resolve_fmu_paths
from fuzzyslip.models.catalogue import MODEL_NAMES
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.models.trivial_fmus import COUNTER, INTEGRATOR, TYPED_SINK, algebraic, build_trivial_fmu
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario

COSIM = REPO / "orchestrator" / "cosim"


def test_the_engine_imports_nothing_of_the_paper_layer_or_the_math_core():
    modules = sorted(COSIM.glob("*.py"))
    assert {m.stem for m in modules} >= {
        "scenario",
        "system",
        "algorithm",
        "execution",
        "fmu",
        "manipulators",
        "mcap_log",
        "log_reader",
        "ssp",
    }
    for module in modules:
        for node in ast.walk(ast.parse(module.read_text())):
            if isinstance(node, ast.ImportFrom):
                # inside the engine only: "from .x import", never "from .. import" or fuzzyslip.<paper>
                assert node.level in (0, 1), (module.name, node.module)
                names = [node.module or ""]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                assert top not in ("fuzzyslip", "fuzzyslip_models", "orchestrator"), (module.name, name)


@pytest.fixture(scope="module")
def other_fmus(tmp_path_factory):
    """FMUs that are not ours, of both versions: the counter and one integrator in FMI 3.0,
    the sink and another integrator in FMI 2.0."""
    folder = tmp_path_factory.mktemp("other_fmus")
    return {
        "counter": build_trivial_fmu(COUNTER, folder / "v3", 3),
        "integrator3": build_trivial_fmu(INTEGRATOR, folder / "v3", 3),
        "sink": build_trivial_fmu(TYPED_SINK, folder / "v2", 2),
        "integrator2": build_trivial_fmu(INTEGRATOR, folder / "v2", 2),
    }


MIXED = """
name = "mixed"
connections = ["counter.n -> sink.m", "counter.odd -> sink.b", "counter.label -> sink.s"]
[run]
stop_time = 0.5
step = 0.01
order = ["counter", "sink", "integrator3", "integrator2"]
[instances.counter]
fmu = "{counter}"
[instances.sink]
fmu = "{sink}"
[instances.integrator3]
fmu = "{integrator3}"
start = {{ k = 2.0, x0 = 1.0, u = 0.25 }}
[instances.integrator2]
fmu = "{integrator2}"
start = {{ k = -1.0, u = 3.0 }}
"""


def write_mixed(tmp_path, other_fmus, text=MIXED):
    path = tmp_path / "mixed.toml"
    path.write_text(text.format(**{name: fmu.as_posix() for name, fmu in other_fmus.items()}))
    return path


def test_a_system_of_fmi2_and_fmi3_fmus_runs_and_equals_fmpy_where_unconnected(tmp_path, other_fmus):
    log = tmp_path / "mixed.mcap"
    proc = run_cli("run", write_mixed(tmp_path, other_fmus), "--log", log, "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["rmse"] is None and summary["samples"] is None and summary["log"] == str(log)
    data = read_log(log)
    assert data.metadata["fuzzyslip.fmus"]["counter"] and data.incomplete is None
    # typed connections across versions (Int32 -> Integer, Boolean, String), Gauss-Seidel order:
    # at t_k the sink has read what the counter wrote at its step to t_k
    n = np.arange(51)
    expected = np.where(n == 0, 0.0, n + np.where(n % 2 == 1, 0.5, 0.0) + 10.0 * np.where(n % 2 == 1, 3, 4))
    np.testing.assert_array_equal(data.signals["sink.y"], expected)
    np.testing.assert_allclose(data.signals["counter.y"], n * 0.01, rtol=1e-12)
    assert data.units["counter.y"] == "s" and data.descriptions["sink.y"] == "what it read"
    for name, starts in (("integrator3", {"k": 2.0, "x0": 1.0, "u": 0.25}), ("integrator2", {"k": -1.0, "u": 3.0})):
        alone = simulate_fmu(
            other_fmus[name], stop_time=0.5, step_size=0.01, output_interval=0.01, start_values=starts, output=["x"]
        )
        # fmpy steps to n h computed its own way: the same to rounding
        np.testing.assert_allclose(data.signals[f"{name}.x"], alone["x"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(data.times[name], alone["time"], rtol=0, atol=1e-12)


def test_an_fmi3_instance_gets_and_sets_its_state(tmp_path, other_fmus):
    instance = FmuInstance("i", other_fmus["integrator3"], tmp_path)
    try:
        instance.instantiate()
        instance.setup_experiment(0.0, 1.0)
        instance.set_value("u", 1.0)
        instance.enter_initialization()
        instance.call("exitInitializationMode")
        instance.do_step(0.0, 0.1)
        state = instance.get_state()
        instance.do_step(0.1, 0.1)
        after = instance.get_value("x")
        instance.set_state(state)
        assert instance.get_value("x") == pytest.approx(0.1)
        instance.do_step(0.1, 0.1)
        assert instance.get_value("x") == after
        instance.free_state(state)
    finally:
        instance.close()


def edited_fmu(source: Path, target: Path, edit) -> Path:
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for item in old.infolist():
            data = old.read(item.filename)
            new.writestr(item, edit(data.decode()).encode() if item.filename == "modelDescription.xml" else data)
    return target


@pytest.mark.parametrize(
    "what, edit, message",
    [
        (
            "clock",
            lambda x: x.replace(
                "<ModelVariables>",
                '<ModelVariables>\n    <Clock name="tick" valueReference="99" '
                'causality="input" variability="discrete" intervalVariability="constant" '
                'intervalDecimal="0.1" />',
                1,
            ),
            "variable 'tick' is or depends on a clock (FMI 3.0 clocks are not supported)",
        ),
    ],
)
def test_unsupported_fmi3_features_are_one_line_errors(tmp_path, other_fmus, what, edit, message):
    fmu = edited_fmu(other_fmus["integrator3"], tmp_path / f"{what}.fmu", edit)
    fmus = {**other_fmus, "integrator3": fmu}
    proc = run_cli("run", write_mixed(tmp_path, fmus), "--log", tmp_path / "x.mcap")
    assert_one_line_error(proc, str(fmu), message)


def test_connections_across_versions_are_type_and_unit_checked(tmp_path, other_fmus):
    wrong_type = MIXED.replace('"counter.n -> sink.m"', '"counter.n -> integrator2.u"')
    proc = run_cli("run", write_mixed(tmp_path, other_fmus, wrong_type), "--log", tmp_path / "x.mcap")
    assert proc.returncode == 2 and "types differ (Int32 -> Real)" in proc.stderr, proc.stderr
    wrong_unit = MIXED.replace('"counter.n -> sink.m"', '"counter.y -> integrator2.u"')
    proc = run_cli("run", write_mixed(tmp_path, other_fmus, wrong_unit), "--log", tmp_path / "x.mcap")
    assert proc.returncode == 2 and "units differ ('s' -> 'm/s')" in proc.stderr, proc.stderr


def multi_rate(scenario, algorithm):
    instances = dict(scenario.instances)
    instances["kinematic"] = dataclasses.replace(instances["kinematic"], step=0.01)
    return dataclasses.replace(scenario, instances=instances, algorithm=algorithm)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_kinematic_controller_at_its_own_step_runs_alike_in_both_runners(tmp_path, fmu_dir, algorithm):
    scenario = multi_rate(load_scenario(SCENARIOS / "paper_case1.toml").with_overrides(stop_time=2.0), algorithm)
    oracle = run_in_process(scenario)
    fmi = run_fmi(scenario, tmp_path / "multi.mcap", fmu_dir)
    log = read_log(fmi.log_path)
    # the log marks the controller's own sample times: every 10 ms, the others every 1 ms
    np.testing.assert_allclose(log.times["kinematic"], np.arange(201) * 0.01, rtol=0, atol=1e-12)
    assert len(log.times["plant"]) == 2001
    for key, values in log.signals.items():
        rows = np.searchsorted(oracle.times, log.times[key.split(".")[0]])
        reference = oracle.signals[key][rows]
        np.testing.assert_allclose(values, reference, rtol=0, atol=1e-9 * max(1.0, np.abs(reference).max()))
    # the controller's command holds between its samples (sample-and-hold at its outputs)
    held = oracle.signals["kinematic.v_cmd"][1:11]
    assert np.all(held == held[0])
    for kind in ("rmse", "max"):
        for name, value in oracle.indices[kind].items():
            assert fmi.indices[kind][name] == pytest.approx(value, rel=1e-9, abs=1e-12)
    single = run_in_process(
        dataclasses.replace(scenario, instances=load_scenario(SCENARIOS / "paper_case1.toml").instances)
    ).indices
    assert single["rmse"] != oracle.indices["rmse"]  # the slower controller did change the run


@pytest.fixture(scope="module")
def fmu_root(tmp_path_factory):
    """A --fmu-dir whose fmi3 folder holds every model as FMI 3.0, built by the CLI."""
    root = tmp_path_factory.mktemp("fmus")
    proc = run_cli("build", "--fmi-version", "3", "--out", root / "fmi3")
    assert proc.returncode == 0, proc.stderr
    return root


@pytest.fixture(scope="module")
def fmi3_dir(fmu_root):
    return fmu_root / "fmi3"


@pytest.mark.parametrize("model", MODEL_NAMES)
def test_fmi3_builds_pass_fmpy_validate(fmi3_dir, model):
    fmu = fmi3_dir / f"{model}.fmu"
    with zipfile.ZipFile(fmu) as archive:
        assert 'fmiVersion="3.0"' in archive.read("modelDescription.xml").decode()
    assert validate_fmu(str(fmu)) == []


def test_the_paper_case_on_native_fmi3_twins_equals_the_fmi2_run(tmp_path, fmu_root, fmu_dir):
    native = load_scenario(SCENARIOS / "paper_case1.toml").with_models(TWIN_OF)
    fmi2 = run_fmi(native, tmp_path / "two.mcap", fmu_dir)
    three = run_fmi(native, tmp_path / "three.mcap", fmu_root, fmi_version=3)
    assert three.indices["samples"] == 23000
    assert {record["path"] for record in three.fmus.values()} == {
        str(fmu_root / "fmi3" / f"{twin}.fmu") for twin in TWIN_OF.values()
    }
    for kind in ("rmse", "max"):
        for name, value in fmi2.indices[kind].items():
            assert three.indices[kind][name] == pytest.approx(value, rel=1e-9, abs=1e-12)
    for key, values in read_log(fmi2.log_path).signals.items():
        np.testing.assert_allclose(read_log(three.log_path).signals[key], values, rtol=1e-9, atol=1e-12)


def test_our_python_components_as_fmi3_equal_the_fmi2_run(tmp_path, fmu_root, fmu_dir):
    from test_orchestrator import short_scenario

    scenario = short_scenario(tmp_path, 1, stop=3.0, event_time=1.0)
    fmi2 = run_fmi(scenario, tmp_path / "two.mcap", fmu_dir)
    three = run_fmi(scenario, tmp_path / "three.mcap", fmu_root, fmi_version=3)
    assert {Path(record["path"]).parent for record in three.fmus.values()} == {fmu_root / "fmi3"}
    for kind in ("rmse", "max"):
        for name, value in fmi2.indices[kind].items():
            assert three.indices[kind][name] == pytest.approx(value, rel=1e-9, abs=1e-12)


def test_check_plant_info_and_plant_accept_an_fmi3_plant(tmp_path, fmi3_dir, fmu_dir):
    plant = fmi3_dir / "NativePlant.fmu"
    proc = run_cli("check-plant", plant)
    assert proc.returncode == 0 and "FMI version 3.0: ok" in proc.stdout, proc.stdout + proc.stderr
    info = run_cli("info", plant)
    assert info.returncode == 0 and "FMI 3.0" in info.stdout and "Float64" in info.stdout
    proc = run_cli(
        "run",
        SCENARIOS / "paper_case1.toml",
        "--plant",
        plant,
        "--stop-time",
        "1",
        "--fmu-dir",
        fmu_dir,
        "--log",
        tmp_path / "p.mcap",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    ran = json.loads(proc.stdout)
    assert ran["samples"] == 1000 and ran["mode"] == "fmi"  # a 3.0 plant among 2.0 controllers
    proc = run_cli(
        "run",
        SCENARIOS / "paper_case1.toml",
        "--native",
        "--fmi-version",
        "3",
        "--stop-time",
        "0.1",
        "--fmu-dir",
        fmi3_dir.parent,
        "--log",
        tmp_path / "n.mcap",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    metrics = run_cli("metrics", tmp_path / "n.mcap", "--json")
    assert json.loads(proc.stdout)["mode"] == json.loads(metrics.stdout)["mode"] == "fmi3"


def test_fmi3_run_options_are_refused_where_they_do_not_apply(tmp_path):
    proc = run_cli("run", SCENARIOS / "paper_case1.toml", "--fmi-version", "3", "--in-process")
    assert proc.returncode == 2 and "--fmi-version and --in-process exclude each other" in proc.stderr
    proc = run_cli("build", "--fmi-version", "4", "--out", tmp_path)
    assert_one_line_error(proc, "--fmi-version")


def test_a_foreign_error_names_the_fmi3_function(tmp_path, other_fmus):
    instance = FmuInstance("i", other_fmus["integrator3"], tmp_path)
    try:
        instance.instantiate()
        with pytest.raises(FuzzyslipError, match=r"instance 'i' \(Integrator.fmu\): fmi3SetFloat64 returned error"):
            instance.set_value("x", 1.0)
    finally:
        instance.close()


def with_aliases(fmu, folder, edit):
    """A copy of ``fmu`` whose modelDescription.xml is ``edit(text)``."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / fmu.name
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(target, "w") as copy:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            copy.writestr(item, data)
    return target


@pytest.mark.parametrize("version", (2, 3))
def test_aliases_are_logged_once_under_the_variables_name(tmp_path, other_fmus, version):
    """FMI 3.0 <Alias> children and FMI 2.0 variables that share a value reference: the
    variable is read and logged once, under its own name, its aliases in the channel metadata."""
    import re

    fmu = other_fmus[f"integrator{version}"]
    if version == 3:

        def edit(text):
            return re.sub(
                r'(<Float64 name="x"[^>]*?)/>',
                r'\1><Alias name="x_ft" description="x again"/>'
                r'<Alias name="height"/></Float64>',
                text,
            )
    else:

        def edit(text):
            block = re.search(r'\s*<ScalarVariable name="x".*?</ScalarVariable>', text, re.S).group(0)
            return text.replace(block, block + block.replace('name="x"', 'name="x_ft"'), 1)

    aliased = with_aliases(fmu, tmp_path / "aliased", edit)
    scenario = tmp_path / "alias.toml"
    scenario.write_text(
        f'name = "alias"\n[run]\nstop_time = 0.1\nstep = 0.01\n[instances.ball]\nfmu = "{aliased.as_posix()}"\n'
    )
    log = tmp_path / "alias.mcap"
    proc = run_cli("run", scenario, "--log", log)
    assert proc.returncode == 0, proc.stderr
    data = read_log(log)
    assert sorted(k for k in data.signals if k.startswith("ball.")) == ["ball.x"]
    alone = simulate_fmu(fmu, stop_time=0.1, step_size=0.01, output_interval=0.01, output=["x"])
    np.testing.assert_allclose(data.signals["ball.x"], alone["x"], rtol=0, atol=1e-12)
    from mcap.reader import make_reader

    with open(log, "rb") as handle:
        channels = make_reader(handle).get_summary().channels.values()
        rows = next(json.loads(c.metadata["fuzzyslip.signals"]) for c in channels if c.topic == "/ball")
    x = next(row for row in rows if row["variable"] == "x")
    assert x["aliases"] == (["x_ft", "height"] if version == 3 else ["x_ft"])
    assert run_cli("export-csv", log, "--out", tmp_path / "alias.csv").returncode == 0


MAPPED = """
name = "mapped"
connections = ["a.distance -> b.target"]
[run]
stop_time = 0.05
step = 0.001
[instances.a]
fmu = "MapSource.fmu"
start = { k = 0.0, b = 1.0, w = 2.0 }
[instances.b]
fmu = "MapTarget.fmu"
start = { k = 1.0 }
"""


@pytest.mark.parametrize("compiled", (True, False))
def test_a_connection_between_two_mapped_variables_converts_both_ends(tmp_path, compiled):
    """a's y (a.y = sin 2t) is the scenario's ``distance`` = 1000 y + 273.15, b's u the scenario's
    ``target`` = 0.001 u + 5 (b.y = u): b.y = (1000 sin 2t + 273.15 - 5) / 0.001 at every point;
    the log holds a's own y and, beside it, the scenario's distance. b's y is also the scenario's
    y, in other units (y = 2 y_fmu): read back, b.y is the scenario's, as the run meant it."""
    for name in ("MapSource", "MapTarget"):
        build_trivial_fmu(algebraic(name), tmp_path)
    path = tmp_path / "mapped.toml"
    path.write_text(MAPPED)
    maps = {
        "a": {"distance": VariableMap("distance", "y", 1000.0, 273.15, "m")},
        "b": {"target": VariableMap("target", "u", 0.001, 5.0, "m"), "y": VariableMap("y", "y", 2.0, 0.0, "m")},
    }
    scenario = load_engine_scenario(path)
    log = tmp_path / "mapped.mcap"
    run_system(scenario, resolve_fmu_paths(scenario), RunOptions(log, compiled=compiled, variable_maps=maps))
    data = read_log(log)
    t = data.times["b"]
    expected = (1000.0 * np.sin(2.0 * t) + 273.15 - 5.0) / 0.001
    np.testing.assert_allclose(data.signals["b.y"], 2.0 * expected, rtol=1e-12)
    assert (data.units["b.y"], data.descriptions["b.y"]) == ("m", data.descriptions["a.y"])
    np.testing.assert_array_equal(read_log(log, fields={"b": ["y"]}).signals["b.y"], data.signals["b.y"])
    lazy = fuzzyslip.read_log(log).signals["b"]  # the API's lazy Result, chunk by chunk: the same
    np.testing.assert_array_equal(lazy["y"].values, data.signals["b.y"])
    assert lazy["y"].unit == "m"
    csv = export_csv(log, tmp_path / "mapped.csv")  # the same view, and the same columns in order
    with open(csv, newline="") as handle:
        rows = list(reader(handle))
    assert rows[0][1:] == list(data.signals)
    column = rows[0].index("b.y")
    np.testing.assert_allclose([float(row[column]) for row in rows[1:]], data.signals["b.y"], rtol=1e-12)
    np.testing.assert_allclose(data.signals["a.distance"], 1000.0 * data.signals["a.y"] + 273.15, rtol=1e-15)
    assert data.units["a.distance"] == "m" and data.descriptions["a.distance"] == data.descriptions["a.y"]
    assert t[0] == 0.0 and data.signals["b.y"][0] == pytest.approx(2.0 * 268.15 / 0.001, rel=1e-12)
    rename = VariableMap("distance", "y")  # without factor and offset: another name, the same values
    assert (rename.to_theirs(2.5), rename.factor * 2.5 + rename.offset) == (2.5, 2.5)
