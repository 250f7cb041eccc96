"""The native paper case paced to the wall clock (run --realtime): its wall time against the
23 s it simulates, the steps that fell behind and the worst lag (docs/orchestrator.md, "Real time").

    python benchmarks/realtime.py [--factor F] [--live]
"""

import argparse
import tempfile
from pathlib import Path

import fuzzyslip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--factor", type=float, default=1.0, help="simulated seconds per wall second")
    parser.add_argument("--live", action="store_true", help="also serve the live view (no client)")
    args = parser.parse_args()
    scenario = fuzzyslip.Scenario.load("paper_case1").with_native()
    with tempfile.TemporaryDirectory() as folder:
        result = fuzzyslip.run(
            scenario, log=Path(folder) / "paced.mcap", realtime=args.factor, live=0 if args.live else None
        )
        record = result.metadata["fuzzyslip.result"]
    target = scenario.stop_time / args.factor
    wall = float(record["wall_time_s"])
    print(
        f"paper case 1 on the native twins, {scenario.stop_time:g} s at {args.factor:g}x real time"
        f"{' with the live view' if args.live else ''}: target {target:.2f} s"
    )
    print(
        f"wall time {wall:.3f} s ({100.0 * (wall / target - 1.0):+.2f} %), {record['overruns']} steps fell behind, "
        f"worst lag {1000.0 * float(record['worst_lag_s']):.2f} ms"
    )


if __name__ == "__main__":
    main()
