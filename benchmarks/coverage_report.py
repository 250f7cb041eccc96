"""Branch coverage of the suite per module, and every ``raise FuzzyslipError`` reached or not
(docs/testing.md).

Runs the README's test command under coverage.py (branch coverage, every Python subprocess the
tests start measured too: ``patch = subprocess``, so the command line the tests run counts), then
writes ``OUT/coverage.md``: statements, branches and their coverage for each module of the
``fuzzyslip`` package, and each ``raise`` of ``FuzzyslipError`` (or of a subclass) in
``orchestrator/`` whose line no test executed.

    python benchmarks/coverage_report.py [--out DIR] [--report-only] [pytest arguments ...]
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "orchestrator"
ERRORS = {"FuzzyslipError", "RunStopped", "LoopFailure"}  # the one error type and its subclasses


def raises(path: Path) -> list[tuple[int, str, str]]:
    """``(line, error name, source text)`` of every ``raise`` of one of our error types in the module."""
    source = path.read_text()
    found = []
    for node in ast.walk(ast.parse(source, str(path))):
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
            func = node.exc.func
            name = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""
            if name in ERRORS:
                found.append((node.lineno, name, " ".join((ast.get_source_segment(source, node) or "").split())))
    return found


# Raises the suite does not reach, and why: module -> (a fragment of the raise's text, the reason).
# A raise unreached and not listed here is reported as lacking both a test and a reason.
BENCH_TOOLS = (
    "the bench's own tools failing (libcosim, the C host, a scale run): `fuzzyslip bench` runs outside the suite"
)
ZIP_GUARD = (
    "a guard: zipfile stops a member at its declared size and checks its CRC, so the bytes read cannot "
    "pass the declared ones (tested: a size that lies fails its CRC)"
)
WHY_UNREACHED = {
    "bench.py": [
        ("libcosim did not run", BENCH_TOOLS),
        ("the C host failed on the native case", BENCH_TOOLS),
        ("the C host failed on {fmu.name}", BENCH_TOOLS),
        ("scale: ", BENCH_TOOLS),
    ],
    "cosim/algorithm.py": [
        (
            "a NULL FMI function pointer",
            "defensive: fmpy hands over every function of the FMI API, or fails to load the FMU first",
        ),
    ],
    "cosim/archives.py": [
        ("holds more than the", ZIP_GUARD),
        ("decompresses past the", ZIP_GUARD),
    ],
    "cosim/executors.py": [
        (
            "cannot read the file to send to the workers",
            "a race: the file was read when its scenario was loaded, and removed before the Dask workers were sent it",
        ),
    ],
    "cosim/mcap_log.py": [
        (
            "cannot write the log ({exc})",
            "defensive: the SDK writes through LogSink, which takes every I/O failure (tested), and its "
            "writer options are ours, from checked values",
        ),
    ],
    "cosim/model_exchange.py": [
        ("the solver's time is", "defensive: scipy's solvers return finite times between finite bounds"),
    ],
    "models/mujoco.py": [
        (
            "the Windows wheel of",
            "needs pip to fail fetching the Windows wheel (no network) where the suite just used it",
        ),
        (
            "the robot's MJCF could not be written",
            "defensive: the MJCF of the defaults is always written (the buffer is sized by the same call)",
        ),
    ],
    "models/native_host.py": [
        (
            "the C host did not run it with this environment",
            "needs a host environment that breaks a pythonfmu FMU, which the suite's machine does not have",
        ),
    ],
    "models/wine.py": [
        ("the C host (", "needs the C host to fail under Wine, which runs it in the suite"),
        (
            "the Windows run gave",
            "a Windows run of another length than the Linux one: a defect the Wine tests would show as this error",
        ),
    ],
}


def why_unreached(module: str, text: str) -> str | None:
    return next((why for fragment, why in WHY_UNREACHED.get(module, ()) if fragment in text), None)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "out" / "coverage")
    parser.add_argument(
        "--report-only", action="store_true", help="write the report from the data of the last run in OUT"
    )
    args, pytest_args = parser.parse_known_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    rc = out / "coveragerc"
    rc.write_text(
        "[run]\nbranch = true\nparallel = true\npatch = subprocess\n"
        f"data_file = {out / '.coverage'}\nsource_pkgs = fuzzyslip\n"
        "[json]\nshow_contexts = false\n"
    )
    env = {**os.environ, "COVERAGE_RCFILE": str(rc)}
    report = out / "coverage.json"
    if args.report_only:
        tests = json.loads((out / "status.json").read_text())["suite_exit_status"]
    else:
        for stale in out.glob(".coverage*"):
            stale.unlink()
        tests = subprocess.run(
            [sys.executable, "-m", "coverage", "run", "-m", "pytest", *pytest_args], cwd=REPO, env=env
        ).returncode
        (out / "status.json").write_text(json.dumps({"suite_exit_status": tests}))
        subprocess.run([sys.executable, "-m", "coverage", "combine", "--quiet"], cwd=REPO, env=env, check=True)
        subprocess.run([sys.executable, "-m", "coverage", "json", "--quiet", "-o", str(report)], cwd=REPO, env=env)
    data = json.loads(report.read_text())["files"]
    rows = ["| module | statements | covered | branches | covered | cover |", "|---|---|---|---|---|---|"]
    unreached = []
    for name, entry in sorted(data.items()):
        path = Path(name)
        if not path.is_absolute():
            path = REPO / path
        try:
            module = path.resolve().relative_to(PACKAGE)
        except ValueError:
            continue
        s = entry["summary"]
        rows.append(
            f"| `{module.as_posix()}` | {s['num_statements']} | {s['covered_lines']} | {s['num_branches']} | "
            f"{s['covered_branches']} | {s['percent_covered']:.1f} % |"
        )
        executed = set(entry["executed_lines"])
        for line, error, text in sorted(raises(path)):
            if line not in executed:
                why = why_unreached(module.as_posix(), text)
                unreached.append(
                    f"- `{module.as_posix()}:{line}` ({error}): "
                    + (why if why else f"**no test and no reason**: `{text[:160]}`")
                )
    total = json.loads(report.read_text())["totals"]
    text = "\n".join(
        [
            f"Suite exit status {tests}; total {total['percent_covered']:.1f} % of statements and branches.",
            "",
            *rows,
            "",
            f"{len(unreached)} raise statements of our error types no test reached, "
            f"{sum('no test and no reason' in line for line in unreached)} of them without a reason:",
            "",
            *unreached,
        ]
    )
    (out / "coverage.md").write_text(text + "\n")
    print(text)
    return tests


if __name__ == "__main__":
    sys.exit(main())
