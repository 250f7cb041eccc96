"""The native C twins against their Python originals, their binaries, and run --native.

The Python core is the readable reference: every output of every native twin must equal
the in-process run of the math core (which equals the pythonfmu FMUs exactly, tested in
test_orchestrator.py) over the full paper run, for both cases and the consistent mapping.
"""

import shutil
import subprocess

import numpy as np
import pytest
from conftest import SCENARIOS, run_cli

from fuzzyslip.cosim.archives import safe_extract
from fuzzyslip.cosim.c_build import WIN64_COMPILER
from fuzzyslip.cosim.fmu import FmuInstance
from fuzzyslip.models.native import NATIVE_TWINS, TWIN_OF
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario

PAPER_RUNS = {
    "case1": ("paper_case1.toml", ()),
    "case2": ("paper_case2.toml", ()),
    "case1_consistent": ("paper_case1.toml", (("fuzzy", "torque_mapping", "consistent"),)),
}
# the fmi2 functions Model Exchange adds (FMI 2.0 section 3.2), for a twin that offers it (NativePlant)
MODEL_EXCHANGE_FUNCTIONS = (
    "EnterEventMode",
    "NewDiscreteStates",
    "EnterContinuousTimeMode",
    "CompletedIntegratorStep",
    "SetTime",
    "SetContinuousStates",
    "GetDerivatives",
    "GetEventIndicators",
    "GetContinuousStates",
    "GetNominalsOfContinuousStates",
)
# every fmi2 function of a co-simulation FMU that can get, set and serialize its state
CO_SIMULATION_FUNCTIONS = (
    "GetTypesPlatform",
    "GetVersion",
    "SetDebugLogging",
    "Instantiate",
    "FreeInstance",
    "SetupExperiment",
    "EnterInitializationMode",
    "ExitInitializationMode",
    "Terminate",
    "Reset",
    "GetReal",
    "GetInteger",
    "GetBoolean",
    "GetString",
    "SetReal",
    "SetInteger",
    "SetBoolean",
    "SetString",
    "GetFMUstate",
    "SetFMUstate",
    "FreeFMUstate",
    "SerializedFMUstateSize",
    "SerializeFMUstate",
    "DeSerializeFMUstate",
    "GetDirectionalDerivative",
    "SetRealInputDerivatives",
    "GetRealOutputDerivatives",
    "DoStep",
    "CancelStep",
    "GetStatus",
    "GetRealStatus",
    "GetIntegerStatus",
    "GetBooleanStatus",
    "GetStringStatus",
)


def replay(fmu, instance, scenario, signals, tmp_path):
    """Run one FMU alone on the inputs ``instance`` saw in the in-process run ``signals``
    (Gauss-Seidel: a source earlier in the order was already stepped), with its start
    values and events; returns the largest difference of each output, relative to the
    output's largest magnitude over the run (at least 1)."""
    position = {name: i for i, name in enumerate(scenario.order)}
    inputs = [
        (c.target_variable, f"{c.source}.{c.source_variable}", position[c.source] < position[instance])
        for c in scenario.connections
        if c.target == instance
    ]
    inst = FmuInstance(instance, fmu, tmp_path / instance)
    inst.instantiate()
    inst.call("setupExperiment", None, scenario.start_time)
    for name, value in scenario.instances[instance].start.items():
        inst.set_value(name, value)
    inst.call("enterInitializationMode")
    for name, source, _ in inputs:
        inst.set_value(name, signals[source][0])
    inst.call("exitInitializationMode")
    inst.initialized = True
    outputs = [v for v in inst.model_description.modelVariables if v.causality == "output"]
    vrs = [v.valueReference for v in outputs]
    values = [inst.call("getReal", vrs)]
    h = scenario.step
    for k in range(scenario.steps):
        t = scenario.start_time + k * h
        for event in scenario.events:
            if event.instance == instance and abs(event.time - t) < h / 2:  # the paper's f_r bias
                inst.set_value(event.variable, inst.get_value(event.variable) + event.value)
        for name, source, upstream in inputs:
            inst.set_value(name, signals[source][k + 1 if upstream else k])
        inst.call("doStep", t, h)
        values.append(inst.call("getReal", vrs))
    inst.close()
    values = np.array(values)
    worst = {}
    for i, v in enumerate(outputs):
        reference = signals[f"{instance}.{v.name}"]
        worst[v.name] = float(np.max(np.abs(values[:, i] - reference))) / max(1.0, float(np.max(np.abs(reference))))
    return worst


@pytest.mark.parametrize("run", PAPER_RUNS)
@pytest.mark.parametrize("component", sorted(TWIN_OF))
def test_each_native_twin_equals_the_python_core_over_the_paper_run(fmu_dir, tmp_path, run, component):
    """Each twin on exactly the inputs its Python original saw: every output to 1e-12."""
    file, overrides = PAPER_RUNS[run]
    scenario = load_scenario(SCENARIOS / file).with_overrides(start_values=overrides)
    python = paper_run(run)
    instance = next(name for name, spec in scenario.instances.items() if spec.model == component)
    worst = replay(fmu_dir / f"{TWIN_OF[component]}.fmu", instance, scenario, python.signals, tmp_path)
    print(run, component, "largest relative differences:", sorted(worst.items(), key=lambda kv: -kv[1])[:3])
    assert max(worst.values()) < 1e-12, max(worst.items(), key=lambda kv: kv[1])


_PAPER_RUNS = {}


