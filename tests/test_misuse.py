"""The misuse battery: every FMU we build, FMI 2.0 and 3.0, answers the calls a careless host
makes (wrong state, bad step, time going backwards, non-finite input, fixed parameter after
initialization, a call after an error, a reset) as the standard says: an error status and a
log message naming what is wrong, never OK, never a crash. Each case runs in a fresh process
of tests/misuse_host.c; the native cases also run under valgrind."""

import math
import shutil
import subprocess
from pathlib import Path

import fmpy
import pytest
from conftest import REPO
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from fuzzyslip.cosim.archives import safe_extract
from fuzzyslip.cosim.c_build import compile_c
from fuzzyslip.cosim.fmu_info import load_model_description
from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.catalogue import model_variables
from fuzzyslip.models.controller import CONTROLLER
from fuzzyslip.models.native import NATIVE_TWINS, TWIN_OF
from fuzzyslip.models.native_host import python_environment
from fuzzyslip.paper.scenarios import load_scenario
from fuzzyslip_models.component import INPUT, OUTPUT, PARAMETER
from fuzzyslip_models.components import COMPONENTS

SUPPRESSIONS = REPO / "tests" / "valgrind.supp"
NATIVE = (*NATIVE_TWINS, CONTROLLER.name)  # every FMU of ours built from C
MODELS = (*COMPONENTS, *NATIVE)
OK, ERROR, FATAL = 0, 3, 4


def first(model, test):
    return next((v.name for v in model_variables(model) if test(v)), None)


def real_input(model):
    return first(model, lambda v: v.causality == INPUT and v.type_name == "Real")


def fixed_parameter(model):
    return first(model, lambda v: v.causality == PARAMETER and not v.tunable and v.type_name == "Real")


# case -> (the fragment of the log message, the variable the case needs or None)
CASES = {
    "step_before_initialization": (lambda fmi, var: f"{fmi}DoStep is not allowed", None),
    "zero_step": (lambda fmi, var: f"{fmi}DoStep: communicationStepSize = 0", None),
    "negative_step": (lambda fmi, var: f"{fmi}DoStep: communicationStepSize = -0.001", None),
    "step_from_the_past": (lambda fmi, var: "is not the instance's time", None),
    "nan_input": (lambda fmi, var: f"input '{var}' = nan", real_input),
    "infinite_input": (lambda fmi, var: f"input '{var}' = inf", real_input),
    "fixed_parameter": (lambda fmi, var: f"parameter '{var}' is fixed", fixed_parameter),
    "step_after_terminate": (lambda fmi, var: f"{fmi}DoStep is not allowed", None),
}


def native(model):
    return model in NATIVE


def expected_status(model, version):
    """Our native twins and the status shim of the FMI 2.0 Python FMUs answer error;
    pythonfmu3 answers fatal for every Python exception (docs/fmus.md, "Misuse")."""
    return ERROR if native(model) or version == 2 else FATAL


def battery():
    for model in MODELS:
        for version in (2, 3):
            for case, (_, needs) in CASES.items():
                if needs is None or needs(model) is not None:
                    yield model, version, case


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return compile_c(
        REPO / "tests" / "misuse_host.c",
        tmp_path_factory.mktemp("misuse") / "misuse_host",
        "the misuse host",
        flags=("-Wextra",),
        libraries=("-ldl", "-lm"),
    )


@pytest.fixture(scope="module")
def extracted(tmp_path_factory, fmu_dir):
    """(model, version) -> (library, token, resources URI, value references by name)."""
    root = tmp_path_factory.mktemp("misuse_fmus")
    paths = {(m, 2): p for m, p in build_fmus(fmu_dir).items()}
    paths |= {(m, 3): p for m, p in build_fmus(root / "fmi3", fmi_version=3).items()}
    found = {}
    for (model, version), fmu in paths.items():
        md = load_model_description(fmu)
        folder = safe_extract(fmu, root / f"{model}_{version}")
        platform = fmpy.platform if version == 2 else fmpy.platform_tuple
        library = folder / "binaries" / platform / f"{md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"
        token = md.guid if version == 2 else md.instantiationToken
        found[model, version] = (
            library,
            token,
            (folder / "resources").as_uri(),
            {v.name: v.valueReference for v in md.modelVariables},
        )
    return found


