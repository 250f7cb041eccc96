"""The command line as a newcomer meets it: odd arguments, defaults that keep earlier work, one JSON shape, docs."""

import json
import re
from concurrent.futures import ThreadPoolExecutor

import pytest
from conftest import REPO, SCENARIOS, run_cli

from fuzzyslip.cli import docs as cli_docs


@pytest.fixture(scope="module")
def odd_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("odd")
    (folder / "empty.mcap").write_bytes(b"")
    (folder / "empty.toml").write_text("")
    (folder / "empty.fmu").write_bytes(b"")
    (folder / "empty.py").write_text("")
    (folder / "binary.toml").write_bytes(bytes(range(256)) * 4)
    (folder / "binary.mcap").write_bytes(bytes(range(256)) * 4)
    (folder / "text.fmu").write_text("not a zip archive\n")
    (folder / "a_file").write_text("a file, used as if it were a folder\n")
    (folder / "sub").mkdir()
    return folder


def odd_cases(f, fmu_dir):
    """(arguments) that must each end in one ``error:`` line and exit 2."""
    scenario = SCENARIOS / "paper_case1.toml"
    fmu = fmu_dir / "RobotPlant.fmu"
    unwritable = f / "a_file" / "x"
    cases = []
    for bad in (f / "sub", f / "empty.toml", f / "binary.toml", fmu, f / "missing.toml"):
        cases.append(("run", bad))
    cases += [
        ("run", scenario, "--log", f / "sub"),
        ("run", scenario, "--log", unwritable / "x.mcap", "--fmu-dir", fmu_dir, "--stop-time", "0.01"),
        ("run", scenario, "--plant", f / "missing.fmu"),
        ("run", scenario, "--plant", f / "sub.fmu"),
        ("run", scenario, "--plant", "NoSuchPlant"),
        ("run", scenario, "--set", "fuzzy"),
        ("run", scenario, "--stop-time", "soon"),
        ("run", scenario, "--no-such-option"),
        ("run", scenario, "--fmu-dir", fmu_dir, "--stop-time", "0.01", "--set", "fuzzy.nosuch=1"),
    ]
    for command in ("metrics", "export-csv"):
        for bad in (f / "sub", f / "empty.mcap", f / "binary.mcap", scenario, fmu, f / "missing.mcap"):
            cases.append((command, bad))
    cases += [
        ("report", f / "empty.mcap", "--out", f / "r"),
        ("report", scenario, "--out", f / "r"),
        ("report", f / "sub", "--out", f / "r"),
        ("report", f / "missing.mcap"),
    ]
    for command in ("check-plant", "info"):
        for bad in (f / "sub", f / "empty.fmu", f / "text.fmu", scenario, f / "missing.fmu"):
            cases.append((command, bad))
    cases += [
        ("export-ssp", f / "missing.toml", f / "x.ssp"),
        ("export-ssp", scenario, f / "sub"),
        ("export-ssp", scenario, unwritable / "x.ssp", "--fmu-dir", fmu_dir),
        ("build-fmu", f / "sub"),
        ("build-fmu", f / "missing.py"),
        ("build-fmu", f / "empty.py"),
        ("build-fmu", scenario),
        ("host-env", f / "missing.fmu"),
        ("host-env", f / "sub"),
        ("foxglove-layout", f / "missing.toml"),
        ("foxglove-layout", scenario, "--out", f / "sub"),
        ("foxglove-layout", scenario, "--out", unwritable / "layout.json"),
        ("compare-plants", f / "missing.toml", "RobotPlant"),
        ("compare-plants", scenario, f / "missing.fmu"),
        ("reproduce", "--scenarios", f / "sub", "--fmu-dir", fmu_dir, "--out", f / "repro"),
        ("reproduce", "--fmu-dir", fmu_dir, "--out", unwritable),
        ("reproduce", "--fmu-dir", fmu_dir, "--out", f / "a_file"),
        ("robustness", "--box", "--scenarios", f / "sub"),
        ("robustness", "--scenarios", f / "sub"),
        ("sweep", f / "sub"),
        ("sweep", f / "missing.toml"),
        ("sweep", f / "binary.toml"),
        ("sweep", f / "empty.toml"),
        ("sweep", scenario),
        ("robustness", "--dask", "nowhere"),
        ("bench", "--scenario", f / "missing.toml"),
        ("build", "NoSuchModel"),
        ("nosuchcommand",),
        (),
    ]
    return cases


def test_every_command_answers_odd_arguments_with_one_error_line(odd_files, fmu_dir):
    cases = odd_cases(odd_files, fmu_dir)
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda args: run_cli(*args, cwd=odd_files, timeout=300), cases))
    wrong = []
    for args, proc in zip(cases, results):
        lines = proc.stderr.splitlines()
        if proc.returncode != 2 or len(lines) != 1 or not lines[0].startswith("error: ") or "Traceback" in proc.stderr:
            wrong.append(f"{' '.join(map(str, args))}: exit {proc.returncode}, stderr {proc.stderr!r}")
    assert not wrong, "\n".join(wrong)


