"""Our pythonfmu FMUs in a C host that frees, unloads and exits normally, as real tools do.

The C host (fmus/fuzzyslip_models/c_host/fmu_host.c) calls fmi2FreeInstance, dlclose and exit(): pythonfmu
0.7's teardown at exit used to read freed memory there (fixed in the status shim,
fmus/fuzzyslip_models/shim/status_shim.c). The environment is exactly what `fuzzyslip host-env` prints.
"""

import os
import shlex
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from conftest import REPO, run_cli

from fuzzyslip.cosim.archives import safe_extract
from fuzzyslip.models.build import COMPONENTS
from fuzzyslip.models.native_host import build_host

PYTHONFMU_MODELS = tuple(COMPONENTS)  # every FMU of ours that embeds CPython
RUNS = 20
SUPPRESSIONS = REPO / "tests" / "valgrind.supp"


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return build_host(tmp_path_factory.mktemp("host"))


@pytest.fixture(scope="module")
def unzipped(fmu_dir, tmp_path_factory):
    root = tmp_path_factory.mktemp("unzipped")
    return {model: safe_extract(fmu_dir / f"{model}.fmu", root / model) for model in PYTHONFMU_MODELS}


@pytest.fixture(scope="module")
def printed_environment():
    """The variables `fuzzyslip host-env` prints (sh syntax), parsed back."""
    proc = run_cli("host-env")
    assert proc.returncode == 0, proc.stderr
    env = {}
    for line in proc.stdout.splitlines():
        assert line.startswith("export "), line
        name, value = line[len("export ") :].split("=", 1)
        env[name] = shlex.split(value)[0]
    assert {"PYTHONHOME", "PYTHONPATH", "LD_PRELOAD"} <= set(env)
    return env


def run(host, dirs, env, folder: Path, wrapper=()):
    folder.mkdir(parents=True, exist_ok=True)
    return subprocess.run(
        [*wrapper, str(host), ",".join(map(str, dirs)), "0.01", "0.001", str(folder / "out.csv")],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


def test_host_env_alone_runs_every_pythonfmu_fmu(host, unzipped, printed_environment, tmp_path):
    """Only the printed variables, and another `python3` first on PATH (which used to break it)."""
    decoy = tmp_path / "decoy"
    decoy.mkdir()
    (decoy / "python3").symlink_to(shutil.which("true"))
    env = {**printed_environment, "PATH": f"{decoy}{os.pathsep}/usr/bin:/bin"}
    for model, folder in unzipped.items():
        proc = run(host, [folder], env, tmp_path / model)
        assert proc.returncode == 0, f"{model}: {proc.stderr[-2000:]}"


def test_host_env_checks_the_fmu_it_is_given(fmu_dir):
    proc = run_cli("host-env", "--shell", "fish", fmu_dir / "AdaptiveFuzzyController.fmu")
    assert proc.returncode == 0, proc.stderr
    assert "set -gx LD_PRELOAD" in proc.stdout and "checked:" in proc.stderr


@pytest.mark.parametrize(
    "group", [(m,) for m in PYTHONFMU_MODELS] + [("ReferenceTrajectory", "RobotPlant")], ids=lambda g: "+".join(g)
)
def test_twenty_clean_exits_in_a_row(host, unzipped, printed_environment, tmp_path, group):
    env = {**printed_environment, "MALLOC_CHECK_": "3"}
    dirs = [unzipped[m] for m in group]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda k: run(host, dirs, env, tmp_path / str(k)), range(RUNS)))
    codes = [r.returncode for r in results]
    failures = [r.stderr[-500:] for r in results if r.returncode != 0]
    assert codes == [0] * RUNS, failures[:1]


def test_valgrind_reports_no_invalid_access(host, unzipped, printed_environment, tmp_path):
    """All six pythonfmu FMUs in one process under memcheck: no invalid read, write or free."""
    assert shutil.which("valgrind"), "valgrind is needed (apt-get install valgrind; .ci/run installs it)"
    proc = run(
        host,
        list(unzipped.values()),
        printed_environment,
        tmp_path,
        wrapper=("valgrind", "--error-exitcode=99", f"--suppressions={SUPPRESSIONS}", "--num-callers=30"),
    )
    assert "finalizePythonInterpreter" not in proc.stderr
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr


LOAD_AND_EXIT = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

md = read_model_description(sys.argv[1])
fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="x")
fmu.instantiate()
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(0.0, 0.001)
fmu.terminate()
fmu.freeInstance()
"""


def python_under_memcheck(script_text: str, fmu: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """``script_text`` run with ``fmu`` as its argument by a Python under valgrind's memcheck
    (Python's own allocator off, so that memcheck sees every block)."""
    script = tmp_path / "load_and_exit.py"
    script.write_text(script_text)
    return subprocess.run(
        ["valgrind", f"--suppressions={SUPPRESSIONS}", sys.executable, str(script), str(fmu)],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONMALLOC": "malloc"},
        timeout=600,
    )


def test_our_fmi3_pythonfmu_fmus_release_python_in_order_at_exit(tmp_path):
    """An FMI 3.0 FMU of ours (pythonfmu3 behind the exit guard, fuzzyslip.models.exit_guard) in a
    Python process that exits normally, under memcheck: pythonfmu3's finalizePythonInterpreter no
    longer reads the interpreter state's freed control block (without the guard it does in every
    such process, and about one run of the command line in thirty aborted)."""
    from fuzzyslip.models.build import build_fmus

    fmus = tmp_path / "fmus"
    build_fmus(fmus, models=("KinematicController",), fmi_version=3)
    proc = python_under_memcheck(LOAD_AND_EXIT, fmus / "KinematicController.fmu", tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "finalizePythonInterpreter" not in proc.stderr, proc.stderr[-3000:]
    assert "Invalid read" not in proc.stderr and "Invalid free" not in proc.stderr


ENGINE_LOAD_AND_EXIT = """
import sys, tempfile
from pathlib import Path
from fuzzyslip.cosim.fmu import FmuInstance

instance = FmuInstance("plant", Path(sys.argv[1]), Path(tempfile.mkdtemp()))
instance.instantiate()
instance.setup_experiment(0.0, 1.0)
instance.enter_initialization()
instance.call("exitInitializationMode")
instance.initialized = True
instance.call("doStep", 0.0, 0.001)
instance.close()
"""


def test_a_foreign_pythonfmu_fmu_in_our_engine_releases_python_in_order_at_exit(tmp_path):
    """An FMU built by pythonfmu itself (no shim of ours: a user's, as docs/plants.md's route 2
    builds it) loaded by the engine in a Python process that exits normally, under memcheck: the
    engine registers the library's finalizePythonInterpreter as an exit handler
    (fuzzyslip.cosim.exit_order), so pythonfmu's destructor no longer reads the freed control block
    (without it valgrind shows that read in every such process, and about one run of the command
    line in fifteen aborted with "corrupted double-linked list")."""
    build = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", REPO / "examples" / "foreign_unicycle.py", "-d", tmp_path],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr
    proc = python_under_memcheck(ENGINE_LOAD_AND_EXIT, tmp_path / "ForeignUnicycle.fmu", tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY" in proc.stderr and "finalizePythonInterpreter" not in proc.stderr, proc.stderr[-3000:]
