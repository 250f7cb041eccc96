"""A C FMU that crashes its process on purpose, for the studies' crash tests: from
``fault_time`` on it segfaults when ``level`` > ``segfault_above`` and kills itself with
SIGKILL (as the out-of-memory killer would) when ``level`` > ``kill_above``."""

from pathlib import Path

from conftest import SCENARIOS

from fuzzyslip.models.trivial_fmus import TrivialModel, build_trivial_fmu
from fuzzyslip_models.component import out, param

CRASHER = TrivialModel(
    "Crasher",
    "crashes its process on purpose: SIGSEGV above segfault_above, SIGKILL above kill_above",
    (
        param("level", "how bad the point is", "1", 0.0),
        param("segfault_above", "segfault above this level", "1", 1.0),
        param("kill_above", "SIGKILL above this level", "1", 2.0),
        param("fault_time", "time of the crash", "s", 0.05),
        out("y", "time", "s"),
    ),
    "R(y) = 0.0;",
    "if (t + 1e-12 >= R(fault_time)) {"
    " if (R(level) > R(kill_above)) { extern int raise(int); raise(9); }"
    " if (R(level) > R(segfault_above)) *(volatile int *)0 = 0; }"
    " R(y) = t + h;",
)


def crashing_scenario(folder: Path) -> Path:
    """The paper's case 1 on the native twins (no Python in the runs), with an unconnected
    Crasher instance beside them."""
    build_trivial_fmu(CRASHER, folder)
    text = "\n".join(
        line for line in (SCENARIOS / "paper_case1.toml").read_text().splitlines() if not line.startswith("role =")
    )
    for model in ("ReferenceTrajectory", "KinematicController", "AdaptiveFuzzyController"):
        text = text.replace(f'model = "{model}"', f'model = "Native{model}"')
    text = text.replace('model = "RobotPlant"', 'model = "NativePlant"')
    text = text.replace('"fuzzy", "plant"]', '"fuzzy", "plant", "crasher"]')
    text = text.replace("[report]", '[instances.crasher]\nfmu = "Crasher.fmu"\n\n[report]')
    path = folder / "crashing_case1.toml"
    path.write_text(text)
    return path
