"""The plant from rest at coarse communication steps: substeps, outcome and accuracy by atol.

Open loop from standstill, torques (1, 1) N m held for 1 s, then (1.2, 0.6) N m for 1 s,
integrated by the plant's own error-controlled ROS2 (the Python plant; NativePlant takes
the same decisions) at communication steps of 1 to 50 ms, for the atol of version 0.3
(1e-5) and today's default (1e-4). Reports the substep trials, whether the run got
through (or stopped at the substep floor) and the position / heading error at 2 s
against scipy's Radau IIA at rtol 1e-10 / atol 1e-12 with the same held torques:

    .venv/bin/python benchmarks/plant_from_rest.py
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

from fuzzyslip_models.components import FULL_VELOCITY_STATES, PlantSettings
from fuzzyslip_models.integrate import DEFAULT_RTOL, Ros2, ToleranceError
from fuzzyslip_models.plant import PlantParams, SlipModel

PHASES = ((0.0, 1.0, (1.0, 1.0)), (1.0, 2.0, (1.2, 0.6)))
STEPS = (0.001, 0.004, 0.01, 0.05)
ATOLS = (1e-5, 1e-4)


def radau(model):
    y = np.zeros(10)
    for start, stop, (left, right) in PHASES:
        y = solve_ivp(
            lambda t, X, left=left, right=right: model.derivatives(X, left, right),
            (start, stop),
            y,
            method="Radau",
            rtol=1e-10,
            atol=1e-12,
        ).y[:, -1]
    return y


def ros2(model, h, atol):
    """(final state or None, substep trials, message)."""
    integrator = Ros2(
        FULL_VELOCITY_STATES, PlantSettings.jacobian_interval, DEFAULT_RTOL, atol, PlantSettings.max_substeps
    )
    trials = [0]
    trial = integrator._trial

    def counted(*args):
        trials[0] += 1
        return trial(*args)

    integrator._trial = counted
    y = np.zeros(10)
    try:
        for start, stop, (left, right) in PHASES:
            first = int(round(start / h))
            for k in range(first, int(round(stop / h))):
                y = integrator.advance(
                    lambda X, left=left, right=right: model.derivatives(X, left, right), y, h, k * h, 1
                )
    except ToleranceError as exc:
        return None, trials[0], str(exc)
    return y, trials[0], ""


def main() -> int:
    model = SlipModel(PlantParams())
    reference = radau(model)
    print("| atol | step | substep trials | outcome | position error at 2 s | heading error at 2 s |")
    print("|---|---|---|---|---|---|")
    for atol in ATOLS:
        for h in STEPS:
            y, trials, message = ros2(model, h, atol)
            if y is None:
                print(f"| {atol:g} | {h * 1e3:g} ms | {trials} | stopped: {message.split(';')[0]} | | |")
                continue
            position = math.hypot(y[0] - reference[0], y[1] - reference[1])
            heading = abs(y[2] - reference[2])
            print(f"| {atol:g} | {h * 1e3:g} ms | {trials} | ran | {position:.1e} m | {heading:.1e} rad |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
