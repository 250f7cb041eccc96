"""Our native FMUs' Windows binaries, run: the C host cross-compiled for win64 with mingw-w64
and run under Wine on the FMUs' win64 DLLs, against the same C host on Linux on their
linux64 libraries, over a scenario's closed loop (docs/fmus.md, "Windows")."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..cosim.archives import safe_extract
from ..cosim.errors import FuzzyslipError
from ..cosim.scenario import Scenario
from .native_host import build_host, host_assignment


def wine_command() -> list[str]:
    """The command that runs a win64 program here (Debian's wine64: ``/usr/lib/wine/wine64``)."""
    for candidate in (shutil.which("wine64"), shutil.which("wine"), "/usr/lib/wine/wine64"):
        if candidate and Path(candidate).exists():
            return [candidate]
    raise FuzzyslipError("running the win64 binaries needs Wine (apt-get install wine64)")


def host_arguments(scenario: Scenario, folders: dict, stop_time: float, csv_path: Path) -> list[str]:
    """The C host's arguments for ``scenario`` (instance -> extracted FMU folder in ``folders``):
    the folders in the stepping order, the time grid, the CSV, the start values, the connections."""
    order = list(scenario.order)
    values = [
        host_assignment(name, value) for instance in order for name, value in scenario.instances[instance].start.items()
    ]
    links = [
        f"{order.index(c.source)}.{c.source_variable}->{order.index(c.target)}.{c.target_variable}"
        for c in scenario.connections
    ]
    return [
        ",".join(str(folders[instance]) for instance in order),
        repr(stop_time),
        repr(scenario.step),
        str(csv_path),
        *values,
        *links,
    ]


@dataclass(frozen=True)
class Comparison:
    """One output of one instance: the largest difference Windows - Linux over the run, relative
    to the output's largest magnitude on Linux, and whether every value is the same double."""

    instance: str
    output: str
    relative: float
    bit_equal: bool


def run_host(command: list[str], arguments: list[str], env=None) -> None:
    proc = subprocess.run([*command, *arguments], capture_output=True, text=True, env=env, timeout=600)
    if proc.returncode != 0:
        raise FuzzyslipError(f"the C host ({' '.join(command)}) failed: {proc.stderr.strip()[-2000:]}")


def read_table(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array(rows[1:], dtype=float)


def compare_windows_to_linux(scenario: Scenario, fmus: dict, folder: Path, stop_time: float) -> list[Comparison]:
    """``scenario``'s instances (instance -> FMU file with linux64 and win64 binaries) in the C
    host, on Linux and under Wine, compared output by output (the C host's order and
    connections are the scenario's; its events are not applied, in neither run)."""
    folder = Path(folder)
    unzipped = {name: safe_extract(path, folder / "fmus" / name) for name, path in fmus.items()}
    runs = {}
    for label, windows in (("linux", False), ("windows", True)):
        host = build_host(folder / label, windows=windows)
        command = wine_command() + [str(host)] if windows else [str(host)]
        # a Wine prefix of our own: nothing of the user's, no prompt on its first start
        env = {**os.environ, "WINEPREFIX": str(folder / "wineprefix"), "WINEDEBUG": "-all"} if windows else None
        run_host(command, host_arguments(scenario, unzipped, stop_time, folder / f"{label}.csv"), env)
        runs[label] = read_table(folder / f"{label}.csv")
    (header, linux), (_, windows) = runs["linux"], runs["windows"]
    if windows.shape != linux.shape:
        raise FuzzyslipError(f"the Windows run gave {windows.shape[0]} rows, the Linux run {linux.shape[0]}")
    order = list(scenario.order)
    results = []
    for column, name in enumerate(header[1:], start=1):
        position, output = name.split(".", 1)
        scale = float(np.max(np.abs(linux[:, column]))) or 1.0
        difference = float(np.max(np.abs(windows[:, column] - linux[:, column])))
        results.append(
            Comparison(
                order[int(position)],
                output,
                difference / scale,
                bool(np.array_equal(windows[:, column], linux[:, column])),
            )
        )
    return results