def test_internal_errors_are_one_line_with_exit_1_and_debug_shows_the_traceback(monkeypatch, capsys):
    """Fault injection: a bug inside a command (a mock raising where real code would not)."""
    from fuzzyslip import cli
    from fuzzyslip.cli import fmus

    def broken(args):
        raise ZeroDivisionError("injected")

    monkeypatch.setattr(fmus, "cmd_info", broken)
    assert cli.main(["info", "x.fmu"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: internal error ZeroDivisionError: injected (at ")
    assert "rerun as fuzzyslip --debug info ... for the traceback" in err
    with pytest.raises(ZeroDivisionError):  # the hint's form works
        cli.main(["--debug", "info", "x.fmu"])


def test_version():
    from importlib.metadata import version

    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout == f"fuzzyslip {version('fuzzyslip')}\n"


def test_a_second_default_run_keeps_the_first_log(tmp_path, fmu_dir):
    first = run_cli("run", "paper_case1", "--stop-time", "0.05", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    log = tmp_path / "out" / "paper_case1.mcap"
    before = log.read_bytes()
    second = run_cli("run", "paper_case1", "--stop-time", "0.02", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert log.read_bytes() == before
    assert (
        "note: out/paper_case1.mcap holds an earlier run; this run logs to out/paper_case1-2.mcap "
        "(--overwrite replaces out/paper_case1.mcap)"
    ) in second.stdout
    assert "log: out/paper_case1-2.mcap" in second.stdout
    third = run_cli("run", "paper_case1", "--stop-time", "0.02", "--fmu-dir", fmu_dir, "--overwrite", cwd=tmp_path)
    assert third.returncode == 0 and log.read_bytes() != before
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["paper_case1-2.mcap", "paper_case1.mcap"]


def test_run_metrics_and_ssp_runs_print_the_same_json_keys(tmp_path, fmu_dir):
    from fuzzyslip.paper.summary import KEYS

    ran = run_cli(
        "run",
        "paper_case2",
        "--stop-time",
        "0.2",
        "--set",
        "fuzzy.gamma_v=300",
        "--json",
        "--log",
        tmp_path / "a.mcap",
        "--fmu-dir",
        fmu_dir,
    )
    assert ran.returncode == 0, ran.stderr
    measured = run_cli("metrics", tmp_path / "a.mcap", "--json")
    ssp = tmp_path / "case2.ssp"
    assert run_cli("export-ssp", "paper_case2", ssp, "--fmu-dir", fmu_dir).returncode == 0
    from_ssp = run_cli("run", ssp, "--stop-time", "0.2", "--json", "--log", tmp_path / "b.mcap", "--fmu-dir", fmu_dir)
    assert from_ssp.returncode == 0, from_ssp.stderr
    inprocess = run_cli("run", "paper_case2", "--stop-time", "0.2", "--in-process", "--json")
    shapes = [json.loads(p.stdout) for p in (ran, measured, from_ssp, inprocess)]
    assert all(tuple(s) == KEYS for s in shapes)
    run_info, log_info, ssp_info, oracle = shapes
    assert run_info == log_info
    assert run_info["overrides"] == {"fuzzy.gamma_v": 300, "stop_time": 0.2}
    assert run_info["plant"] == {"instance": "plant", "model": "RobotPlant", "swapped": False}
    assert ssp_info["mode"] == "fmi-ssp" and oracle["mode"] == "in-process" and oracle["log"] is None
    assert {k: oracle[k] for k in ("rmse", "max", "samples")} == {k: run_info[k] for k in ("rmse", "max", "samples")}


def test_docs_cli_is_the_parser_s_own_reference():
    assert (REPO / "docs" / "cli.md").read_text() == cli_docs.render(), (
        "rerun `python -m fuzzyslip.cli.docs > docs/cli.md`"
    )


LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def test_every_markdown_link_in_the_repository_resolves():
    broken = []
    for page in REPO.rglob("*.md"):
        if any(
            part in (".venv", "out", "build", ".pytest_cache") or part.startswith(".")
            for part in page.relative_to(REPO).parts
        ):
            continue
        for target in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+://|mailto:|#", target):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            if not path.exists():
                broken.append(f"{page.relative_to(REPO)}: {target}")
    assert not broken, "\n".join(broken)


def test_a_system_without_plant_and_trajectory_runs_and_says_so(tmp_path):
    from test_orchestrator import build_third_party

    build_third_party(tmp_path, "Clock", "unused_in", "signal", 2.0, "self.gain * (t + h)")
    (tmp_path / "clock.toml").write_text(
        'name = "clock"\n[run]\nstop_time = 0.5\nstep = 0.01\n[instances.clock]\nfmu = "Clock.fmu"\n'
    )
    proc = run_cli("run", tmp_path / "clock.toml", "--log", tmp_path / "clock.mcap")
    assert proc.returncode == 0, proc.stderr
    assert "no quality indices: no instances with role 'plant' and 'trajectory'" in proc.stdout
    assert "log: " in proc.stdout and "50 steps" in proc.stdout
    as_json = json.loads(run_cli("run", tmp_path / "clock.toml", "--log", tmp_path / "clock.mcap", "--json").stdout)
    assert as_json["rmse"] is None and as_json["plant"] is None and as_json["log"] == str(tmp_path / "clock.mcap")