def run_case(host, extracted, model, version, case, names=(), wrapper=(), inputs=()):
    library, token, resources, refs = extracted[model, version]
    args = [
        *wrapper,
        str(host),
        str(library),
        str(version),
        token,
        resources,
        case,
        *(str(refs[name]) for name in names),
        *(f"i{refs[name]}" for name in inputs),
    ]
    proc = subprocess.run(args, capture_output=True, text=True, env=python_environment(), timeout=300)
    statuses = [
        (line.split()[1], int(line.split()[2])) for line in proc.stdout.splitlines() if line.startswith("status ")
    ]
    messages = [line.split(" ", 2)[2] for line in proc.stdout.splitlines() if line.startswith("log ")]
    return proc, statuses, messages


@pytest.mark.parametrize("model, version, case", list(battery()))
def test_misuse_is_answered_with_an_error_and_a_message(host, extracted, model, version, case):
    fragment, needs = CASES[case]
    variable = needs(model) if needs else None
    proc, statuses, messages = run_case(host, extracted, model, version, case, [variable] if variable else [])
    assert proc.returncode == 0, proc.stderr[-2000:]  # no crash
    function, status = statuses[-1]  # the misuse is the last call made
    assert status == expected_status(model, version), (function, statuses, messages)
    assert all(s == OK for _, s in statuses[:-1]), statuses  # the calls before it were fine
    assert any(fragment(f"fmi{version}", variable) in m for m in messages), messages


@pytest.mark.parametrize("model, version", [(m, v) for m in MODELS for v in (2, 3) if native(m) or v == 2])
def test_a_call_after_an_error_is_refused(host, extracted, model, version):
    """After an error the instance is in the error state: the next step is refused too (and,
    for the native twins, says so). After pythonfmu3's fatal no call may follow at all."""
    proc, statuses, messages = run_case(host, extracted, model, version, "call_after_error")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert [s for _, s in statuses[-2:]] == [ERROR, ERROR], statuses
    if native(model):
        assert f"fmi{version}DoStep is not allowed in state 'error'" in messages[-1], messages


@pytest.mark.parametrize("model, version", [(m, v) for m in MODELS for v in (2, 3) if native(m) or v == 2])
def test_reset_returns_the_instance_to_its_start(host, extracted, model, version):
    """Inputs set, 100 steps, inputs changed, 100 steps; reset; the same again: the outputs
    repeat to the bit (FMI 2.0 Python FMUs: the status shim re-instantiates; pythonfmu3's
    fmi3Reset resets nothing, docs/fmus.md)."""
    outputs = [v.name for v in model_variables(model) if v.causality == OUTPUT and v.type_name == "Real"]
    inputs = [v.name for v in model_variables(model) if v.causality == INPUT and v.type_name == "Real"]
    proc, statuses, messages = run_case(host, extracted, model, version, "reset", outputs, inputs=inputs)
    assert proc.returncode == 0 and all(s == OK for _, s in statuses), (statuses, messages, proc.stderr[-2000:])
    values = [line.split()[1:] for line in proc.stdout.splitlines() if line.startswith("value ")]
    half = len(values) // 2
    assert half == 200 * len(outputs) and values[:half] == values[half:]
    assert len({v[2] for v in values[:half]}) > 1  # the outputs moved: a run to repeat, not a constant


class Slave:
    """One native twin through fmpy's FMI 2.0 or 3.0 slave, Float64 values by name."""

    def __init__(self, library, token, resources, refs, version, name):
        folder = Path(library).parents[2]
        kind = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = kind(guid=token, unzipDirectory=str(folder), modelIdentifier=Path(library).stem, instanceName=name)
        self.refs, self.version = refs, version
        if version == 2:
            self.fmu.instantiate()
            self.get, self.set = self.fmu.getReal, self.fmu.setReal
        else:
            self.fmu.instantiate()
            self.get, self.set = self.fmu.getFloat64, self.fmu.setFloat64

    def initialize(self, start_values):
        for name, value in start_values.items():
            if isinstance(value, str):
                (self.fmu.setString)([self.refs[name]], [value])
            elif isinstance(value, bool):
                self.fmu.setBoolean([self.refs[name]], [value])
            else:
                self.set([self.refs[name]], [float(value)])
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()


