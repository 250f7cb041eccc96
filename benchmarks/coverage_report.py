"""Branch coverage of the suite per module, and every ``raise FuzzyslipError`` reached or not
(docs/testing.md).

Runs the README's test command under coverage.py (branch coverage, every Python subprocess the
tests start measured too: ``patch = subprocess``, so the command line the tests run counts), then
writes ``OUT/coverage.md``: statements, branches and their coverage for each module of the
``fuzzyslip`` package, and each ``raise`` of ``FuzzyslipError`` (or of a subclass) in
``orchestrator/`` whose line no test executed.

    python benchmarks/coverage_report.py [--out DIR] [pytest arguments ...]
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


def raises(path: Path) -> list[tuple[int, str]]:
    """``(line, error name)`` of every ``raise`` of one of our error types in the module."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
            func = node.exc.func
            name = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""
            if name in ERRORS:
                found.append((node.lineno, name))
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "out" / "coverage")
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
    for stale in out.glob(".coverage*"):
        stale.unlink()
    tests = subprocess.run(
        [sys.executable, "-m", "coverage", "run", "-m", "pytest", *pytest_args], cwd=REPO, env=env
    ).returncode
    subprocess.run([sys.executable, "-m", "coverage", "combine", "--quiet"], cwd=REPO, env=env, check=True)
    report = out / "coverage.json"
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
        for line, error in sorted(raises(path)):
            if line not in executed:
                unreached.append(
                    f"- `{module.as_posix()}:{line}` ({error}): `{path.read_text().splitlines()[line - 1].strip()}`"
                )
    total = json.loads(report.read_text())["totals"]
    text = "\n".join(
        [
            f"Suite exit status {tests}; total {total['percent_covered']:.1f} % of statements and branches.",
            "",
            *rows,
            "",
            f"{len(unreached)} raise statements of our error types no test reached:",
            "",
            *unreached,
        ]
    )
    (out / "coverage.md").write_text(text + "\n")
    print(text)
    return tests


if __name__ == "__main__":
    sys.exit(main())
