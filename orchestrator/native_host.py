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


def c_compiler() -> str | None:
    return shutil.which("gcc") or shutil.which("cc")


def compile_c(source: Path, output: Path, what: str, flags=(), libraries=()) -> Path:
    """Compile ``source`` against fmpy's FMI headers into ``output``; one-line errors."""
    compiler = c_compiler()
    if compiler is None:
        raise FuzzyslipError(f"building {what} needs a C compiler (gcc or cc) on PATH")
    if not source.exists():
        raise FuzzyslipError(f"{source}: C source of {what} not found (it ships with the repository, not the wheel)")
    proc = subprocess.run([compiler, "-O2", "-Wall", *flags, "-I", str(fmi_headers()), str(source), *libraries,
                           "-o", str(output)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise FuzzyslipError(f"{source}: {Path(compiler).name} failed: {proc.stderr.strip().splitlines()[-1]}")
    return output


def build_host(out_dir: Path, source: Path = SOURCE) -> Path:
    """Compile the C host with gcc; returns the executable."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return compile_c(source, out_dir / "fmu_host", "the C host", libraries=("-ldl",))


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
