"""Build and run the sample C host (``fmus/fuzzyslip_models/c_host/fmu_host.c``) against our FMUs.

Shows and tests that the FMUs run in a non-Python FMI host. A pythonfmu FMU embeds
CPython, so the host process needs this Python's libpython preloaded, PYTHONHOME set to
its installation (else the embedded interpreter may pick up another ``python3``'s standard
library) and the packages the FMU imports (numpy) on PYTHONPATH: :func:`host_environment`
computes exactly those, ``fuzzyslip host-env`` prints them (docs/fmus.md).
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import fuzzyslip_models

from ..cosim.c_build import WIN64_COMPILER, compile_c, win64_compiler
from ..cosim.errors import FuzzyslipError

SOURCE = Path(fuzzyslip_models.__file__).parent / "c_host" / "fmu_host.c"


def build_host(out_dir: Path, source: Path = SOURCE, windows: bool = False) -> Path:
    """Compile the C host with gcc (``windows``: for win64 with the mingw-w64 cross compiler, to
    run under Wine); returns the executable."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if not windows:
        return compile_c(source, out_dir / "fmu_host", "the C host", libraries=("-ldl",))
    if win64_compiler() is None:
        raise FuzzyslipError(
            f"building the Windows C host needs {WIN64_COMPILER} on PATH (apt-get install gcc-mingw-w64-x86-64)"
        )
    return compile_c(
        source, out_dir / "fmu_host.exe", "the Windows C host", flags=("-static-libgcc",), compiler=win64_compiler()
    )


def libpython() -> Path:
    """The shared libpython of this interpreter (what a non-Python host must preload)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise FuzzyslipError(
            "this Python is built without a shared libpython; pythonfmu FMUs need one "
            "in non-Python hosts (use a Python built with --enable-shared)"
        )
    return Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")


def host_environment() -> dict:
    """The variables a non-Python FMI host needs to run our pythonfmu FMUs, and only those."""
    paths = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    env = {"PYTHONHOME": sys.base_prefix, "PYTHONPATH": os.pathsep.join(dict.fromkeys(paths))}
    if sys.platform == "darwin":
        env["DYLD_INSERT_LIBRARIES"] = str(libpython())
    elif sys.platform != "win32":
        env["LD_PRELOAD"] = str(libpython())
    return env


def python_environment() -> dict:
    """This process's environment plus :func:`host_environment` (for the C host in tests)."""
    return {**os.environ, **host_environment()}


SHELLS = ("sh", "fish", "cmd")


def format_environment(env: dict, shell: str = "sh") -> str:
    """``env`` as lines that ``shell`` evaluates (``eval "$(fuzzyslip host-env)"`` in sh)."""
    if shell == "sh":
        return "\n".join(f"export {name}={shlex.quote(value)}" for name, value in env.items())
    if shell == "fish":
        return "\n".join(f"set -gx {name} {shlex.quote(value)}" for name, value in env.items())
    if shell == "cmd":
        return "\n".join(f'set "{name}={value}"' for name, value in env.items())
    raise FuzzyslipError(f"--shell {shell!r} is not one of {', '.join(SHELLS)}")


def check_host_environment(fmu: Path, env: dict) -> None:
    """Load ``fmu`` in the C host with exactly ``env``, run one step, exit; raise on failure."""
    from ..cosim.archives import safe_extract
    from ..cosim.fmu_info import load_model_description

    load_model_description(Path(fmu))  # a clear error for a missing file or one that is not an FMU
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_host_env_") as folder:
        folder = Path(folder)
        unzip = safe_extract(Path(fmu), folder / "fmu")
        host = build_host(folder)
        proc = subprocess.run(
            [str(host), str(unzip), "0.001", "0.001", str(folder / "out.csv")],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
        )
    if proc.returncode != 0:
        detail = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]
        raise FuzzyslipError(f"{fmu}: the C host did not run it with this environment: {detail}")


def host_assignment(name: str, value) -> str:
    """``NAME=VALUE`` as the C host reads it (booleans as ``true`` / ``false``)."""
    return f"{name}={str(value).lower() if isinstance(value, bool) else value}"


def run_host(
    executable: Path, unzip_dir: Path, stop_time: float, step: float, csv: Path, assignments: dict | None = None
) -> subprocess.CompletedProcess:
    """Run the C host on an extracted FMU; values in ``assignments`` are set before initialization."""
    args = [str(executable), str(unzip_dir), repr(stop_time), repr(step), str(csv)]
    args += [host_assignment(k, v) for k, v in (assignments or {}).items()]
    return subprocess.run(args, capture_output=True, text=True, env=python_environment(), timeout=600)
