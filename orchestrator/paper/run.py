"""Our FMI runs: a scenario with our models and roles on the engine
(:func:`fuzzyslip.cosim.execution.run_system`), with the paper's quality indices read back.

What this layer adds to the engine: our models built into FMUs (:mod:`fuzzyslip.models.build`),
the plant contract checked and its variable map applied to the plant-role instance
(:mod:`fuzzyslip.models.contract`), the pose and reference signals the indices need always logged,
the Foxglove pose channels of the plant and the trajectory, and the indices themselves.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.execution import RunOptions, RunOutcome, run_system
from ..cosim.fmu_info import load_model_description
from ..cosim.scenario import Scenario
from ..cosim.system import resolve_fmu_paths
from ..models.build import build_fmus
from ..models.contract import require_plant
from ..models.controller import CONTROLLER, REFERENCE
from ..models.fmu_dirs import DEFAULT_FMU_DIR, versioned_fmu_dir
from .indices import POSE_SIGNALS, REFERENCE_SIGNALS, reference_signals
from .log_indices import indices_from_log
from .robot_frames import robot_frames

# The outputs the quality indices read, by role; they are also the pose channels' sources.
METRIC_SIGNALS = {"plant": POSE_SIGNALS, "trajectory": REFERENCE_SIGNALS}


@dataclass
class FmiRunOutcome(RunOutcome):
    """How an FMI run of ours went, and the paper's quality indices read back from its log."""

    indices: dict | None = None  # where the roles exist


def fmu_paths(scenario: Scenario, fmu_dir: Path = DEFAULT_FMU_DIR, report=None, fmi_version: int = 2) -> dict:
    """Instance -> FMU file; our models are built for FMI ``fmi_version`` into ``fmu_dir``
    (FMI 3.0: ``fmu_dir/fmi3``) if missing or stale."""
    folder = versioned_fmu_dir(fmu_dir, fmi_version)
    return resolve_fmu_paths(
        scenario, lambda models: build_fmus(folder, models, report=report, fmi_version=fmi_version)
    )


def plant_variable_maps(scenario: Scenario, paths: dict) -> dict:
    """The plant contract's check of the plant-role instance, and its variable map
    (``{plant instance: {contract name: VariableMap}}``; empty without a plant)."""
    plant = scenario.role("plant")
    if plant is None:
        return {}
    report = require_plant(
        paths[plant], plant, scenario.instances[plant].variable_map, warn=lambda line: print(line, file=sys.stderr)
    )
    return {plant: report.mapped}


def metric_outputs(scenario: Scenario, variable_maps: dict, paths: dict) -> dict:
    """Role instance -> the FMU's own names of the outputs the indices need (and the poses show)."""
    own = {}
    for role, names in METRIC_SIGNALS.items():
        instance = scenario.role(role)
        if instance is not None:
            maps = variable_maps.get(instance, {})
            if role == "trajectory":
                names = reference_signals(load_model_description(paths[instance]).modelName)
            own[instance] = tuple(maps[n].theirs if n in maps else n for n in names)
    return own


def check_external_reference(scenario: Scenario) -> None:
    """A FuzzySlipController instance with reference = "external" has all its reference
    inputs connected (unconnected, they would hold their start values: a reference at rest)."""
    for name, spec in scenario.instances.items():
        if spec.model == CONTROLLER.name and spec.start.get("reference") == "external":
            driven = {c.target_variable for c in scenario.connections if c.target == name}
            missing = [variable for variable in REFERENCE if variable not in driven]
            if missing:
                raise FuzzyslipError(
                    f"instance '{name}' ({CONTROLLER.name}): reference = external takes the "
                    f"reference from its inputs, but {', '.join(missing)} "
                    f"{'is' if len(missing) == 1 else 'are'} not connected"
                )


def run_fmi(
    scenario: Scenario,
    log_path: Path | None = None,
    fmu_dir: Path = DEFAULT_FMU_DIR,
    progress=None,
    report=None,
    argv=None,
    logging: bool = True,
    read_back: bool = True,
    log_time: str = "wall",
    live: int | None = None,
    on_live=None,
    fmi_version: int = 2,
    live_wait: float | None = None,
    realtime: float | None = None,
    compiled: bool = True,
) -> FmiRunOutcome:
    """Run ``scenario`` as an FMI co-simulation, log it to MCAP, return the indices read from the log.

    ``report(line)`` receives build messages; ``read_back=False`` writes the log but does not
    read the indices back from it; ``fmi_version``: our models as FMI 2.0 or 3.0 FMUs (FMU
    files run as they are). The other arguments are :class:`~fuzzyslip.cosim.execution.RunOptions`'.
    """
    check_external_reference(scenario)
    paths = fmu_paths(scenario, fmu_dir, report, fmi_version)
    maps = plant_variable_maps(scenario, paths)
    poses = metric_outputs(scenario, maps, paths)
    always = [f"{instance}.{name}" for instance, names in poses.items() for name in names]
    plant = scenario.role("plant")
    frames = (  # the robot's body and wheels in the 3D view (a mapped plant's outputs are not ours)
        robot_frames(plant, load_model_description(paths[plant]), scenario.instances[plant].start)
        if plant is not None and not maps.get(plant)
        else {}
    )
    options = RunOptions(
        log_path,
        logging,
        maps,
        tuple(always),
        poses,
        progress,
        argv,
        log_time,
        live,
        on_live,
        live_wait,
        realtime,
        compiled,
        frames,
    )
    result = run_system(scenario, paths, options)
    has_roles = scenario.role("plant") and scenario.role("trajectory")
    indices = indices_from_log(result.log_path) if logging and read_back and has_roles else None
    return FmiRunOutcome(**vars(result), indices=indices)
