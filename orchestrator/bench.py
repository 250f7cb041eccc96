"""``fuzzyslip bench``: timings of the paper scenario, reported as ratios measured in one run.

The machine is shared and noisy, so absolute times matter less than ratios of runs made
back to back: each configuration is run ``repeats`` times and the median is used.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

from .cosim.errors import FuzzyslipError
from .models.build import build_fmus
from .models.fmu_dirs import DEFAULT_FMU_DIR
from .models.mujoco import MUJOCO_PLANT
from .models.native import TWIN_OF
from .models.native_host import build_host
from .models.trivial_fmus import trivial_chain, trivial_loop
from .paper.inprocess import run_in_process
from .paper.log_indices import indices_from_log
from .paper.run import fmu_paths, run_fmi
from .paper.scenarios import load_scenario, with_plant


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _interleaved_times(first, second, repeats: int) -> tuple[float, float]:
    """Medians of two runs timed alternately, so that a slower spell of a shared machine hits both."""
    times = ([], [])
    for _ in range(repeats):
        for fn, out in zip((first, second), times):
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return statistics.median(times[0]), statistics.median(times[1])


SWEEP_RUN_S = 4.0  # simulated time of each of the 16 runs (at most; less if the scenario is shorter)


def sweep_times(folder: Path, scenario) -> tuple[float, float]:
    """Wall time of the same sweep on one and on two local workers (pool start included):
    16 in-process runs of the scenario's first 4 s, each with its own learning rate."""
    from .studies.sweep import design_from_dict, run_sweep

    stop = min(scenario.start_time + SWEEP_RUN_S, scenario.stop_time)
    design = design_from_dict(
        {
            "sweep": {"scenario": str(scenario.source), "stop_time": stop, "runner": "in-process"},
            "parameters": {"fuzzy.gamma_v": [250.0 * (i + 1) for i in range(16)]},
        },
        folder / "bench_sweep.toml",
    )
    times = []
    for workers in (1, 2):
        start = time.perf_counter()
        run_sweep(design, folder / f"sweep_{workers}", workers=workers)
        times.append(time.perf_counter() - start)
    return times[0], times[1]


def integrator_cost(repeats: int = 5) -> dict:
    """Cost of one plant communication step (ROS2) and of the Radau reference on the same step."""
    from scipy.integrate import solve_ivp

    from fuzzyslip_models.components import RobotPlant

    plant = RobotPlant()
    plant.enter_initialization(0.0)
    plant._state[3], plant._state[6:8] = 0.3, 0.3 / 0.0965
    plant.tau_left, plant.tau_right = 4.7, -4.2
    n = 2000
    ros2 = min(timeit.repeat(lambda: plant.do_step(0.0, 1e-3), number=n, repeat=repeats)) / n
    model, X = plant._model, plant._state.copy()
    radau = (
        min(
            timeit.repeat(
                lambda: solve_ivp(
                    lambda t, y: model.derivatives(y, 4.7, -4.2), (0, 1e-3), X, method="Radau", rtol=1e-10, atol=1e-12
                ),
                number=50,
                repeat=repeats,
            )
        )
        / 50
    )
    return {"ros2_step_us": ros2 * 1e6, "radau_step_us": radau * 1e6}


def pose_error_against_radau(scenario) -> float:
    """Final position error [m] of the paper run: ROS2 plant vs the Radau reference plant."""
    from fuzzyslip_models.components import COMPONENTS
    from fuzzyslip_models.reference import RadauRobotPlant

    ours = run_in_process(scenario).signals
    reference = run_in_process(scenario, {**COMPONENTS, "RobotPlant": RadauRobotPlant}).signals
    return float(
        np.hypot(ours["plant.x"][-1] - reference["plant.x"][-1], ours["plant.y"][-1] - reference["plant.y"][-1])
    )


