"""The reproduction of the paper's experiment: the runs of docs/reproduction.md."""

from __future__ import annotations

from pathlib import Path

from ..models.native import TWIN_OF
from .run import run_fmi
from .scenarios import load_scenario, with_plant
from .summary import summary_of_run

REPRODUCTION = (  # (log name, scenario file, overrides[, plant]): the runs of docs/reproduction.md
    ("case1", "paper_case1.toml", ()),
    ("case2", "paper_case2.toml", ()),
    ("case1_consistent", "paper_case1.toml", (("fuzzy", "torque_mapping", "consistent"),)),
    ("case2_consistent", "paper_case2.toml", (("fuzzy", "torque_mapping", "consistent"),)),
    # the candidate reasons for the gap to Table 1, one at a time
    ("case1_body_velocity", "paper_case1.toml", (("plant", "measurement", "body"),)),
    ("case1_lateral_friction_0.5", "paper_case1.toml", (("plant", "lateral_friction_ratio", 0.5),)),
    ("case1_learning_rate_3200", "paper_case1.toml", (("fuzzy", "gamma_v", 3200.0), ("fuzzy", "gamma_omega", 3200.0))),
    # the plant calibrated against the paper's tables (scenarios/calibrate_paper.toml, docs/calibration.md)
    ("case1_calibrated", "paper_case1_calibrated.toml", ()),
    ("case2_calibrated", "paper_case2_calibrated.toml", ()),
    # the controllers on other plants: the robot in the MuJoCo physics engine, and without slip
    ("case1_mujoco", "paper_case1_mujoco.toml", ()),
    ("case2_mujoco", "paper_case2_mujoco.toml", ()),
    ("case1_ideal_plant", "paper_case1.toml", (), "IdealPlant"),
    ("case2_ideal_plant", "paper_case2.toml", (), "IdealPlant"),
)
MUJOCO_RUNS = ("case1_mujoco", "case2_mujoco")  # need MujocoPlant, hence the mujoco-core wheel


def reproduction_tasks(scenarios: Path, out: Path, native: bool, fmu_dir: Path, with_mujoco: bool) -> list:
    """The :func:`reproduce_run` tasks of the reproduction (without MujocoPlant's runs if it
    cannot be built here)."""
    tasks = []
    for label, file, overrides, *plant in REPRODUCTION:
        if with_mujoco or label not in MUJOCO_RUNS:
            log = str(out / f"{label}.mcap")
            tasks.append((label, str(scenarios / file), overrides, *(plant or [None]), native, log, str(fmu_dir)))
    return tasks


def check_scenarios(tasks) -> None:
    """Read (and so check) the scenario files of ``tasks`` before any FMU is built or run: a
    wrong ``--scenarios`` folder is named at once, not after the build and a pool's start."""
    for file in dict.fromkeys(task[1] for task in tasks):
        load_scenario(file)


def reproduce_run(task):
    """One run of the reproduction, ``(label, scenario file, overrides, plant or None, native, log,
    fmu folder)``: its label and summary (a picklable task for a process pool)."""
    label, scenario_file, overrides, plant, native, log, fmu_dir = task
    scenario = load_scenario(scenario_file).with_overrides(start_values=overrides)
    if plant is not None:
        scenario = with_plant(scenario, plant)
    if native:
        scenario = scenario.with_models(TWIN_OF)
    result = run_fmi(scenario, Path(log), Path(fmu_dir))
    return label, summary_of_run(scenario, None, result.log_path, result.indices, result.fmus)
