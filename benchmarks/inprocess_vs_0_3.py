"""The in-process oracle: today's math core against version 0.3's, in one run.

Extracts 0.3's ``fuzzyslip_models`` from git (commit c7c27cc, "version 0.3.0") into a temporary
folder, imports it under another name, and runs the same scenario on both cores alternately
(``run_in_process`` with each core's components), ``--repeats`` times each; reports the
median times, ``ratio_inprocess_vs_0_3`` (0.3's time / today's: > 1, today is faster),
today's ``rtf_inprocess`` and the largest difference between the two runs' signals, relative
to each signal's range, and that of the poses and of the six quality indices (the speed-ups
must not change the results; docs/performance.md says where round-off shows):

    .venv/bin/python benchmarks/inprocess_vs_0_3.py [SCENARIO] [--repeats N] [--json]
"""

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fuzzyslip.paper.inprocess import run_in_process
from fuzzyslip.paper.scenarios import load_scenario
from fuzzyslip_models.components import COMPONENTS

REPO = Path(__file__).resolve().parents[1]
BASELINE = "c7c27cc"
PACKAGE = "fmus/fuzzyslip_models"


def core_from_git(folder: Path, commit: str = BASELINE):
    """0.3's math core, imported as the package ``fuzzyslip_models_0_3``; its COMPONENTS."""
    names = subprocess.run(
        ["git", "ls-tree", "-r", "--name-only", commit, PACKAGE], cwd=REPO, capture_output=True, text=True, check=True
    ).stdout.split()
    root = folder / "fuzzyslip_models_0_3"
    for name in names:
        if not name.endswith(".py"):
            continue
        target = root / Path(name).relative_to(PACKAGE)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(
            subprocess.run(["git", "show", f"{commit}:{name}"], cwd=REPO, capture_output=True, check=True).stdout
        )
    spec = importlib.util.spec_from_file_location(
        root.name, root / "__init__.py", submodule_search_locations=[str(root)]
    )
    package = importlib.util.module_from_spec(spec)
    sys.modules[root.name] = package
    spec.loader.exec_module(package)
    return importlib.import_module(f"{root.name}.components").COMPONENTS


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="paper_case1")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    with tempfile.TemporaryDirectory(prefix="fuzzyslip_core_0_3_") as tmp:
        old_components = core_from_git(Path(tmp))
        times = {"0.3": [], "today": []}
        runs = {}
        for _ in range(args.repeats):  # alternately, so that both see the same machine
            for label, registry in (("0.3", old_components), ("today", COMPONENTS)):
                start = time.perf_counter()
                runs[label] = run_in_process(scenario, registry)
                times[label].append(time.perf_counter() - start)
    old, new = (float(np.median(times[k])) for k in ("0.3", "today"))
    worst = max(
        float(np.max(np.abs(runs["today"].signals[key] - values))) / max(1.0, float(np.max(np.abs(values))))
        for key, values in runs["0.3"].signals.items()
    )
    # the poses and the quality indices: what the contact forces' sensitivity does not reach
    plant = scenario.role("plant")
    pose = max(
        float(np.max(np.abs(runs["today"].signals[f"{plant}.{k}"] - runs["0.3"].signals[f"{plant}.{k}"])))
        / max(1.0, float(np.max(np.abs(runs["0.3"].signals[f"{plant}.{k}"]))))
        for k in ("x", "y", "phi")
    )
    indices = max(
        abs(runs["today"].indices[kind][name] / value - 1.0)
        for kind in ("rmse", "max")
        for name, value in runs["0.3"].indices[kind].items()
    )
    simulated = scenario.stop_time - scenario.start_time
    result = {
        "scenario": scenario.name,
        "repeats": args.repeats,
        "inprocess_0_3_s": old,
        "inprocess_s": new,
        "ratio_inprocess_vs_0_3": old / new,
        "rtf_inprocess": simulated / new,
        "rtf_inprocess_0_3": simulated / old,
        "largest_relative_difference": worst,
        "pose_relative_difference": pose,
        "indices_relative_difference": indices,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{scenario.name}: 0.3's core {old:.2f} s, today's {new:.2f} s (median of {args.repeats}): "
            f"ratio_inprocess_vs_0_3 = {old / new:.2f}, rtf_inprocess = {simulated / new:.2f}; "
            f"largest difference {worst:.1e} of a signal's range (poses {pose:.1e}, indices {indices:.1e})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
