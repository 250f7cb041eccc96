"""Build and run the sample C host (``fmus/c_host/fmu_host.c``) against our FMUs.

Shows and tests that the FMUs run in a non-Python FMI host. A pythonfmu FMU embeds
CPython, so the host process needs libpython preloaded and the packages the FMU imports
(numpy) on PYTHONPATH: :func:`python_environment` computes both (docs/fmus.md).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
from pathlib import Path

import fmpy

from .errors import FuzzyslipError

SOURCE = Path(__file__).resolve().parents[1] / "fmus" / "c_host" / "fmu_host.c"


def fmi_headers() -> Path:
    """The FMI 2.0 C headers that fmpy ships."""
    return Path(fmpy.__file__).parent / "c-code"


def build_host(out_dir: Path, source: Path = SOURCE) -> Path:
    """Compile the C host with gcc; returns the executable."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise FuzzyslipError("no C compiler (gcc or cc) on PATH; install gcc to build the C host")
    if not source.exists():
        raise FuzzyslipError(f"{source}: C host source not found (it ships with the repository, not the wheel)")
    out_dir.mkdir(parents=True, exist_ok=True)
    executable = out_dir / "fmu_host"
    proc = subprocess.run([compiler, "-O2", "-Wall", "-I", str(fmi_headers()), str(source), "-ldl", "-o",
                           str(executable)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise FuzzyslipError(f"{source}: gcc failed: {proc.stderr.strip().splitlines()[-1]}")
    return executable


def libpython() -> Path:
    """The shared libpython of this interpreter (what a non-Python host must preload)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise FuzzyslipError("this Python is built without a shared libpython; pythonfmu FMUs need one "
                             "in non-Python hosts (use a Python built with --enable-shared)")
    return Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")


def python_environment() -> dict:
    """Environment for a non-Python host: LD_PRELOAD of libpython, PYTHONPATH with our site-packages."""
    env = dict(os.environ)
    env["LD_PRELOAD"] = str(libpython())
    paths = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(paths))
    return env


def run_host(executable: Path, unzip_dir: Path, stop_time: float, step: float, csv: Path,
             assignments: dict | None = None) -> subprocess.CompletedProcess:
    """Run the C host on an extracted FMU; values in ``assignments`` are set before initialization."""
    args = [str(executable), str(unzip_dir), repr(stop_time), repr(step), str(csv)]
    args += [f"{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in (assignments or {}).items()]
    return subprocess.run(args, capture_output=True, text=True, env=python_environment(), timeout=600)
