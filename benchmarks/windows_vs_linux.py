"""The paper case's closed loop of the four native twins in the C host: under Wine on their
win64 DLLs against Linux, per instance the largest difference relative to an output's range
and the outputs that are the same doubles (docs/fmus.md, "Windows"; tests/test_windows.py).

    python benchmarks/windows_vs_linux.py [--fmi-version 2|3]
"""

import argparse
import tempfile
from pathlib import Path

from fuzzyslip.models.build import build_fmus
from fuzzyslip.models.native import TWIN_OF
from fuzzyslip.models.wine import compare_windows_to_linux
from fuzzyslip.paper.scenarios import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2)
    args = parser.parse_args()
    scenario = load_scenario("paper_case1").with_models(TWIN_OF)
    with tempfile.TemporaryDirectory() as folder:
        fmus = build_fmus(
            Path(folder) / "fmus", sorted({s.model for s in scenario.instances.values()}), fmi_version=args.fmi_version
        )
        results = compare_windows_to_linux(
            scenario, {n: fmus[s.model] for n, s in scenario.instances.items()}, Path(folder) / "run", stop_time=23.0
        )
    print(f"FMI {args.fmi_version}.0, paper case 1, 23 s at 1 ms, Wine vs Linux")
    print("| instance | outputs | bit-equal | largest difference / range (output) |")
    print("|---|---|---|---|")
    for instance in scenario.order:
        mine = [r for r in results if r.instance == instance]
        worst = max(mine, key=lambda r: r.relative)
        same = [r.output for r in mine if r.bit_equal]
        print(f"| {instance} | {len(mine)} | {', '.join(same) or 'none'} | {worst.relative:.1e} ({worst.output}) |")
    others = max((r for r in results if r.output not in ("a_x", "a_y")), key=lambda r: r.relative)
    print(f"largest without a_x, a_y: {others.relative:.1e} ({others.instance}.{others.output})")


if __name__ == "__main__":
    main()
