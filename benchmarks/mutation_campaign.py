"""Mutation testing of the engine and the paper's numbers with mutmut (docs/testing.md).

Each module is mutated in a copy of the committed tree of its own (``git archive HEAD``, laid out
as the installed packages and put first on ``PYTHONPATH``), so that the working tree is never
touched and two modules run side by side on two cores. mutmut changes one place of the module at a
time and runs tests on it (``-x``: the first failure kills the mutant). First the tests that ran
the mutated line's function on the unmutated copy (measured once under coverage.py, each test its
own context), fastest first; a mutant they let live is run against all the module's tests
(mutmut's ``--rerun-all``), so that the selection only saves time and never a mutant. The suite's
FMUs are built once per copy. Each mutant is one ``mutmut run ID`` process, its status kept in
mutmut's cache in the copy: run the same command again and the campaign goes on where it stopped.
The report (``OUT/report.json``, ``OUT/report.md``) counts per module the mutants killed, survived,
timed out and not yet run, and lists every survivor's diff for the review (killed by a sharper
test, or listed in docs/testing.md as equivalent with the reason). ``--recheck`` puts the tree
committed since (tests and the other modules) into the copies and runs their survivors again.

    python benchmarks/mutation_campaign.py [--modules cosim/units.py ...] [--jobs 2] [--out DIR] [--recheck]
        [--limit N]
"""

from __future__ import annotations

import argparse
import ast
import io
import json
import math
import os
import random
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import tarfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import coverage

REPO = Path(__file__).resolve().parents[1]
# module (under orchestrator/) -> the test files that cover it, fast ones first
MODULES = {
    "cosim/units.py": ["tests/test_units.py"],
    "cosim/loop_solver.py": ["tests/test_coupling.py"],
    "cosim/coupling.py": ["tests/test_coupling.py"],
    "cosim/manipulators.py": ["tests/test_manipulators.py"],
    "cosim/scenario_reader.py": [
        "tests/test_scenario.py",
        "tests/test_refusals.py",
        "tests/test_error_paths.py",
        "tests/test_bad_input.py",
    ],
    "cosim/system.py": [
        "tests/test_cosim.py",
        "tests/test_refusals.py",
        "tests/test_bad_input.py",
        "tests/test_types.py",
    ],
    "cosim/algorithm.py": ["tests/test_compiled.py", "tests/test_coupling.py", "tests/test_reliability.py"],
    "cosim/ssp.py": ["tests/test_ssp.py", "tests/test_refusals.py"],
    "cosim/log_reader.py": [
        "tests/test_streaming.py",
        "tests/test_logging.py",
        "tests/test_refusals_of_logs_and_studies.py",
        "tests/test_types.py",  # every type's dtype and an array's columns, read back
        "tests/test_plant_routes.py",  # a log through a variable map, read under both names
    ],
    "paper/indices.py": ["tests/test_indices.py"],
}
STATUSES = ("ok_killed", "bad_survived", "bad_timeout", "ok_suspicious", "untested", "skipped")


def restore_modules(folder: Path) -> None:
    """The copy's modules unmutated: a mutmut killed with its mutant in place leaves its backup."""
    for backup in (folder / "pkg").rglob("*.py.bak"):
        backup.replace(backup.with_suffix(""))


def lay_out_copy(folder: Path) -> None:
    """The committed tree in ``folder``, with ``pkg/`` holding the packages as installed."""
    if (folder / "pkg").exists():  # a copy of an earlier call: resume in it
        restore_modules(folder)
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


CONTEXTS_PLUGIN = """
import coverage, pytest

@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    current = coverage.Coverage.current()
    current.switch_context(item.nodeid)
    yield
    current.switch_context("")
"""

