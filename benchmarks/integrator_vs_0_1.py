"""One plant communication step: today's error-controlled ROS2 against version 0.1's fixed step.

The 0.1 integrator is read from git (commit 3e2d1d0, the last one before error control);
both run the same plant model, interleaved in one process, five rounds, best of three
each, so the ratio is the result on a shared, noisy machine:

    .venv/bin/python benchmarks/integrator_vs_0_1.py
"""

import importlib.util
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

from fuzzyslip_models.components import RobotPlant

REPO = Path(__file__).resolve().parents[1]
BASELINE = "3e2d1d0"


def baseline_integrator():
    source = subprocess.run(
        ["git", "-C", str(REPO), "show", f"{BASELINE}:fmus/fuzzyslip_models/integrate.py"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    path = Path(tempfile.mkdtemp()) / "integrate_0_1.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("integrate_0_1", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def plant(fixed_step_module=None, torques=(4.7, -4.2), settle=0):
    p = RobotPlant()
    p.enter_initialization(0.0)
    p._state[3], p._state[6:8] = 0.3, 0.3 / 0.0965  # cruising at 0.3 m/s
    p.tau_left, p.tau_right = torques
    if fixed_step_module is not None:
        integrator = fixed_step_module.Ros2(p.velocity_states, 10)
        p._advance = lambda f, state, t, h: integrator.step(f, state, h)
    for k in range(settle):
        p.do_step(k * 1e-3, 1e-3)
    return p


# (label, torques [N m], settling steps): the state of `fuzzyslip bench` (a sudden turn
# torque: the error control rejects and shortens some substeps), and a steady turn
CASES = (
    ("bench state (turn torque from straight cruise)", (4.7, -4.2), 0),
    ("steady turn after 2 s", (4.7, -4.2), 2000),
)


def main() -> int:
    old = baseline_integrator()
    for name, torques, settle in CASES:
        best = {"0.1": [], "now": []}
        for _ in range(5):
            for label, p in (("0.1", plant(old, torques, settle)), ("now", plant(None, torques, settle))):
                best[label].append(min(timeit.repeat(lambda p=p: p.do_step(0.0, 1e-3), number=2000, repeat=3)) / 2000)
        old_us, new_us = min(best["0.1"]) * 1e6, min(best["now"]) * 1e6
        print(
            f"{name}: 0.1 fixed ROS2 {old_us:.1f} us, error-controlled ROS2 {new_us:.1f} us, "
            f"ratio {new_us / old_us:.3f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