def paper_run(run):
    """The in-process run of PAPER_RUNS[run], computed once per session."""
    if run not in _PAPER_RUNS:
        file, overrides = PAPER_RUNS[run]
        _PAPER_RUNS[run] = run_in_process(load_scenario(SCENARIOS / file).with_overrides(start_values=overrides))
    return _PAPER_RUNS[run]


@pytest.mark.parametrize("run", PAPER_RUNS)
def test_all_native_twins_together_give_the_python_indices(fmu_dir, tmp_path, run):
    """The closed loop of native twins: indices to 1e-9 (stiff plant outputs amplify round-off)."""
    file, overrides = PAPER_RUNS[run]
    scenario = load_scenario(SCENARIOS / file).with_overrides(start_values=overrides)
    native = run_fmi(scenario.with_models(TWIN_OF), tmp_path / "native.mcap", fmu_dir)
    for kind in ("rmse", "max"):
        for error, value in paper_run(run).indices[kind].items():
            assert native.indices[kind][error] == pytest.approx(value, rel=1e-9)


def test_run_native_gives_the_indices_of_the_pythonfmu_run(fmu_dir, tmp_path):
    scenario = str(SCENARIOS / "paper_case1.toml")
    results = []
    for extra, log in ((("--native",), "n.mcap"), ((), "p.mcap")):
        proc = run_cli(
            "run", scenario, *extra, "--stop-time", "3", "--json", "--fmu-dir", fmu_dir, "--log", tmp_path / log
        )
        assert proc.returncode == 0, proc.stderr
        results.append(__import__("json").loads(proc.stdout))
    native, python = results
    for kind in ("rmse", "max"):
        for error, value in python[kind].items():
            assert native[kind][error] == pytest.approx(value, rel=1e-9)


@pytest.mark.parametrize("twin", NATIVE_TWINS)
def test_native_binaries_carry_no_python(fmu_dir, tmp_path, twin):
    unzip = safe_extract(fmu_dir / f"{twin}.fmu", tmp_path / twin)
    for binary in (unzip / "binaries").rglob("*"):
        if binary.is_file():
            data = binary.read_bytes()
            assert b"libpython" not in data and b"Py_Initialize" not in data, binary


@pytest.mark.parametrize("twin", [t for t in NATIVE_TWINS if NATIVE_TWINS[t].serializable])
def test_serialized_state_round_trip(fmu_dir, tmp_path, twin):
    from test_fmus import DRIVES

    inst = FmuInstance("i", fmu_dir / f"{twin}.fmu", tmp_path / "x")
    inst.instantiate()
    inst.call("setupExperiment", None, 0.0)
    inst.call("enterInitializationMode")
    inst.call("exitInitializationMode")
    inst.initialized = True
    outputs = [o.variable.valueReference for o in inst.model_description.outputs]

    def drive(steps):
        rows = []
        for k in steps:
            for name, value in DRIVES[twin].items():
                inst.set_value(name, value * (1 + 0.001 * k))
            inst.call("doStep", k * 1e-3, 1e-3)
            rows.append(inst.call("getReal", outputs))
        return rows

    drive(range(50))
    state = inst.call("getFMUstate")
    serialized = inst.call("serializeFMUstate", state)
    inst.call("freeFMUstate", state)
    first = drive(range(50, 120))
    restored = inst.call("deSerializeFMUstate", serialized)
    inst.call("setFMUstate", restored)
    inst.call("freeFMUstate", restored)
    second = drive(range(50, 120))
    inst.close()
    assert first == second and first[0] != first[-1]


@pytest.mark.parametrize(
    "twin, parameter, value, rule",
    [
        ("NativeKinematicController", "k_L", -1.0, "must be >= 0"),
        ("NativeAdaptiveFuzzyController", "widths_omega", "0.4 0.4", "needs one width per centre"),
        ("NativeAdaptiveFuzzyController", "torque_mapping", "diagonal", "must be one of paper, consistent"),
        ("NativeReferenceTrajectory", "shape", "spiral", "must be one of paper"),
        ("NativeReferenceTrajectory", "shape", "csv", "the native twin has no 'csv' shape"),
    ],
)
def test_invalid_parameters_are_fmi2error_naming_the_parameter(fmu_dir, tmp_path, twin, parameter, value, rule):
    inst = FmuInstance("i", fmu_dir / f"{twin}.fmu", tmp_path / "x")
    inst.instantiate()
    inst.call("setupExperiment", None, 0.0)
    inst.set_value(parameter, value)
    with pytest.raises(Exception) as info:
        inst.call("enterInitializationMode", time=0.0)
    message = str(info.value)
    assert "returned error" in message and f"parameter '{parameter}'" in message and rule in message
    assert not inst.fatal
    inst.close()


@pytest.mark.parametrize("twin", NATIVE_TWINS)
def test_win64_dll_exports_every_promised_function(fmu_dir, tmp_path, twin):
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    assert shutil.which(WIN64_COMPILER) and objdump, "the mingw-w64 cross compiler is needed (.ci/run installs it)"
    unzip = safe_extract(fmu_dir / f"{twin}.fmu", tmp_path / twin)
    dll = unzip / "binaries" / "win64" / f"{twin}.dll"
    table = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    exported = set(table.split())
    promised = CO_SIMULATION_FUNCTIONS + (MODEL_EXCHANGE_FUNCTIONS if NATIVE_TWINS[twin].states else ())
    missing = [f"fmi2{name}" for name in promised if f"fmi2{name}" not in exported]
    assert not missing, missing
