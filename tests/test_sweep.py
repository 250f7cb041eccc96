"""Sweeps: the same rows whatever the executor (local pool, Dask LocalCluster), a point equal
to the single run, failed points recorded, --resume after a kill, the summary."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import REPO, SCENARIOS, assert_one_line_error, run_cli

from fuzzyslip.studies.sweep import columns, design_from_dict, load_design, run_sweep

GRID = """
[sweep]
scenario = "{scenario}"
stop_time = 0.3
mode = "grid"
[parameters]
"plant.peak_adhesion" = [0.5, 0.8]
"fuzzy.gamma_v" = [500.0, 1500.0]
"""


def write_design(tmp_path, text, name="design.toml", scenario=SCENARIOS / "paper_case1.toml"):
    path = tmp_path / name
    path.write_text(text.format(scenario=scenario.as_posix()))
    return path


def rows_of(results):
    with open(results, newline="") as handle:
        rows = sorted(csv.DictReader(handle), key=lambda row: int(row["run"]))
    return [{k: v for k, v in row.items() if k not in ("wall_s", "log")} for row in rows]


def test_a_grid_gives_the_same_rows_on_every_executor_and_a_point_equals_the_single_run(tmp_path, fmu_dir):
    design = write_design(tmp_path, GRID)
    results = {}
    for label, options in (("one", ("--workers", "1")), ("two", ("--workers", "2")), ("dask", ("--dask", "local:2"))):
        proc = run_cli("sweep", design, "--out", tmp_path / label, "--fmu-dir", fmu_dir, *options)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        results[label] = rows_of(tmp_path / label / "results.csv")
    assert len(results["one"]) == 4 and all(row["status"] == "ok" for row in results["one"])
    assert results["one"] == results["two"] == results["dask"]  # every index to the last bit (repr)
    point = results["one"][3]
    assert (point["plant.peak_adhesion"], point["fuzzy.gamma_v"]) == ("0.8", "1500.0")
    single = run_cli(
        "run",
        SCENARIOS / "paper_case1.toml",
        "--stop-time",
        "0.3",
        "--set",
        "plant.peak_adhesion=0.8",
        "--set",
        "fuzzy.gamma_v=1500.0",
        "--fmu-dir",
        fmu_dir,
        "--log",
        tmp_path / "single.mcap",
        "--json",
    )
    indices = json.loads(single.stdout)
    for kind in ("rmse", "max"):
        for name, value in indices[kind].items():
            assert point[f"{kind}_{name}"] == repr(value)
    summary = (tmp_path / "one" / "summary.md").read_text()
    assert "4 runs, 4 ok, 0 failed" in summary and (tmp_path / "one" / "sweep_heatmaps.png").stat().st_size > 0


def test_an_invalid_point_is_recorded_and_the_others_finish(tmp_path):
    design = write_design(
        tmp_path,
        """
[sweep]
scenario = "{scenario}"
stop_time = 0.2
runner = "in-process"
[parameters]
"plant.peak_adhesion" = [0.5, -1.0, 0.8]
""",
    )
    proc = run_cli("sweep", design, "--out", tmp_path / "out", "--workers", "2")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    rows = rows_of(tmp_path / "out" / "results.csv")
    assert [row["status"] == "ok" for row in rows] == [True, False, True]
    assert "peak_adhesion" in rows[1]["status"] and rows[1]["rmse_e_x"] == ""
    assert "run 1: " in proc.stdout and (tmp_path / "out" / "sweep_plant.peak_adhesion.png").exists()


def test_resume_after_a_killed_sweep_runs_only_the_missing_points(tmp_path):
    design = write_design(
        tmp_path,
        """
