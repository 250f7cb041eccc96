"""The in-process closed loop through the real CLI (subprocess) and the Python API."""

import json

import numpy as np
import pytest
from conftest import SCENARIOS, run_cli

from fuzzyslip.paper.indices import PAPER_TABLES, quality_indices
from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.scenarios import load_scenario, with_plant


@pytest.fixture(scope="module")
def paper_results():
    results = {}
    for case in (1, 2):
        proc = run_cli("run", SCENARIOS / f"paper_case{case}.toml", "--in-process", "--json")
        assert proc.returncode == 0, proc.stderr
        results[case] = json.loads(proc.stdout)
    return results


def test_json_shape(paper_results):
    for result in paper_results.values():
        assert set(result["rmse"]) == set(result["max"]) == {"e_x", "e_y", "e_phi"}
        assert result["samples"] == 23000


def test_case1_beats_case2(paper_results):
    one, two = paper_results[1], paper_results[2]
    for kind in ("rmse", "max"):
        for name in ("e_x", "e_y", "e_phi"):
            assert one[kind][name] < two[kind][name], (kind, name)


def test_errors_are_of_the_papers_order(paper_results):
    """Every index within a factor 6 of the paper's table (docs/reproduction.md: ours are 1.8 to
    5.7 times the paper's, case 2's RMS heading error the farthest; the paper's robot and friction
    are not known to the last parameter)."""
    for case, result in paper_results.items():
        for kind in ("rmse", "max"):
            for name, paper in PAPER_TABLES[case][kind].items():
                assert paper / 6.0 <= result[kind][name] <= 6.0 * paper, (case, kind, name, result[kind][name])


def test_the_paper_row_is_printed_only_beside_a_comparable_run():
    proc = run_cli("run", SCENARIOS / "paper_case1.toml", "--in-process", "--stop-time", "1.0")
    assert proc.returncode == 0, proc.stderr
    assert "paper case 1" not in proc.stdout and "1000 samples" in proc.stdout
    assert "(the paper's row is not shown: it covers t = 0..1 s, the paper's run 0..23 s)" in proc.stdout
    from fuzzyslip.paper.indices import format_table
    from fuzzyslip.paper.summary import paper_row_reason, summary_of_run

    scenario = load_scenario(SCENARIOS / "paper_case1.toml")
    indices = {"rmse": PAPER_TABLES[1]["rmse"], "max": PAPER_TABLES[1]["max"], "samples": 23000}
    assert paper_row_reason(summary_of_run(scenario, "fmi", None, indices)) is None
    assert f"{PAPER_TABLES[1]['rmse']['e_y']:.6g}" in format_table(indices, 1)
    changed = scenario.with_overrides(start_values=[("fuzzy", "gamma_v", 300.0)])
    assert paper_row_reason(summary_of_run(changed, "fmi", None, indices)) == "it overrides fuzzy.gamma_v"
    swapped = with_plant(scenario, "IdealPlant")
    assert paper_row_reason(summary_of_run(swapped, "fmi", None, indices)) == "its plant is swapped (IdealPlant)"


def test_errors_bounded_through_the_disturbance():
    scenario = load_scenario(SCENARIOS / "paper_case1.toml").with_overrides(stop_time=16.0)
    result = run_in_process(scenario)
    t = result.times
    e = np.hypot(
        result.signals["trajectory.x_d"] - result.signals["plant.x"],
        result.signals["trajectory.y_d"] - result.signals["plant.y"],
    )
    before = e[(t > 10) & (t <= 12)].max()
    after = e[(t > 12) & (t <= 16)].max()
    assert after < 2.0 * before + 0.01
    f_r = result.signals["plant.rolling_resistance_active"]
    assert f_r[t <= 12.0].max() == pytest.approx(0.03) and f_r[t > 12.0 + 1e-9].min() == pytest.approx(0.06)


def test_indices_match_a_direct_computation():
    scenario = load_scenario(SCENARIOS / "paper_case2.toml").with_overrides(stop_time=3.0)
    result = run_in_process(scenario)
    s = result.signals
    direct = quality_indices(
        (s["trajectory.x_d"] - s["plant.x"])[1:],
        (s["trajectory.y_d"] - s["plant.y"])[1:],
        (s["trajectory.phi_d"] - s["plant.phi"])[1:],
    )
    assert result.indices == direct
    assert result.indices["samples"] == 3000


def test_jacobi_runs_and_differs_from_gauss_seidel(tmp_path):
    text = (SCENARIOS / "paper_case1.toml").read_text().replace('algorithm = "gauss-seidel"', 'algorithm = "jacobi"')
    path = tmp_path / "jacobi.toml"
    path.write_text(text)
    jacobi = run_in_process(load_scenario(path).with_overrides(stop_time=2.0))
    gs = run_in_process(load_scenario(SCENARIOS / "paper_case1.toml").with_overrides(stop_time=2.0))
    assert jacobi.indices["max"]["e_x"] < 0.05
    # Jacobi hands every component the outputs of the point before: the same tracking to a few
    # per cent (the plant sees each torque a step later), not the same numbers
    for kind in ("rmse", "max"):
        for name in ("e_x", "e_y", "e_phi"):
            ratio = jacobi.indices[kind][name] / gs.indices[kind][name]
            assert 0.5 < ratio < 2.0 and ratio != 1.0, (kind, name, ratio)


def test_set_override_changes_the_run():
    base = run_cli("run", SCENARIOS / "paper_case2.toml", "--in-process", "--json", "--stop-time", "2")
    stiffer = run_cli(
        "run", SCENARIOS / "paper_case2.toml", "--in-process", "--json", "--stop-time", "2", "--set", "fuzzy.k_p_v=60"
    )
    assert base.returncode == stiffer.returncode == 0
    base, stiffer = json.loads(base.stdout), json.loads(stiffer.stdout)
    # the override is the scenario's, recorded as such, and it moves every index
    assert stiffer["overrides"] == {"fuzzy.k_p_v": 60, "stop_time": 2.0}
    assert all(base["rmse"][name] != stiffer["rmse"][name] for name in ("e_x", "e_y", "e_phi"))
