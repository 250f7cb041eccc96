"""``fuzzyslip robustness``: the paper cases under other road conditions and disturbances.

In-process runs (the oracle) of both paper cases with the peak adhesion mu_p in
{0.3, 0.5, 0.8, 1.0}, a larger rolling-resistance step and a constant disturbance torque.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .inprocess import run_in_process
from .metrics import ERROR_NAMES
from .scenario import Event, load_scenario

VARIANTS = [
    ("mu_p = 0.3", (("plant", "peak_adhesion", 0.3),), None),
    ("mu_p = 0.5", (("plant", "peak_adhesion", 0.5),), None),
    ("mu_p = 0.8 (default)", (), None),
    ("mu_p = 1.0", (("plant", "peak_adhesion", 1.0),), None),
    ("f_r step +0.09 (3x)", (), 0.09),
    ("tau_dist = -0.5 N m on the left from 0 s", (("plant", "tau_dist_left", -0.5),), None),
]


def robustness_table(scenarios: Path = Path("scenarios"), report=print) -> str:
    rows = ["| case | variant | " + " | ".join(f"RMSE {n}" for n in ERROR_NAMES) + " | "
            + " | ".join(f"max {n}" for n in ERROR_NAMES) + " | bounded |", "|" + "---|" * 9]
    for case in (1, 2):
        base = load_scenario(scenarios / f"paper_case{case}.toml")
        for label, overrides, step in VARIANTS:
            scenario = base.with_overrides(start_values=overrides)
            if step is not None:
                scenario = dataclasses.replace(scenario, events=tuple(
                    dataclasses.replace(e, value=step) if isinstance(e, Event) and e.variable == "rolling_resistance"
                    else e for e in scenario.events))
            result = run_in_process(scenario)
            i = result.indices
            finite = all(np.isfinite(v).all() for v in result.signals.values())
            bounded = finite and max(i["max"]["e_x"], i["max"]["e_y"]) < 0.5 and i["max"]["e_phi"] < 1.0
            rows.append(f"| {case} | {label} | " + " | ".join(f"{i[k][n]:.4g}" for k in ("rmse", "max")
                                                             for n in ERROR_NAMES)
                        + f" | {'yes' if bounded else 'no'} |")
            if report:
                report(rows[-1])
    return "\n".join(rows)
