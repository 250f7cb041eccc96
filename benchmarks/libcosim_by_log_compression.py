"""OSP's libcosim against our master on the native paper case, per log compression, in one run.

The system of `fuzzyslip bench`'s peer comparison (the native paper case exported with
`export-ssp`, its event dropped: SSP 1.0 has none): per round, libcosim (fixed step, no
observer) runs it once, then our master with full logging under each `[logging].compression`
(zstd, the default; lz4; none) and once without a log, alternately, ``--repeats`` rounds.
Reports the medians, each ours against libcosim (libcosim's time / ours: > 1, we are faster),
the ranges and the log sizes (docs/performance.md, "Peers"):

    .venv/bin/python benchmarks/libcosim_by_log_compression.py [--repeats N] [--json]
"""

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fuzzyslip.bench import libcosim_runner, native_peer_case
from fuzzyslip.cosim.fmu import safe_extract
from fuzzyslip.cosim.log_options import COMPRESSIONS as LOG_COMPRESSIONS
from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.fmu_dirs import DEFAULT_FMU_DIR
from fuzzyslip.paper.run import run_fmi
from fuzzyslip.paper.scenarios import load_scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    build_fmus(DEFAULT_FMU_DIR)
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_peers_") as tmp:
        folder = Path(tmp)
        native, archive, ours = native_peer_case(folder, load_scenario(Path("paper_case1")), DEFAULT_FMU_DIR)
        libcosim = libcosim_runner(safe_extract(archive, folder / "ssp"), native.stop_time, native.step)
        if libcosim is None:
            print("libcosimpy is not installed (pip install 'fuzzyslip[test]')", file=sys.stderr)
            return 2
        runs = {"libcosim": libcosim}
        for compression in LOG_COMPRESSIONS:
            scenario = ours.with_logging(compression=compression)
            log = folder / f"{compression}.mcap"
            runs[compression] = lambda scenario=scenario, log=log: run_fmi(scenario, log, read_back=False)
        runs["no log"] = lambda: run_fmi(ours, folder / "off.mcap", logging=False)
        times: dict = {name: [] for name in runs}
        for _ in range(args.repeats):
            for name, run in runs.items():
                start = time.perf_counter()
                run()
                times[name].append(time.perf_counter() - start)
        sizes = {c: (folder / f"{c}.mcap").stat().st_size for c in LOG_COMPRESSIONS}
    median = {name: statistics.median(values) for name, values in times.items()}
    result = {
        "repeats": args.repeats,
        "median_s": median,
        "range_s": {name: [min(values), max(values)] for name, values in times.items()},
        "ratio_libcosim_vs_ours": {name: median["libcosim"] / t for name, t in median.items() if name != "libcosim"},
        "log_bytes": sizes,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"libcosim: {median['libcosim']:.3f} s (median of {args.repeats})")
    for name, ratio in result["ratio_libcosim_vs_ours"].items():
        size = f", log {sizes[name] / 1e6:.2f} MB" if name in sizes else ""
        print(f"ours, {name:7s} {median[name]:.3f} s: libcosim / ours = {ratio:.2f}{size}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
