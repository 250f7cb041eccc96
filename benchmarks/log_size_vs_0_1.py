"""The paper run's log: today's protobuf channels against version 0.1's JSON channels.

Runs the paper scenario once with full logging, then writes the very same messages again
with 0.1's JSON logger (read from git, commit 6cb857f, the last one before binary
channels) and compares the two files' sizes and the time each writer spends encoding and
writing them (both timed in this process, one after the other), and what the signals'
doubles take compressed column by column, a bound for any lossless encoding that Foxglove
decodes without help. It also writes the messages with ``[logging] precision = "single"``
(float32 for every signal but the poses the indices use) and recompresses that file's
chunks at zstd level 18, to show what the SDK's default level leaves on the table and
what a stronger level would cost:

    .venv/bin/python benchmarks/log_size_vs_0_1.py [SCENARIO]
"""

import dataclasses
import importlib
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import zstandard
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from fuzzyslip.cosim.log_reader import read_log
from fuzzyslip.cosim.mcap_log import LogLayout, McapLogger, TimeBase
from fuzzyslip.cosim.signal_codec import Signal
from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.fmu_dirs import DEFAULT_FMU_DIR
from fuzzyslip.paper.run import METRIC_SIGNALS, run_fmi
from fuzzyslip.paper.scenarios import load_scenario

REPO = Path(__file__).resolve().parents[1]
BASELINE = "6cb857f"


def baseline_logger_module(folder: Path):
    """0.1's mcap_log.py as a module of a throwaway package (it imports ``.errors``)."""
    package = folder / "fuzzyslip_0_1"
    package.mkdir()
    for name in ("mcap_log.py", "errors.py"):
        source = subprocess.run(
            ["git", "-C", str(REPO), "show", f"{BASELINE}:orchestrator/{name}"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        (package / name).write_text(source)
    (package / "__init__.py").write_text("")
    spec = importlib.util.spec_from_file_location(
        "fuzzyslip_0_1", package / "__init__.py", submodule_search_locations=[str(package)]
    )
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


def recompressed(path: Path, level: int) -> tuple[int, int, float]:
    """(compressed bytes of the chunks as written, recompressed at ``level``, seconds that took)."""
    with open(path, "rb") as handle:
        chunks = [r for r in StreamReader(handle, emit_chunks=True).records if isinstance(r, Chunk)]
    raw = [zstandard.ZstdDecompressor().decompress(c.data, max_output_size=c.uncompressed_size) for c in chunks]
    compressor = zstandard.ZstdCompressor(level=level)
    start = time.perf_counter()
    size = sum(len(compressor.compress(r)) for r in raw)
    return sum(len(c.data) for c in chunks), size, time.perf_counter() - start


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
        # 0.1's logger read the paper case from the scenario itself (now in its [report] table)
        old_view = SimpleNamespace(
            **{f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)},
            paper_case=scenario.report.get("paper_case"),
        )
        old_logger = old.McapLogger(tmp / "json.mcap", names, roles, old_view, {})
        old_seconds = replay(old_logger, data, names)
        poses = {scenario.role(role): names for role, names in METRIC_SIGNALS.items()}
        exact = {f"{inst}.{v}" for inst, variables in poses.items() for v in variables}
        written, seconds = {}, {}
        for precision in ("double", "single"):
            signals = {
                name: [
                    Signal(
                        v,
                        data.units[f"{name}.{v}"],
                        data.descriptions[f"{name}.{v}"],
                        "double" if precision == "double" or f"{name}.{v}" in exact else "single",
                    )
                    for v in variables
                ]
                for name, variables in names.items()
            }
            layout = LogLayout(signals, poses, {name: scenario.step for name in names})
            written[precision] = tmp / f"protobuf_{precision}.mcap"
            logger = McapLogger(written[precision], layout, scenario, {}, TimeBase("wall", scenario.start_time))
            seconds[precision] = replay(logger, data, names)
        old_size = (tmp / "json.mcap").stat().st_size
        new_size, single_size = (written[p].stat().st_size for p in ("double", "single"))
        chunks, strong, strong_seconds = recompressed(written["single"], 18)
        steps = len(data.times[next(iter(names))])
        # the doubles alone, one column at a time, zstd at its strongest level: what a generic
        # compressor gets from these signals at best, whatever the message layout around them
        compressor = zstandard.ZstdCompressor(level=19)
        columns = [data.times[name] for name in names] + list(data.signals.values())
        column_bound = sum(len(compressor.compress(c.astype("<f8").tobytes())) for c in columns)
    print(f"{scenario.name}: {steps} logged steps, {sum(len(v) for v in names.values())} signals")
    print(f"0.1 JSON channels:      {old_size / 1e6:6.2f} MB, written in {old_seconds:5.2f} s")
    print(f"protobuf channels now:  {new_size / 1e6:6.2f} MB, written in {seconds['double']:5.2f} s")
    print(
        f"same, precision single: {single_size / 1e6:6.2f} MB, written in {seconds['single']:5.2f} s "
        f"({single_size / old_size:.2f} of 0.1's)"
    )
    print(
        f"precision single, chunks at zstd 18: {(single_size - chunks + strong) / 1e6:6.2f} MB "
        f"({(single_size - chunks + strong) / old_size:.2f} of 0.1's), compressing took {strong_seconds:.2f} s "
        f"more than the {seconds['single']:.2f} s of writing"
    )
    print(
        f"float64 columns alone, zstd -19 each: {column_bound / 1e6:6.2f} MB ({column_bound / old_size:.2f} of 0.1's)"
    )
    print(f"size now / 0.1: {new_size / old_size:.2f}; writing time now / 0.1: {seconds['double'] / old_seconds:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
