"""The benchmark script runs and reports every key (no timing is asserted)."""

import json

from conftest import SCENARIOS, run_cli


def test_bench_reports_every_key(tmp_path, fmu_dir):
    short = tmp_path / "short.toml"
    short.write_text(
        (SCENARIOS / "paper_case1.toml")
        .read_text()
        .replace("stop_time = 23.0", "stop_time = 1.0")
        .replace("time = 12.0", "time = 0.5")
    )
    proc = run_cli(
        "bench",
        "--scenario",
        short,
        "--repeats",
        "1",
        "--no-reference",
        "--long-run",
        "5",
        "--fmu-dir",
        fmu_dir,
        "--json",
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    for key in (
        "rtf_full_logging",
        "ratio_fmi_vs_inprocess",
        "ratio_logging_on_vs_off",
        "ratio_simulate_ssp_vs_master",
        "plant_pose_error_m",
        "master_us_per_fmu_step",
        "rtf_native_full_logging",
        "plant_ros2_step_us",
        "ratio_read_back_vs_run",
        "log_bytes_per_step",
        "sweep_speedup_2_workers",
        "ratio_libcosim_vs_master_native",
        "ratio_libcosim_vs_master_native_no_log",
        "ratio_libcosim_vs_master_native_lz4",
        "ratio_master_vs_fmu_floor",
        "ratio_python_loop_vs_compiled",
        "ratio_python_loop_vs_compiled_no_log",
        "plant_me_run_s",
        "long_run_peak_rss_mb",
        "metrics_peak_rss_mb",
        "read_back_mb_per_s",
        "ratio_loop_solved_vs_delay",
        "ratio_loop_solved_vs_delay_no_log",
    ):
        assert key in result
    assert result["plant_pose_error_m"] is None  # --no-reference
    assert all(
        result[k] > 0
        for k in (
            "rtf_full_logging",
            "ratio_fmi_vs_inprocess",
            "ratio_simulate_ssp_vs_master",
            "ratio_read_back_vs_run",
            "log_bytes_per_step",
            "sweep_speedup_2_workers",
            "ratio_libcosim_vs_master_native",
            "libcosim_native_s",
            "fmu_floor_native_s",
            "ratio_master_vs_fmu_floor",
            "ratio_python_loop_vs_compiled",
            "plant_me_run_s",
            "long_run_peak_rss_mb",
            "metrics_peak_rss_mb",
            "read_back_mb_per_s",
            "loop_solved_s",
            "ratio_loop_solved_vs_delay",
        )
    )
    assert proc.stderr.startswith("timing the in-process loop ...\n")  # progress, also with --json
