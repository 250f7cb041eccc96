"""The reproduction report from real MCAP logs of short FMI runs."""
import pytest

from fuzzyslip import load_scenario
from fuzzyslip.execution import run_fmi
from fuzzyslip.report import claim_checks, load_run

from conftest import SCENARIOS, run_cli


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
    expected = {f"{kind}_{label}.png" for label in ("case1", "case2")
                for kind in ("fig7_desired", "fig8_torques", "fig6_memberships", "gamma", "contact")}
    expected |= {"fig9_errors_case1.png", "fig10_errors_case2.png"}
    written = {p.name for p in out.glob("*.png")}
    assert expected <= written
    for name in expected:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    text = (out / "report.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert rows[0].startswith("| run | RMSE e_x")
    table = {r.split("|")[1].strip(): [float(c) for c in r.split("|")[2:8]] for r in rows[1:]}
    assert set(table) == {"paper case 1", "case1", "paper case 2", "case2"}
    assert table["paper case 1"][0] == 0.0101
    assert all(v > 0 for v in table["case1"])
    for name in expected:
        assert f"({name})" in text


def test_claims_are_not_invented_for_short_runs(short_logs):
    assert claim_checks(load_run(short_logs[0])) == []


def test_report_rejects_a_missing_log(tmp_path):
    proc = run_cli("report", tmp_path / "nope.mcap", "--out", tmp_path)
    assert proc.returncode == 2 and "log file not found" in proc.stderr
