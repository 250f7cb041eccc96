"""Compiling our C sources (the native twins, the C host, the compiled stepping loop) with
the machine's C compiler, against the FMI headers that fmpy ships; one-line errors."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import fmpy

from .errors import FuzzyslipError

WIN64_COMPILER = "x86_64-w64-mingw32-gcc"  # Debian's gcc-mingw-w64-x86-64


def fmi_headers() -> Path:
    """The FMI 2.0 C headers that fmpy ships."""
    return Path(fmpy.__file__).parent / "c-code"


def c_compiler() -> str | None:
    return shutil.which("gcc") or shutil.which("cc")


def win64_compiler() -> str | None:
    """The mingw-w64 cross compiler that builds the win64 DLLs and the Windows C host, if installed."""
    return shutil.which(WIN64_COMPILER)


def compile_c(source, output: Path, what: str, flags=(), libraries=(), compiler: str | None = None) -> Path:
    """Compile ``source`` (a C file or several) against fmpy's FMI headers into ``output``; one-line errors."""
    compiler = compiler or c_compiler()
    if compiler is None:
        raise FuzzyslipError(f"building {what} needs a C compiler (gcc or cc) on PATH")
    sources = [Path(source)] if isinstance(source, (str, Path)) else [Path(s) for s in source]
    for path in sources:
        if not path.exists():
            raise FuzzyslipError(f"{path}: C source of {what} not found (it ships with the repository, not the wheel)")
    proc = subprocess.run(
        [compiler, "-O2", "-Wall", *flags, "-I", str(fmi_headers()), *map(str, sources), *libraries, "-o", str(output)],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise FuzzyslipError(f"{sources[-1]}: {Path(compiler).name} failed: {proc.stderr.strip().splitlines()[-1]}")
    return output
