"""The reproduction report from real MCAP logs of short FMI runs."""

import pytest
from conftest import SCENARIOS, run_cli

from fuzzyslip.paper.report import claim_checks, load_run
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario


@pytest.fixture(scope="module")
def short_logs(tmp_path_factory, fmu_dir):
    out = tmp_path_factory.mktemp("logs")
    logs = []
    for case in (1, 2):
        scenario = load_scenario(SCENARIOS / f"paper_case{case}.toml").with_overrides(stop_time=1.5)
        logs.append(run_fmi(scenario, out / f"case{case}.mcap", fmu_dir).log_path)
    return logs


def test_report_writes_every_figure_and_the_tables(short_logs, tmp_path):
    proc = run_cli("report", *short_logs, "--out", tmp_path / "report")
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "report"
    expected = {
        f"{kind}_{label}.png"
        for label in ("case1", "case2")
        for kind in ("fig7_desired", "fig8_torques", "fig6_memberships", "contact")
    }
    expected |= {"fig9_errors_case1.png", "fig10_errors_case2.png", "gamma_case1.png"}
    written = {p.name for p in out.glob("*.png")}
    assert expected <= written
    assert "gamma_case2.png" not in written  # case 2 does not adapt: no empty panel
    for name in expected:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    text = (out / "report.md").read_text()
    section = text.split("## Quality indices")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    assert rows[0].startswith("| run | RMSE e_x")
    table = {r.split("|")[1].strip(): [float(c) for c in r.split("|")[2:8]] for r in rows[1:]}
    # 1.5 s runs are not set beside the paper's 23 s tables
    assert set(table) == {"case1", "case2"}
    assert all(v > 0 for v in table["case1"])
    for name in expected:
        assert f"({name})" in text
    # case 1 and case 2 on shared axes, every figure with its caption, the title names the logs
    assert "cases_case1_vs_case2.png" in written
    assert "*case1, paper case 1, t = 0..1.5 s: tracking errors e_x, e_y, e_phi and the paths*" in text
    assert text.startswith("# Report on case1, case2\n")
    assert "- `case1` is better than `case2` on" in text


def test_report_on_a_swapped_plant_and_runs_of_other_lengths(short_logs, tmp_path, fmu_dir):
    """A plant that meets the contract but has none of the optional outputs, and a 2 s run
    beside 1.5 s runs: every figure that can be drawn is, and nothing is compared unfairly."""
    from test_plants import build_foreign

    foreign = build_foreign(tmp_path, "Foreign")
    swapped = run_cli(
        "run",
        SCENARIOS / "paper_case2.toml",
        "--plant",
        foreign,
        "--fmu-dir",
        fmu_dir,
        "--log",
        tmp_path / "foreign.mcap",
        "--stop-time",
        "2",
    )
    assert swapped.returncode == 0, swapped.stderr
    proc = run_cli("report", *short_logs, tmp_path / "foreign.mcap", "--out", tmp_path / "report")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    text = (tmp_path / "report" / "report.md").read_text()
    assert "(foreign.png)" not in text and "fig10_errors_foreign.png" in text
    assert "contact_foreign.png" not in text  # no slips or loads to draw
    assert ("- `case1` and `foreign` are not compared: they cover t = 0..1.5 s and 0..2 s") in text
    assert "`foreign` is better" not in text and "`case1` is better than `foreign`" not in text


def test_claims_are_not_invented_for_short_runs(short_logs):
    assert claim_checks(load_run(short_logs[0])) == []


def test_report_rejects_a_missing_log(tmp_path):
    proc = run_cli("report", tmp_path / "nope.mcap", "--out", tmp_path)
    assert proc.returncode == 2 and "log file not found" in proc.stderr


def test_a_fall_must_exceed_the_margin():
    from fuzzyslip.paper.report import _falls

    assert not _falls(0.0310, 0.0310) and not _falls(0.0310, 0.0305)
    assert _falls(0.0310, 0.0300)


def test_docs_reproduction_is_what_reproduce_writes(tmp_path, fmu_dir):
    """Rerun the reproduction and require docs/reproduction.md's generated part to match."""
    from conftest import REPO

    from fuzzyslip.paper.report import GENERATED_BEGIN, GENERATED_END, claim_checks, load_run

    document = REPO / "docs" / "reproduction.md"
    copy = tmp_path / "docs" / "reproduction.md"
    copy.parent.mkdir()
    copy.write_text(document.read_text())
    out = tmp_path / "out"
    # the figures are the other report tests' (drawing them for 13 runs takes a minute)
    proc = run_cli("reproduce", "--out", out, "--fmu-dir", fmu_dir, "--update-docs", copy, "--no-figures", timeout=1200)
    assert proc.returncode == 0, proc.stderr
    assert copy.read_text() == document.read_text(), "rerun `fuzzyslip reproduce --update-docs docs/reproduction.md`"
    generated = copy.read_text().split(GENERATED_BEGIN)[1].split(GENERATED_END)[0]
    # the prose around the generated part says these; they must stay true
    variants = {
        line.split(" / ")[0].strip("| "): [float(c) for c in line.split("|")[2:8]]
        for line in generated.splitlines()
        if line.startswith("| case1_") and " / case1 (" in line
    }
    against_paper = {
        line.split(" / ")[0].strip("| "): [float(c) for c in line.split("|")[2:8]]
        for line in generated.splitlines()
        if " / paper Table" in line
    }
    assert all(r < 1.0 for r in against_paper["case1_body_velocity"])
    assert all(r > 1.0 for r in against_paper["case1"])
    assert all(r < 0.9 for r in variants["case1_lateral_friction_0.5"])
    assert all(0.9 < r < 1.1 for r in variants["case1_learning_rate_3200"])
    assert "`case1` is better than `case2` on 6 of 6 indices" in generated
    # the controllers on other plants (docs/plants.md, "A physics-engine plant", says these)
    assert "`case1_mujoco` is better than `case2_mujoco` on 5 of 6 indices" in generated
    assert "`case1_ideal_plant` is better than `case2_ideal_plant` on 6 of 6 indices" in generated
    assert all(3.0 < r < 5.0 for r in variants["case1_mujoco"][:3])  # "about four times worse" (RMSE)
    assert all(r < 0.1 for r in variants["case1_ideal_plant"])  # "two orders of magnitude better"
    # the calibrated plant (docs/calibration.md): 10 of the 12 indices within 1.5x of the
    # tables (the 11 is not reached), case 1 still better than case 2 on all six
    calibrated = against_paper["case1_calibrated"] + against_paper["case2_calibrated"]
    assert sum(1 / 1.5 <= r <= 1.5 for r in calibrated) >= 10, calibrated
    assert "`case1_calibrated` is better than `case2_calibrated` on 6 of 6 indices" in generated
    case2 = dict((claim, verdict) for claim, verdict, _ in claim_checks(load_run(tmp_path / "out" / "case2.mcap")))
    assert case2["e_x falls on the arc as adaptation proceeds"] == "n/a"


def test_runs_on_other_reference_trajectories_are_not_compared(short_logs):
    import dataclasses

    from fuzzyslip.paper.report import case_comparison

    one, two = (load_run(p) for p in short_logs)
    assert case_comparison([one, two])[0].startswith("- `case1` is better than `case2` on")
    eight = dataclasses.replace(two, start_values={**two.start_values, "trajectory": {"shape": "figure_eight"}})
    assert case_comparison([one, eight]) == [
        "- `case1` and `case2` are not compared: they follow different reference trajectories "
        "(shape = paper and shape = figure_eight)"
    ]
