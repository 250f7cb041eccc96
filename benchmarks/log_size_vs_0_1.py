"""The paper run's log: today's protobuf channels against version 0.1's JSON channels.

Runs the paper scenario once with full logging, then writes the very same messages again
with 0.1's JSON logger (read from git, commit 6cb857f, the last one before binary
channels) and compares the two files' sizes and the time each writer spends encoding and
writing them (both timed in this process, one after the other), and what the signals'
doubles take compressed column by column, a bound for any lossless encoding that Foxglove
decodes without help:

    .venv/bin/python benchmarks/log_size_vs_0_1.py [SCENARIO]
"""
import importlib
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import zstandard
from fuzzyslip import load_scenario
from fuzzyslip.build import DEFAULT_FMU_DIR, build_fmus
from fuzzyslip.fmi_run import run_fmi
from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.mcap_log import LogLayout, McapLogger, TimeBase
from fuzzyslip.cosim.signal_codec import Signal

REPO = Path(__file__).resolve().parents[1]
BASELINE = "6cb857f"


def baseline_logger_module(folder: Path):
    """0.1's mcap_log.py as a module of a throwaway package (it imports ``.errors``)."""
    package = folder / "fuzzyslip_0_1"
    package.mkdir()
    for name in ("mcap_log.py", "errors.py"):
        source = subprocess.run(["git", "-C", str(REPO), "show", f"{BASELINE}:orchestrator/{name}"],
                                capture_output=True, text=True, check=True).stdout
        (package / name).write_text(source)
    (package / "__init__.py").write_text("")
    spec = importlib.util.spec_from_file_location("fuzzyslip_0_1", package / "__init__.py",
                                                  submodule_search_locations=[str(package)])
    sys.modules["fuzzyslip_0_1"] = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sys.modules["fuzzyslip_0_1"])
    return importlib.import_module("fuzzyslip_0_1.mcap_log")


def replay(logger, data, names) -> float:
    """Feed every logged step to ``logger`` as the master would; the seconds it took."""
    times = data.times[next(iter(names))]
    columns = {name: [data.signals[f"{name}.{v}"] for v in variables] for name, variables in names.items()}
    rows = {name: list(zip(*cols)) for name, cols in columns.items()}
    start = time.perf_counter()
    for k, t in enumerate(times):
        for name in names:
            logger.observe(float(t), name, rows[name][k])
    logger.close("completed", "", len(times) - 1)
    return time.perf_counter() - start


def main() -> int:
    scenario = load_scenario(sys.argv[1] if len(sys.argv) > 1 else REPO / "scenarios" / "paper_case1.toml")
    build_fmus(DEFAULT_FMU_DIR)
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_logsize_") as tmp:
        tmp = Path(tmp)
        run = run_fmi(scenario, tmp / "run.mcap", DEFAULT_FMU_DIR, read_back=False)
        data = read_log(run.log_path)
        names = {}
        for key in data.signals:
            instance, variable = key.split(".", 1)
            names.setdefault(instance, []).append(variable)
        roles = {role: scenario.role(role) for role in ("plant", "trajectory")}
        old = baseline_logger_module(tmp)
        old_logger = old.McapLogger(tmp / "json.mcap", names, roles, scenario, {})
        old_seconds = replay(old_logger, data, names)
        signals = {name: [Signal(v, data.units[f"{name}.{v}"], data.descriptions[f"{name}.{v}"]) for v in variables]
                   for name, variables in names.items()}
        new_logger = McapLogger(tmp / "protobuf.mcap", LogLayout(signals, roles, scenario.step), roles, scenario, {},
                                TimeBase("wall", scenario.start_time))
        new_seconds = replay(new_logger, data, names)
        old_size, new_size = (tmp / "json.mcap").stat().st_size, (tmp / "protobuf.mcap").stat().st_size
        steps = len(data.times[next(iter(names))])
        # the doubles alone, one column at a time, zstd at its strongest level: what a generic
        # compressor gets from these signals at best, whatever the message layout around them
        compressor = zstandard.ZstdCompressor(level=19)
        columns = [data.times[name] for name in names] + list(data.signals.values())
        column_bound = sum(len(compressor.compress(c.astype("<f8").tobytes())) for c in columns)
    print(f"{scenario.name}: {steps} logged steps, {sum(len(v) for v in names.values())} signals")
    print(f"0.1 JSON channels:      {old_size / 1e6:6.2f} MB, written in {old_seconds:5.2f} s")
    print(f"protobuf channels now:  {new_size / 1e6:6.2f} MB, written in {new_seconds:5.2f} s")
    print(f"float64 columns alone, zstd -19 each: {column_bound / 1e6:6.2f} MB ({column_bound / old_size:.2f} of 0.1's)")
    print(f"size now / 0.1: {new_size / old_size:.2f}; writing time now / 0.1: {new_seconds / old_seconds:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
