"""Mutation testing of the engine and the paper's numbers with mutmut (docs/testing.md).

Each module is mutated in a copy of the committed tree of its own (``git archive HEAD``, laid out
as the installed packages and put first on ``PYTHONPATH``), so that the working tree is never
touched and two modules run side by side on two cores. mutmut changes one place of the module at a
time and runs the tests that cover it, fastest first (``-x``: the first failure kills the mutant); its cache in
the copy makes a campaign resumable: run the same command again and it goes on where it stopped.
The report (``OUT/report.json``, ``OUT/report.md``) counts per module the mutants killed, survived,
timed out and not yet run, and lists every survivor's diff for the review (killed by a sharper
test, or listed in docs/testing.md as equivalent with the reason).

    python benchmarks/mutation_campaign.py [--modules cosim/units.py ...] [--jobs 2] [--out DIR]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import re
import shutil
import sqlite3
import subprocess
import sys
import tarfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# module (under orchestrator/) -> the test files that cover it, fast ones first
MODULES = {
    "cosim/units.py": ["tests/test_units.py"],
    "cosim/loop_solver.py": ["tests/test_coupling.py"],
    "cosim/coupling.py": ["tests/test_coupling.py"],
    "cosim/manipulators.py": ["tests/test_manipulators.py"],
    "cosim/scenario_reader.py": ["tests/test_scenario.py", "tests/test_bad_input.py"],
    "cosim/system.py": ["tests/test_cosim.py", "tests/test_bad_input.py"],
    "cosim/algorithm.py": ["tests/test_compiled.py", "tests/test_coupling.py"],
    "cosim/ssp.py": ["tests/test_ssp.py"],
    "cosim/log_reader.py": ["tests/test_streaming.py", "tests/test_logging.py"],
    "paper/indices.py": ["tests/test_indices.py"],
}
TEST_LIMIT_S = 300  # one run of a module's tests; a mutant that makes them take longer counts as caught
STATUSES = ("ok_killed", "bad_survived", "bad_timeout", "ok_suspicious", "untested", "skipped")


def lay_out_copy(folder: Path) -> None:
    """The committed tree in ``folder``, with ``pkg/`` holding the packages as installed."""
    if (folder / "pkg").exists():  # a copy of an earlier call: resume in it
        # a campaign killed while a mutant was in place leaves mutmut's backup of the module
        for backup in (folder / "pkg").rglob("*.py.bak"):
            backup.replace(backup.with_suffix(""))
        return
    folder.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "archive", "HEAD"], cwd=REPO, capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    pkg = folder / "pkg"
    pkg.mkdir()
    shutil.copytree(folder / "orchestrator", pkg / "fuzzyslip")
    shutil.copytree(folder / "scenarios", pkg / "fuzzyslip" / "scenarios")
    shutil.copytree(folder / "fmus" / "fuzzyslip_models", pkg / "fuzzyslip_models")


def fastest_first(folder: Path, tests: list, env: dict) -> Path:
    """The module's tests as node ids, fastest first, in an argument file for pytest (``@file``):
    with ``-x`` a mutant most tests catch dies in the cheapest one. Measured once on the
    unmutated copy (which must pass: a campaign against a red suite would count nothing)."""
    order = folder / "order.txt"
    if order.exists():
        return order
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "0", "--durations=0"]
        + ["--durations-min=0", *tests],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise SystemExit(f"{folder}: the unmutated tests fail:\n{proc.stdout[-2000:]}")
    seconds: dict[str, float] = {}
    for line in proc.stdout.splitlines():
        match = re.match(r"\s*([0-9.]+)s (setup|call|teardown)\s+(\S.*)$", line)
        if match:
            seconds[match[3]] = seconds.get(match[3], 0.0) + float(match[1])
    order.write_text("\n".join(sorted(seconds, key=seconds.get)) + "\n")
    return order


def campaign(module: str, out: Path) -> dict:
    """Run (or resume) the mutants of ``module``; their counts and the survivors' diffs."""
    folder = out / module.replace("/", "_").removesuffix(".py")
    lay_out_copy(folder)
    target = f"pkg/fuzzyslip/{module}"
    env = {**os.environ, "PYTHONPATH": str(folder / "pkg"), "XDG_CACHE_HOME": str(folder / "cache")}
    # The tests run under timeout(1) with their output to /dev/null: mutmut reads the runner's
    # output through a pty until it closes, and the command-line processes a test starts would hold
    # it open after mutmut killed the test of a mutant that hangs (mutmut then waited for ever);
    # timeout kills the test's whole process group first, and mutmut's own limit comes later.
    order = fastest_first(folder, MODULES[module], env)
    tests = f"{sys.executable} -m pytest -x -q -p no:cacheprovider -n 0 @{order}"
    runner = f"sh -c 'timeout -k 5 {TEST_LIMIT_S} {tests} > /dev/null 2>&1'"
    mutmut = [sys.executable, "-m", "mutmut"]
    subprocess.run(
        [
            *mutmut,
            "run",
            "--paths-to-mutate",
            target,
            "--runner",
            runner,
            "--tests-dir",
            "tests",
            "--test-time-base",
            str(TEST_LIMIT_S + 30),
            "--no-progress",
        ],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
    )
    counts = dict.fromkeys(STATUSES, 0)
    survivors = []
    with sqlite3.connect(folder / ".mutmut-cache") as db:
        for status, count in db.execute("SELECT status, COUNT(*) FROM Mutant GROUP BY status"):
            counts[status] = count
        ids = [row[0] for row in db.execute("SELECT id FROM Mutant WHERE status = 'bad_survived' ORDER BY id")]
    for mutant in ids:
        shown = subprocess.run([*mutmut, "show", str(mutant)], cwd=folder, env=env, capture_output=True, text=True)
        survivors.append({"id": mutant, "diff": shown.stdout.strip()})
    tested = counts["ok_killed"] + counts["bad_survived"] + counts["bad_timeout"] + counts["ok_suspicious"]
    killed = counts["ok_killed"] + counts["bad_timeout"]  # a mutant that hangs the tests is caught
    return {
        "module": module,
        "tests": MODULES[module],
        **counts,
        "score": killed / tested if tested else None,
        "survivors": survivors,
    }


def report(results: list, out: Path) -> str:
    lines = ["| module | mutants | killed | survived | timed out | not run | score |", "|---|---|---|---|---|---|---|"]
    for r in results:
        total = sum(r[s] for s in STATUSES)
        score = "-" if r["score"] is None else f"{100 * r['score']:.1f} %"
        lines.append(
            f"| `{r['module']}` | {total} | {r['ok_killed']} | {r['bad_survived']} | {r['bad_timeout']} | "
            f"{r['untested']} | {score} |"
        )
    lines.append("")
    for r in results:
        for survivor in r["survivors"]:
            lines += [f"### {r['module']}: survivor {survivor['id']}", "", "```diff", survivor["diff"], "```", ""]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    (out / "report.json").write_text(json.dumps(results, indent=1))
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modules", nargs="+", default=list(MODULES), choices=list(MODULES))
    parser.add_argument("--jobs", type=int, default=2, help="modules mutated side by side (default: 2 cores)")
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "out" / "mutation")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(lambda module: campaign(module, args.out), args.modules))
    print(report(results, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