def paper_run(slaves, scenario):
    """The paper case, Gauss-Seidel in the scenario's order, the f_r event included; the plant's
    pose and the torques at every step."""
    for name, slave in slaves.items():
        slave.initialize(scenario.instances[name].start)
    event = scenario.events[0]
    inst, var = event.instance, event.variable
    before = slaves[inst].get([slaves[inst].refs[var]])[0]
    record = []
    h = scenario.step
    for k in range(scenario.steps):
        t = k * h
        if k == round(event.time / h):
            slaves[inst].set([slaves[inst].refs[var]], [before + event.value])
        for name in scenario.order:
            slave = slaves[name]
            for c in scenario.connections:
                if c.target == name:
                    source = slaves[c.source]
                    slave.set([slave.refs[c.target_variable]], source.get([source.refs[c.source_variable]]))
            slave.fmu.doStep(t, h)
        plant, fuzzy = slaves["plant"], slaves["fuzzy"]
        record.append(
            plant.get([plant.refs[n] for n in ("x", "y", "phi")])
            + fuzzy.get([fuzzy.refs[n] for n in ("tau_left", "tau_right")])
        )
    return record


@pytest.mark.parametrize("version", (2, 3))
def test_the_paper_case_run_reset_and_run_again_repeats_to_the_bit(extracted, version):
    """One set of native instances: the 23 s paper case, fmiReset on every instance, the paper
    case again: every step's pose and torques are the same bits (the f_r event of the first
    run is undone by the reset, as every other value)."""
    scenario = load_scenario("paper_case1").with_models(TWIN_OF)
    slaves = {name: Slave(*extracted[spec.model, version], version, name) for name, spec in scenario.instances.items()}
    first = paper_run(slaves, scenario)
    for slave in slaves.values():
        slave.fmu.reset()
    second = paper_run(slaves, scenario)
    for slave in slaves.values():
        slave.fmu.terminate()
        slave.fmu.freeInstance()
    assert len(first) == scenario.steps and first == second
    assert math.hypot(first[-1][0], first[-1][1]) > 2.0  # the robot went somewhere: the run is the real one


# under valgrind, every case on the FMUs whose C holds every model's (the one-FMU controller is
# built from the three controller twins' sources, the plant from its own); on those twins alone,
# the case that runs their whole lifecycle (initialization, 200 steps, reset, again). The state
# machine and the error paths are one C skeleton for all, which the full cases run twice per
# FMI version already; every case on every twin cost about a minute of the suite
EVERY_CASE_UNDER_VALGRIND = (CONTROLLER.name, "NativePlant")


@pytest.mark.parametrize("model, version", [(m, v) for m in NATIVE for v in (2, 3)])
def test_the_native_cases_run_clean_under_valgrind(host, extracted, model, version):
    """The misuse cases on the native FMUs, FMI 2.0 and 3.0: no invalid read or write."""
    assert shutil.which("valgrind"), "valgrind is needed (apt-get install valgrind; .ci/run installs it)"
    wrapper = ("valgrind", "--error-exitcode=99", f"--suppressions={SUPPRESSIONS}", "-q")
    cases = (*CASES, "call_after_error", "reset") if model in EVERY_CASE_UNDER_VALGRIND else ("reset",)
    for case in cases:
        needs = CASES[case][1] if case in CASES else None
        if needs is not None and needs(model) is None:
            continue
        names = [needs(model)] if needs else []
        inputs = [real_input(model)] if case == "reset" and real_input(model) else []
        proc, _, _ = run_case(host, extracted, model, version, case, names, wrapper, inputs)
        assert proc.returncode == 0, (model, version, case, proc.stderr[-3000:])