MUTMUT_CONFIG = """
import json
from pathlib import Path

_HERE = Path(__file__).parent
_SELECTION = json.loads((_HERE / "selection.json").read_text())


def pre_mutation(context):
    # the tests that ran the function of the mutated line (else the default: all of them)
    chosen = _SELECTION["by_line"].get(str(context.current_line_index + 1))
    if chosen is not None:
        context.config.test_command = _SELECTION["commands"][chosen]
"""


def runner(tests_file: Path, limit_s: float) -> str:
    """The shell command mutmut runs for a mutant: pytest on the node ids of ``tests_file``.

    mutmut counts a mutant killed only on exit status 1; here every way the tests fail to pass is
    one: failing tests, a collection error or node ids pytest no longer finds (the mutant broke an
    import: the same ids ran on the unmutated copy), the time limit (the mutant made a test hang).
    The tests run under timeout(1) with their output to /dev/null: mutmut reads the runner's
    output through a pty until it closes, and the command-line processes a test starts would hold
    it open after the test of a hanging mutant was killed.
    """
    tests = f"{sys.executable} -m pytest -x -q -p no:cacheprovider -n 0 @{tests_file}"
    script = f"timeout -k 5 {limit_s:.0f} {tests} > /dev/null 2>&1 || exit 1"
    return f"sh -c '{script}'"


def prebuilt_fmus(folder: Path, env: dict) -> None:
    """The suite's five FMUs built once for the campaign (``FUZZYSLIP_TEST_FMUS``, read by the
    ``fmu_dir`` fixture) instead of once per mutant: the builder is not among the mutated modules.
    The folder is made read-only, so that a test writing into it fails the unmutated run."""
    fmus = folder / "prebuilt_fmus"  # beside the tree's own fmus/ (the sources)
    env["FUZZYSLIP_TEST_FMUS"] = str(fmus)
    if fmus.exists():
        return
    build = "import sys, pathlib; from fuzzyslip.models.build import build_fmus; build_fmus(pathlib.Path(sys.argv[1]))"
    subprocess.run([sys.executable, "-c", build, str(fmus)], env=env, check=True, capture_output=True)
    for path in [fmus, *fmus.iterdir()]:
        path.chmod(path.stat().st_mode & ~0o222)


def function_spans(source: str) -> list[tuple[int, int]]:
    """``(first, last)`` lines of every function of a module, innermost last for each line."""
    spans = [
        (node.lineno, node.end_lineno or node.lineno)
        for node in ast.walk(ast.parse(source))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
    ]
    return sorted(spans, key=lambda span: (span[0], -span[1]))