def libcosim_runner(ssp_folder: Path, stop_time: float, step: float):
    """A run of an extracted SSP archive on OSP's libcosim (C++, ``libcosimpy``), its fixed-step
    algorithm, no observer: a callable for the timers, or None without libcosimpy."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    except ImportError:
        return None
    log_output_level(CosimLogLevel.WARNING)

    def run():
        execution = CosimExecution.from_ssp_file(ssp_path=str(ssp_folder), step_size=round(step * 1e9))
        if not execution.simulate_until(target_time=round(stop_time * 1e9)):
            raise FuzzyslipError(f"bench: libcosim did not run {ssp_folder}")

    return run


def fmu_floor_runner(folder: Path, native, fmu_dir: Path):
    """The native case's FMUs alone in the minimal C host (no table written: the FMUs' calls,
    the connections, loading and instantiating): the floor under any master's cost."""
    import subprocess

    from .cosim.archives import safe_extract
    from .models.native_host import build_host
    from .models.wine import host_arguments

    paths = fmu_paths(native, fmu_dir)
    folders = {name: safe_extract(path, folder / "floor" / name) for name, path in paths.items()}
    command = [str(build_host(folder / "floor")), *host_arguments(native, folders, native.stop_time, Path("-"))]

    def run():
        proc = subprocess.run(command, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FuzzyslipError(f"bench: the C host failed on the native case: {proc.stderr.strip()}")

    return run


def plant_step_us(host: Path, fmu: Path, folder: Path, repeats: int) -> float:
    """One plant FMU alone in the minimal C host ``host``, 23 000 steps of 1 ms under a steady
    turning torque, no table: its own cost per communication step [us] (load and start included)."""
    from .cosim.archives import safe_extract

    command = [str(host), str(safe_extract(fmu, folder)), "23.0", "0.001", "-", "tau_left=1.2", "tau_right=1.0"]

    def run():
        proc = subprocess.run(command, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FuzzyslipError(f"bench: the C host failed on {fmu.name}: {proc.stderr.strip()}")

    return _median_time(run, repeats) / 23000 * 1e6


def algebraic_loop_times(folder: Path, repeats: int) -> dict:
    """The loop of two algebraic C FMUs over 23 000 steps (a = 0.5 b + sin 2t, b = a), solved at
    every point and with ``loops = "delay"``, with the default log and without one, alternately."""
    folder.mkdir(parents=True, exist_ok=True)
    solved, delayed = (load_scenario(trivial_loop(folder, loops=mode)) for mode in ("solve", "delay"))
    times = {}
    for logged, suffix in ((True, ""), (False, "_no_log")):
        solve_s, delay_s = _interleaved_times(
            lambda logged=logged: run_fmi(solved, folder / "solved.mcap", folder, logging=logged, read_back=False),
            lambda logged=logged: run_fmi(delayed, folder / "delayed.mcap", folder, logging=logged, read_back=False),
            repeats,
        )
        times[f"loop_solved{suffix}_s"], times[f"loop_delay{suffix}_s"] = solve_s, delay_s
        times[f"ratio_loop_solved_vs_delay{suffix}"] = solve_s / delay_s
    return times


def native_peer_case(folder: Path, scenario, fmu_dir: Path):
    """The peers' system: ``scenario`` on the native twins without its events (SSP 1.0 has none,
    and every master runs the same system), exported with ``export-ssp`` into ``folder``. Returns
    the native scenario, the archive and our scenario read back from the archive."""
    import dataclasses

    from .cosim.ssp import export_ssp, scenario_from_ssp
    from .models.catalogue import CATALOGUE

    native = dataclasses.replace(scenario.with_models(TWIN_OF), events=())
    archive = export_ssp(native, folder / "native.ssp", fmu_paths(native, fmu_dir))
    ours = dataclasses.replace(scenario_from_ssp(archive, folder / "ours", catalogue=CATALOGUE), events=())
    return native, archive, ours


def peer_times(folder: Path, scenario, fmu_dir: Path, repeats: int) -> dict:
    """Our master on the native paper case exported as SSP (:func:`native_peer_case`), timed
    alternately against the FMUs' own calls in the minimal C host and against OSP's libcosim:
    ours with full MCAP logging, ours without a log."""
    from .cosim.archives import safe_extract

    native, archive, ours = native_peer_case(folder, scenario, fmu_dir)

    def logged_run():
        return run_fmi(ours, folder / "peer.mcap", fmu_dir, read_back=False)

    floor, logged = _interleaved_times(fmu_floor_runner(folder, native, fmu_dir), logged_run, repeats)

    # the same run stepped by the Python loop instead of the compiled one (docs/performance.md)
    def python_loop_run():
        return run_fmi(ours, folder / "peer_python.mcap", fmu_dir, read_back=False, compiled=False)

    compiled, python_loop = _interleaved_times(logged_run, python_loop_run, repeats)
    compiled_off, python_loop_off = _interleaved_times(
        lambda: run_fmi(ours, folder / "peer_off.mcap", fmu_dir, logging=False),
        lambda: run_fmi(ours, folder / "peer_off.mcap", fmu_dir, logging=False, compiled=False),
        repeats,
    )
    result = {
        "fmu_floor_native_s": floor,
        "ratio_master_vs_fmu_floor": logged / floor,
        "python_loop_native_ssp_full_logging_s": python_loop,
        "ratio_python_loop_vs_compiled": python_loop / compiled,
        "python_loop_native_ssp_logging_off_s": python_loop_off,
        "ratio_python_loop_vs_compiled_no_log": python_loop_off / compiled_off,
    }
    peer = libcosim_runner(safe_extract(archive, folder / "native_ssp"), native.stop_time, native.step)
    if peer is None:
        return result
    libcosim, logged = _interleaved_times(peer, logged_run, repeats)
    _, unlogged = _interleaved_times(
        peer, lambda: run_fmi(ours, folder / "peer_off.mcap", fmu_dir, logging=False), repeats
    )
    lz4 = ours.with_logging(compression="lz4")
    _, logged_lz4 = _interleaved_times(
        peer, lambda: run_fmi(lz4, folder / "peer_lz4.mcap", fmu_dir, read_back=False), repeats
    )
    return {
        **result,
        "libcosim_native_s": libcosim,
        "fmi_native_ssp_full_logging_s": logged,
        "fmi_native_ssp_logging_off_s": unlogged,
        "ratio_libcosim_vs_master_native": libcosim / logged,
        "ratio_libcosim_vs_master_native_no_log": libcosim / unlogged,
        "fmi_native_ssp_full_logging_lz4_s": logged_lz4,
        "log_bytes_native_zstd": (folder / "peer.mcap").stat().st_size,
        "log_bytes_native_lz4": (folder / "peer_lz4.mcap").stat().st_size,
        "ratio_libcosim_vs_master_native_lz4": libcosim / logged_lz4,
    }


# ------------------------------------------------------------------ long runs (docs/performance.md, "Scale")
LONG_RUN_SCENARIO = "figure_eight_case1"  # the figure eight on the native twins: a path that keeps turning
FRAME_CODE = (
    "import sys, fuzzyslip\n"
    "frame = fuzzyslip.read_log(sys.argv[1]).to_pandas(columns=['plant.x', 'plant.y'])\n"
    "print(len(frame))\n"
)


def measured(command: list[str]) -> dict:
    """Run ``command``; its wall time [s], peak resident memory [MB] and output."""
    import tempfile

    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(command, stdout=out, stderr=err, text=True)
        _, status, usage = os.wait4(proc.pid, 0)  # this child's own resources, not all children's
        wall = time.perf_counter() - start
        proc.returncode = code = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    if code != 0:
        raise FuzzyslipError(f"scale: {' '.join(command[2:4])} ... failed (exit {code}): {stderr.strip()[-300:]}")
    return {"wall_s": wall, "peak_rss_mb": usage.ru_maxrss / 1024, "stdout": stdout, "stderr": stderr}


def _command(*args) -> list[str]:
    return [sys.executable, "-m", "fuzzyslip", *map(str, args)]


def measure_long_run(folder: Path, stop_time: float, fmu_dir: Path, csv: bool = True) -> dict:
    """The figure eight on the native twins for ``stop_time`` simulated seconds with the default
    full log, then ``metrics``, ``export-csv`` (unless ``csv`` is False) and the two-column
    DataFrame of its log: each one's wall time and peak memory, the log's size and the run's
    stepping time (its log's result record)."""
    from .cosim.log_reader import read_log_metadata

    folder.mkdir(parents=True, exist_ok=True)
    log = folder / f"long_{stop_time:g}.mcap"
    log.unlink(missing_ok=True)
    run = measured(
        _command(
            "run",
            LONG_RUN_SCENARIO,
            "--native",
            "--stop-time",
            stop_time,
            "--set",
            f"trajectory.brake_start={stop_time - 1:g}",
            "--log",
            log,
            "--fmu-dir",
            fmu_dir,
        )
    )
    stepping = float(read_log_metadata(log)["fuzzyslip.result"]["wall_time_s"])
    metrics = measured(_command("metrics", log, "--json"))
    samples = json.loads(metrics["stdout"])["samples"]
    frame = measured([sys.executable, "-c", FRAME_CODE, str(log)])
    point = {
        "simulated_s": stop_time,
        "steps": samples,
        "log_mb": log.stat().st_size / 1e6,
        "run_wall_s": run["wall_s"],
        "run_stepping_s": stepping,
        "run_peak_rss_mb": run["peak_rss_mb"],
        "metrics_wall_s": metrics["wall_s"],
        "metrics_peak_rss_mb": metrics["peak_rss_mb"],
        "frame_wall_s": frame["wall_s"],
        "frame_peak_rss_mb": frame["peak_rss_mb"],
        "read_back_mb_per_s": log.stat().st_size / 1e6 / metrics["wall_s"],
    }
    if csv:
        table = folder / f"long_{stop_time:g}.csv"
        exported = measured(_command("export-csv", log, "--out", table))
        point.update(
            csv_wall_s=exported["wall_s"], csv_peak_rss_mb=exported["peak_rss_mb"], csv_mb=table.stat().st_size / 1e6
        )
        table.unlink()
    log.unlink()
    return point


def run_benchmark(
    scenario_path: Path = Path("paper_case1"),
    repeats: int = 3,
    reference: bool = True,
    fmu_dir: Path = DEFAULT_FMU_DIR,
    report=print,
    long_run: float = 600.0,
) -> dict:
    scenario = load_scenario(scenario_path)
    build_fmus(fmu_dir)
    simulated = scenario.stop_time - scenario.start_time
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_bench_") as tmp:
        tmp = Path(tmp)
        report("timing the in-process loop ...")
        inprocess = _median_time(lambda: run_in_process(scenario), repeats)
        report("timing the FMI run without logging and with full MCAP logging, alternately ...")
        fmi_off, fmi_on = _interleaved_times(
            lambda: run_fmi(scenario, tmp / "off.mcap", fmu_dir, logging=False),
            lambda: run_fmi(scenario, tmp / "on.mcap", fmu_dir, read_back=False),
            repeats,
        )
        log_size = (tmp / "on.mcap").stat().st_size
        report("timing the quality indices read back from the log ...")
        read_back = _median_time(lambda: indices_from_log(tmp / "on.mcap"), repeats)
        report("timing the FMI run with the native C plant and full logging ...")
        native_on = _median_time(
            lambda: run_fmi(with_plant(scenario, "NativePlant"), tmp / "native.mcap", fmu_dir, read_back=False), repeats
        )
        report("timing the FMI run with all four native C twins and full logging ...")
        native = scenario.with_models(TWIN_OF)
        all_native = _median_time(lambda: run_fmi(native, tmp / "all_native.mcap", fmu_dir, read_back=False), repeats)
        report("timing the three native controller twins with MujocoPlant and full logging ...")
        on_mujoco = with_plant(native, MUJOCO_PLANT.name)
        mujoco_on = _median_time(lambda: run_fmi(on_mujoco, tmp / "mujoco.mcap", fmu_dir, read_back=False), repeats)
        report("timing NativePlant and MujocoPlant alone in the C host ...")
        host = build_host(tmp / "host")
        plant_steps = {
            model: plant_step_us(host, fmu_dir / f"{model}.fmu", tmp / "plants" / model, repeats)
            for model in ("NativePlant", MUJOCO_PLANT.name)
        }
        report("timing the same with the native plant as Model Exchange (CVODE) ...")
        native_me = native.with_interface(scenario.role("plant"), "me")
        plant_me = _median_time(lambda: run_fmi(native_me, tmp / "plant_me.mcap", fmu_dir, read_back=False), repeats)
        report("timing a chain of 4 trivial FMUs ...")
        chain = load_scenario(trivial_chain(tmp))
        chain_time = _median_time(lambda: run_fmi(chain, tmp / "chain.mcap", tmp, logging=False), repeats)
        per_fmu_step = chain_time / (chain.steps * len(chain.instances))
        report("timing an algebraic loop of two C FMUs, solved and broken by a delay, alternately ...")
        loop_times = algebraic_loop_times(tmp / "loop", repeats)
        report("timing fmpy's simulate_ssp on the same chain ...")
        from fmpy.ssp.simulation import simulate_ssp

        from .cosim.ssp import export_ssp

        chain_ssp = export_ssp(chain, tmp / "chain.ssp", fmu_paths(chain, tmp))
        ssp_time = _median_time(
            lambda: simulate_ssp(str(chain_ssp), stop_time=chain.stop_time, step_size=chain.step), repeats
        )
        ssp_per_fmu_step = ssp_time / (chain.steps * len(chain.instances))
        report("timing OSP's libcosim and our master on the native case exported as SSP, alternately ...")
        peers = peer_times(tmp, scenario, fmu_dir, repeats)
        report("timing a sweep of 16 short runs on 1 and on 2 workers ...")
        sweep_one, sweep_two = sweep_times(tmp, scenario)
        long = {}
        if long_run > 0:
            report(f"a long run: the figure eight on the native twins for {long_run:g} simulated s, then metrics ...")
            point = measure_long_run(tmp / "long", long_run, fmu_dir, csv=False)
            long = {
                "long_run_simulated_s": long_run,
                "long_run_peak_rss_mb": point["run_peak_rss_mb"],
                "long_run_stepping_s": point["run_stepping_s"],
                "metrics_peak_rss_mb": point["metrics_peak_rss_mb"],
                "metrics_s": point["metrics_wall_s"],
                "read_back_mb_per_s": point["read_back_mb_per_s"],
            }
        report("timing the plant integrator ...")
        cost = integrator_cost()
        pose_error = None
        if reference:
            report("integrating the paper run with the Radau reference (about 2 minutes) ...")
            pose_error = pose_error_against_radau(scenario)
    return {
        "scenario": scenario.name,
        "simulated_s": simulated,
        "repeats": repeats,
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
        "inprocess_s": inprocess,
        "fmi_logging_off_s": fmi_off,
        "fmi_full_logging_s": fmi_on,
        "log_bytes": log_size,
        "read_back_s": read_back,
        "fmi_native_plant_full_logging_s": native_on,
        "rtf_native_plant_full_logging": simulated / native_on,
        "fmi_native_full_logging_s": all_native,
        "rtf_native_full_logging": simulated / all_native,
        "fmi_mujoco_native_full_logging_s": mujoco_on,
        "rtf_mujoco_native_full_logging": simulated / mujoco_on,
        "native_plant_step_us": plant_steps["NativePlant"],
        "mujoco_plant_step_us": plant_steps[MUJOCO_PLANT.name],
        "plant_me_run_s": plant_me,
        "rtf_full_logging": simulated / fmi_on,
        "rtf_inprocess": simulated / inprocess,
        "ratio_fmi_vs_inprocess": fmi_off / inprocess,
        "ratio_logging_on_vs_off": fmi_on / fmi_off,
        "ratio_read_back_vs_run": read_back / fmi_on,
        "log_bytes_per_step": log_size / (scenario.steps + 1),
        "master_us_per_fmu_step": per_fmu_step * 1e6,
        "simulate_ssp_chain_s": ssp_time,
        "master_chain_s": chain_time,
        "simulate_ssp_us_per_fmu_step": ssp_per_fmu_step * 1e6,
        "ratio_simulate_ssp_vs_master": ssp_per_fmu_step / per_fmu_step,
        "sweep_16_runs_1_worker_s": sweep_one,
        "sweep_16_runs_2_workers_s": sweep_two,
        "sweep_speedup_2_workers": sweep_one / sweep_two,
        "plant_ros2_step_us": cost["ros2_step_us"],
        "plant_radau_step_us": cost["radau_step_us"],
        "plant_pose_error_m": pose_error,
        **peers,
        **loop_times,
        **long,
    }


def format_benchmark(result: dict) -> str:
    rows = [
        ("simulated time", f"{result['simulated_s']:g} s at 1 ms, median of {result['repeats']}"),
        ("in-process loop", f"{result['inprocess_s']:.2f} s (real-time factor {result['rtf_inprocess']:.1f})"),
        ("FMI, logging off", f"{result['fmi_logging_off_s']:.2f} s"),
        (
            "FMI, full MCAP logging",
            f"{result['fmi_full_logging_s']:.2f} s (real-time factor "
            f"{result['rtf_full_logging']:.1f}; log {result['log_bytes'] / 1e6:.1f} MB)",
        ),
        (
            "FMI, native C plant, full logging",
            f"{result['fmi_native_plant_full_logging_s']:.2f} s (real-time "
            f"factor {result['rtf_native_plant_full_logging']:.1f})",
        ),
        (
            "FMI, all four native twins, full logging",
            f"{result['fmi_native_full_logging_s']:.2f} s (real-time factor {result['rtf_native_full_logging']:.1f})",
        ),
        (
            "the three native controllers on MujocoPlant, full logging",
            f"{result['fmi_mujoco_native_full_logging_s']:.2f} s (real-time factor "
            f"{result['rtf_mujoco_native_full_logging']:.1f})",
        ),
        (
            "a plant's own step in the C host",
            f"MujocoPlant {result['mujoco_plant_step_us']:.1f} us, NativePlant {result['native_plant_step_us']:.1f} us",
        ),
        (
            "the same, the plant as Model Exchange",
            f"{result['plant_me_run_s']:.2f} s (CVODE over each step: "
            f"{result['plant_me_run_s'] / result['fmi_native_full_logging_s']:.1f}x the plant's own ROS2)",
        ),
        (
            "indices read back from the log",
            f"{result['read_back_s']:.2f} s ({100 * result['ratio_read_back_vs_run']:.1f} % of the logged run)",
        ),
        ("FMI / in-process", f"{result['ratio_fmi_vs_inprocess']:.2f}"),
        ("logging on / off", f"{result['ratio_logging_on_vs_off']:.2f}"),
        ("master overhead per FMU-step", f"{result['master_us_per_fmu_step']:.1f} us (a chain of 4 trivial C FMUs)"),
        (
            "fmpy simulate_ssp per FMU-step",
            f"{result['simulate_ssp_us_per_fmu_step']:.1f} us on the same chain: "
            f"{result['ratio_simulate_ssp_vs_master']:.2f}x our master's cost",
        ),
        (
            "ours / the FMUs' own calls, native SSP case",
            f"{result['ratio_master_vs_fmu_floor'] * result['fmu_floor_native_s']:.2f} s with full logging / "
            f"{result['fmu_floor_native_s']:.2f} s in the minimal C host = {result['ratio_master_vs_fmu_floor']:.2f}",
        ),
        (
            "Python loop / compiled loop, native SSP case",
            f"{result['ratio_python_loop_vs_compiled']:.2f} with full logging, "
            f"{result['ratio_python_loop_vs_compiled_no_log']:.2f} without a log",
        ),
        (
            "libcosim / ours, native SSP case",
            "not measured (no libcosimpy: pip install 'fuzzyslip[test]')"
            if "libcosim_native_s" not in result
            else f"{result['libcosim_native_s']:.2f} s / {result['fmi_native_ssp_full_logging_s']:.2f} s "
            f"with full logging = {result['ratio_libcosim_vs_master_native']:.2f} (> 1: we are faster); without a log "
            f"{result['fmi_native_ssp_logging_off_s']:.2f} s = {result['ratio_libcosim_vs_master_native_no_log']:.2f}; "
            f"with an lz4 log {result['fmi_native_ssp_full_logging_lz4_s']:.2f} s = "
            f"{result['ratio_libcosim_vs_master_native_lz4']:.2f}",
        ),
        (
            "algebraic loop of 2 C FMUs, solved / delayed",
            f"{result['loop_solved_s']:.2f} s / {result['loop_delay_s']:.2f} s = "
            f"{result['ratio_loop_solved_vs_delay']:.2f} with full logging, "
            f"{result['ratio_loop_solved_vs_delay_no_log']:.2f} without a log (23 000 steps)",
        ),
        (
            "sweep of 16 short runs, 2 workers vs 1",
            f"{result['sweep_speedup_2_workers']:.2f}x faster "
            f"({result['sweep_16_runs_1_worker_s']:.1f} s -> "
            f"{result['sweep_16_runs_2_workers_s']:.1f} s)",
        ),
        (
            "long run: peak memory, metrics",
            "not measured (--long-run 0)"
            if "long_run_peak_rss_mb" not in result
            else f"{result['long_run_simulated_s']:g} simulated s: run {result['long_run_peak_rss_mb']:.0f} MB, "
            f"metrics {result['metrics_peak_rss_mb']:.0f} MB in {result['metrics_s']:.1f} s "
            f"({result['read_back_mb_per_s']:.0f} MB of log per s)",
        ),
        (
            "plant step (ROS2) / Radau step",
            f"{result['plant_ros2_step_us']:.0f} us / {result['plant_radau_step_us']:.0f} us",
        ),
        (
            "plant pose error at the end vs Radau",
            "not measured (--no-reference)"
            if result["plant_pose_error_m"] is None
            else f"{result['plant_pose_error_m']:.2e} m",
        ),
    ]
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)


def main(argv=None) -> int:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-reference", action="store_true")
    args = parser.parse_args(argv)
    result = run_benchmark(
        repeats=args.repeats, reference=not args.no_reference, report=(lambda line: None) if args.json else print
    )
    print(json.dumps(result) if args.json else format_benchmark(result))
    return 0