[sweep]
scenario = "{scenario}"
stop_time = 1.5
runner = "in-process"
[parameters]
"fuzzy.gamma_v" = [400.0, 800.0, 1200.0, 1600.0, 2000.0, 2400.0]
""",
    )
    out = tmp_path / "out"
    results = out / "results.csv"
    sweep = subprocess.Popen(
        [sys.executable, "-m", "fuzzyslip", "sweep", str(design), "--out", str(out), "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not results.exists() or len(results.read_text().splitlines()) < 3):
        time.sleep(0.1)
    os.killpg(sweep.pid, signal.SIGKILL)
    sweep.wait()
    finished = {row["run"] for row in rows_of(results)}
    assert 2 <= len(finished) < 6, finished
    refused = run_cli("sweep", design, "--out", out)
    assert refused.returncode == 2 and "--resume" in refused.stderr
    proc = run_cli("sweep", design, "--out", out, "--resume", "--workers", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"{6 - len(finished)} runs now, 6 of 6" in proc.stdout
    rows = rows_of(results)
    assert [row["run"] for row in rows] == [str(i) for i in range(6)]
    assert all(row["status"] == "ok" for row in rows)


def test_the_python_api_takes_a_dict_and_gives_the_rows(tmp_path):
    design = design_from_dict(
        {
            "sweep": {
                "scenario": "paper_case1.toml",
                "stop_time": 0.2,
                "runner": "in-process",
                "mode": "random",
                "samples": 3,
                "seed": 7,
            },
            "parameters": {
                "fuzzy.gamma_v": {"low": 100.0, "high": 3000.0, "scale": "log"},
                "plant": ["RobotPlant", "IdealPlant"],
            },
        },
        SCENARIOS / "study.toml",
    )
    points = design.points()
    assert points == design.points() and len(points) == 3  # the seed fixes the draws
    assert all(100.0 <= p["fuzzy.gamma_v"] <= 3000.0 and p["plant"] in ("RobotPlant", "IdealPlant") for p in points)
    rows = run_sweep(design, tmp_path / "api", workers=1)
    assert sorted(row["run"] for row in rows) == [0, 1, 2] and all(row["status"] == "ok" for row in rows)
    assert columns(design)[:3] == ["run", "fuzzy.gamma_v", "plant"]


def test_the_shipped_robustness_design_is_valid():
    design = load_design(REPO / "scenarios" / "robustness.toml")
    points = design.points()
    assert design.mode == "zip" and design.runner == "in-process" and len(points) == 12
    assert {p["events[0].value"] for p in points} == {0.03, 0.09}


@pytest.mark.parametrize(
    "text, message",
    [
        ("[sweep]\nscenario = '{scenario}'\nmode = 'grd'\n[parameters]\n'plant.x0' = [1]", "did you mean 'grid'"),
        (
            "[sweep]\nscenario = '{scenario}'\nrunr = 'fmi'\n[parameters]\n'plant.x0' = [1]",
            "unknown key 'runr' in [sweep] (did you mean 'runner'?)",
        ),
        (
            "[sweep]\nscenario = '{scenario}'\nmode = 'zip'\n[parameters]\n'a.b' = [1, 2]\n'c.d' = [1]",
            "zip mode needs lists of one length (a.b: 2, c.d: 1)",
        ),
        (
            "[sweep]\nscenario = '{scenario}'\n[parameters]\n'a.b' = {{ low = 1.0, high = 2.0 }}",
            "a range {low, high} applies to random mode",
        ),
        (
            "[sweep]\nscenario = '{scenario}'\nmode = 'random'\n[parameters]\n'a.b' = [1.0]",
            "[sweep].samples (>= 1) is needed in random mode",
        ),
        ("[sweep]\nscenario = 'missing.toml'\n[parameters]\n'a.b' = [1.0]", "scenario file not found"),
        ("[sweep]\nscenario = '{scenario}'\n[parameters]\ngain = [1.0]", "a parameter is 'instance.variable'"),
        ("[sweep]\nscenario = '{scenario}'\n[parameters]", "has no [parameters]"),
    ],
)
def test_bad_designs_are_one_line_errors(tmp_path, text, message):
    assert_one_line_error(
        run_cli("sweep", write_design(tmp_path, text), "--out", tmp_path / "out"), message, "design.toml"
    )


def test_workers_and_dask_exclude_each_other(tmp_path):
    proc = run_cli("sweep", write_design(tmp_path, GRID), "--workers", "2", "--dask", "local:2")
    assert proc.returncode == 2 and "--workers and --dask exclude each other" in proc.stderr


def test_a_dask_sweep_sends_the_fmu_files_it_runs_to_the_workers(tmp_path, fmu_dir):
    """An FMU file the design names reaches every Dask worker by content (no shared file
    system needed), the local pool reads it in place; the results are the same."""
    import hashlib
    import shutil
    import tempfile

    from fuzzyslip.cosim.log_reader import read_log

    foreign = tmp_path / "theirs" / "TheirPlant.fmu"
    foreign.parent.mkdir()
    shutil.copy(fmu_dir / "NativePlant.fmu", foreign)
    design = design_from_dict(
        {
            "sweep": {"scenario": "paper_case1.toml", "stop_time": 0.2},
            "parameters": {"plant": [str(foreign)], "plant.peak_adhesion": [0.5, 0.8]},
        },
        SCENARIOS / "study.toml",
    )
    digest = hashlib.sha256(foreign.read_bytes()).hexdigest()
    staged = os.path.join(tempfile.gettempdir(), "fuzzyslip_staged", digest, "TheirPlant.fmu")
    ran = {}
    for label, options in (("pool", {"workers": 1}), ("dask", {"dask": "local:2"})):
        rows = sorted(
            run_sweep(design, tmp_path / label, keep_logs=True, fmu_dir=fmu_dir, **options), key=lambda row: row["run"]
        )
        assert [row["status"] for row in rows] == ["ok", "ok"], rows
        paths = {json.loads(read_log(row["log"]).metadata["fuzzyslip.fmus"]["plant"])["path"] for row in rows}
        ran[label] = ([{k: v for k, v in row.items() if k not in ("wall_s", "log")} for row in rows], paths)
    assert ran["pool"][1] == {str(foreign)}
    assert ran["dask"][1] == {staged}
    assert ran["pool"][0] == ran["dask"][0]


def test_a_sweep_after_our_fmus_ran_in_this_process_imports_the_installed_package(tmp_path, fmu_dir):
    """pythonfmu puts an FMU's resources folder first on sys.path; our slaves take it out
    again, so neither this process nor the workers it spawns import the FMU's partial copy of
    fuzzyslip_models (found when a sweep's worker tried to rebuild an FMU from one)."""
    import importlib.machinery

    import fuzzyslip_models
    from fuzzyslip.cosim.fmu import FmuInstance

    instance = FmuInstance("plant", fmu_dir / "RobotPlant.fmu", tmp_path / "kept")  # its folder stays
    instance.instantiate()
    instance.close()
    resources = str(tmp_path / "kept" / "plant" / "resources")
    assert (tmp_path / "kept" / "plant" / "resources" / "fuzzyslip_models").is_dir()
    assert resources not in sys.path
    found = importlib.machinery.PathFinder.find_spec("fuzzyslip_models", sys.path)
    assert found is None or found.origin == fuzzyslip_models.__file__
    design = design_from_dict(
        {"sweep": {"scenario": "paper_case1.toml", "stop_time": 0.1}, "parameters": {"plant.peak_adhesion": [0.5]}},
        SCENARIOS / "study.toml",
    )
    rows = run_sweep(design, tmp_path / "after", workers=1, fmu_dir=fmu_dir)
    assert [row["status"] for row in rows] == ["ok"]


CRASHING = """
[sweep]
scenario = "{scenario}"
stop_time = 0.2
[parameters]
"crasher.level" = [0.0, 1.5, 0.0, 2.5, 0.0]
"""


@pytest.mark.parametrize("executor", [("--workers", "2"), ("--dask", "local:2")], ids=["pool", "dask"])
def test_a_point_that_crashes_its_worker_fails_alone(tmp_path, fmu_dir, executor):
    """One point segfaults inside an FMU, one is killed (SIGKILL): both are recorded as failed
    with the cause, the pool replaces the worker, every other point runs; exit 1."""
    from crasher import crashing_scenario

    design = write_design(tmp_path, CRASHING, scenario=crashing_scenario(tmp_path))
    # Dask retries a task whose worker died on other workers (allowed-failures, default 3)
    # before it gives up with KilledWorker: no retry here, the test is about what comes after.
    env = {"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"}
    proc = run_cli("sweep", design, "--out", tmp_path / "out", "--fmu-dir", fmu_dir, *executor, env=env)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    rows = rows_of(tmp_path / "out" / "results.csv")
    statuses = [row["status"] for row in rows]
    assert [status == "ok" for status in statuses] == [True, False, True, False, True], statuses
    assert all(row["rmse_e_x"] for row in rows if row["status"] == "ok")
    assert statuses[1].startswith("worker died") and statuses[3].startswith("worker died")
    if executor[0] == "--workers":  # the local pool knows how the process ended
        assert (statuses[1], statuses[3]) == ("worker died: signal 11 (SIGSEGV)", "worker died: signal 9 (SIGKILL)")
    assert "5 runs now, 5 of 5" in proc.stdout and "2 failed" in proc.stdout