def measure(folder: Path, target: str, tests: list, env: dict) -> None:
    """One run of the module's tests on the unmutated copy (which must pass: a campaign against a
    red suite would count nothing), under coverage.py with each test's node id as its context.

    Writes ``order.txt`` (every test, fastest first: with ``-x`` a mutant most tests catch dies in
    the cheapest one; mutmut's default command, and its rerun of a mutant that survived its
    selection: ``--rerun-all``) and ``selection.json``: for each line inside a function, the
    tests that executed that function, fastest first. A line outside any function (run on import)
    or of a function no test ran in the test process (only in a command-line subprocess, or not
    at all) keeps the full list."""
    if (folder / "selection.json").exists():
        return
    (folder / "campaign_contexts.py").write_text(CONTEXTS_PLUGIN)
    rc = folder / "contexts.coveragerc"
    rc.write_text(f"[run]\ndata_file = {folder / '.coverage.contexts'}\ninclude = {folder / target}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "coverage", "run", f"--rcfile={rc}", "-m", "pytest", "-q", "-p", "no:cacheprovider"]
        + ["-p", "campaign_contexts", "-n", "0", "--durations=0", "--durations-min=0", *tests],
        cwd=folder,
        env={**env, "PYTHONPATH": f"{env['PYTHONPATH']}:{folder}"},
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
    order = sorted(seconds, key=seconds.get)
    (folder / "order.txt").write_text("\n".join(order) + "\n")
    data = coverage.CoverageData(basename=str(folder / ".coverage.contexts"))
    data.read()
    ran = {line: set(ids) - {""} for line, ids in data.contexts_by_lineno(str(folder / target)).items()}

    def limit_s(tests) -> float:  # a test run's time limit: 60 s plus five times its unmutated time
        return 60 + 5 * sum(seconds[t] for t in tests)

    limits = {"all": limit_s(order)}
    commands = {"all": runner(folder / "order.txt", limits["all"])}
    by_line: dict[str, str] = {}
    source = (folder / target).read_text()
    for first, last in function_spans(source):
        chosen = set().union(*(ran.get(line, set()) for line in range(first, last + 1)))
        if not chosen:
            continue  # nested spans come later: a line keeps its innermost function's choice
        key = f"{first}-{last}"
        selected = [test for test in order if test in chosen]
        (folder / "select").mkdir(exist_ok=True)
        (folder / "select" / f"{key}.txt").write_text("\n".join(selected) + "\n")
        limits[key] = limit_s(selected)
        commands[key] = runner(folder / "select" / f"{key}.txt", limits[key])
        by_line.update({str(line): key for line in range(first, last + 1)})
    selection = {"commands": commands, "limits": limits, "by_line": by_line}
    (folder / "selection.json").write_text(json.dumps(selection, indent=1))
    (folder / "mutmut_config.py").write_text(MUTMUT_CONFIG)


REGISTER = """
import sys
from mutmut import add_mutations_by_file
from mutmut.cache import update_line_numbers

update_line_numbers(sys.argv[1])
add_mutations_by_file({}, sys.argv[1], [], None)
"""


def register_mutants(folder: Path, target: str, env: dict) -> None:
    """Every mutant of ``target`` in mutmut's cache of the copy, untested (once per copy)."""
    if (folder / ".mutmut-cache").exists() and (folder / ".mutmut-cache").stat().st_size:
        return
    proc = subprocess.run([sys.executable, "-c", REGISTER, target], cwd=folder, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"{folder}: mutmut could not list the mutants of {target}:\n{proc.stderr[-2000:]}")


def with_status(folder: Path, status: str) -> list[int]:
    with sqlite3.connect(folder / ".mutmut-cache") as db:
        return [row[0] for row in db.execute("SELECT id FROM Mutant WHERE status = ? ORDER BY id", (status,))]


def set_status(folder: Path, mutant: int, status: str) -> None:
    with sqlite3.connect(folder / ".mutmut-cache") as db:
        db.execute("UPDATE Mutant SET status = ? WHERE id = ?", (status, mutant))


def refresh_tree(folder: Path, target: str) -> None:
    """The copy's tree replaced by the committed one but for the mutated module, which must be
    the committed one still (the cache's mutants are its lines); measured again."""
    module = target.removeprefix("pkg/fuzzyslip/")
    committed = subprocess.run(
        ["git", "show", f"HEAD:orchestrator/{module}"], cwd=REPO, capture_output=True, check=True
    ).stdout
    if committed != (folder / target).read_bytes():
        raise SystemExit(f"{folder}: {module} changed since its campaign began: start a new one (another --out)")
    shutil.rmtree(folder / "pkg")
    for part in ("orchestrator", "fmus", "scenarios", "tests"):
        shutil.rmtree(folder / part)
    lay_out_copy(folder)
    prebuilt = folder / "prebuilt_fmus"  # built again from the new tree
    if prebuilt.exists():
        prebuilt.chmod(0o755)
        shutil.rmtree(prebuilt)
    for measured in ("selection.json", "order.txt", "mutmut_config.py"):
        (folder / measured).unlink(missing_ok=True)


def campaign(module: str, out: Path, recheck: bool = False, limit: int | None = None) -> dict:
    """Run (or resume) the mutants of ``module``; their counts and the survivors' diffs. With
    ``recheck``, the survivors of a campaign run again against the tests committed since."""
    folder = out / module.replace("/", "_").removesuffix(".py")
    lay_out_copy(folder)
    target = f"pkg/fuzzyslip/{module}"
    # No bytecode of the packages: a .pyc is checked by the source's mtime in whole seconds and
    # its size, so a mutant of the same size (`<` for `>`) written within the second of the
    # module's last write could run as the unmutated module (a hazard, guarded; not observed).
    env = {**os.environ, "PYTHONPATH": str(folder / "pkg"), "XDG_CACHE_HOME": str(folder / "cache")}
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    if recheck:
        refresh_tree(folder, target)
    for cached in (folder / "pkg").rglob("__pycache__"):
        shutil.rmtree(cached)
    prebuilt_fmus(folder, env)
    measure(folder, target, MODULES[module], env)
    selection = json.loads((folder / "selection.json").read_text())
    mutmut = [sys.executable, "-m", "mutmut"]
    register_mutants(folder, target, env)
    run = [*mutmut, "run", "--paths-to-mutate", target, "--runner", selection["commands"]["all"], "--rerun-all"]
    run += ["--tests-dir", "tests", "--test-time-base", "60", "--no-progress"]
    # one mutmut process per mutant: mutmut 2.5's loop over a file's mutants lost its worker and
    # then waited for ever (a status it could not store), so a campaign is driven from here
    wait_s = 2 * selection["limits"]["all"] + 120  # past the selection's and the full rerun's limits
    # in a seeded random order: a campaign stopped early has run a uniform sample of the mutants,
    # so its score so far estimates the module's
    pending = with_status(folder, "bad_survived") if recheck else with_status(folder, "untested")
    random.Random(module).shuffle(pending)
    for mutant in pending[:limit]:
        with open(folder / "mutmut.log", "a") as log:
            proc = subprocess.Popen(
                [*run, str(mutant)], cwd=folder, env=env, start_new_session=True, stdout=log, stderr=subprocess.STDOUT
            )
        try:
            proc.wait(timeout=wait_s)
        except subprocess.TimeoutExpired:  # past both runs' limits: the mutant hung the tests
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            set_status(folder, mutant, "bad_timeout")
        restore_modules(folder)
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
    killed = counts["ok_killed"] + counts["bad_timeout"] + counts["ok_suspicious"]
    return {
        "module": module,
        "tests": MODULES[module],
        **counts,
        "score": killed / tested if tested else None,
        "survivors": survivors,
    }


def wilson_interval(killed: int, tested: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % interval of a module's score estimated from ``tested`` mutants drawn at random."""
    p = killed / tested
    centre = (p + z * z / (2 * tested)) / (1 + z * z / tested)
    half = z * math.sqrt(p * (1 - p) / tested + z * z / (4 * tested * tested)) / (1 + z * z / tested)
    return centre - half, centre + half


def report(results: list, out: Path) -> str:
    header = "| module | mutants | killed | survived | timed out | not run | score | 95 % interval (a sample) |"
    lines = [header, "|---|---|---|---|---|---|---|---|"]
    for r in results:
        total = sum(r[s] for s in STATUSES)
        tested = total - r["untested"] - r["skipped"]
        score = "-" if r["score"] is None else f"{100 * r['score']:.1f} %"
        interval = "-"
        if r["untested"] and tested:
            low, high = wilson_interval(round(r["score"] * tested), tested)
            interval = f"{100 * low:.0f} to {100 * high:.0f} %"
        lines.append(
            f"| `{r['module']}` | {total} | {r['ok_killed']} | {r['bad_survived']} | {r['bad_timeout']} | "
            f"{r['untested']} | {score} | {interval} |"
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
    parser.add_argument(
        "--recheck", action="store_true", help="run the survivors again against the tree committed since"
    )
    parser.add_argument("--limit", type=int, help="run at most this many mutants of each module now (then resume)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(lambda module: campaign(module, args.out, args.recheck, args.limit), args.modules))
    print(report(results, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
