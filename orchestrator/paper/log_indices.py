"""The paper's quality indices of a logged run: the plant and trajectory channels of a log
read back (:func:`fuzzyslip.cosim.log_reader.read_log`), fed to :mod:`fuzzyslip.paper.indices`."""

from __future__ import annotations

import json
from pathlib import Path

from ..cosim.errors import FuzzyslipError
from ..cosim.log_reader import LogData, read_log
from .indices import POSE_SIGNALS, REFERENCE_SIGNALS, indices_from_signals, on_common_times, reference_signals


def indices_from_log(path: Path | str) -> dict:
    """The quality indices computed from the log alone (same shape as ``run --json``)."""
    return indices_and_metadata(path)[0]


def indices_and_metadata(path: Path | str) -> tuple[dict, dict]:
    """The quality indices and the metadata records of a log, from one read of the file."""
    indices, data = indices_and_log(path)
    return indices, data.metadata


def indices_and_log(path: Path | str) -> tuple[dict, LogData]:
    """The quality indices and the log's plant and trajectory channels, from one read of the file."""

    def metric_instances(meta):
        roles = json.loads(meta["fuzzyslip.scenario"]["roles"])
        return [roles[role] for role in ("plant", "trajectory") if role in roles]

    data = read_log(path, metric_instances)
    return indices_of(data, path), data


def indices_of(data: LogData, path) -> dict:
    """The quality indices of a log read back, over the sample times both the plant and the
    trajectory logged (all of them, unless one of the two runs at its own, slower step)."""
    scenario = data.metadata["fuzzyslip.scenario"]
    roles = json.loads(scenario["roles"])
    if "plant" not in roles or "trajectory" not in roles:
        raise FuzzyslipError(f"{path}: the logged system has no plant and trajectory roles; no quality indices")
    plant, trajectory = roles["plant"], roles["trajectory"]
    if plant not in data.times or trajectory not in data.times:
        raise FuzzyslipError(f"{path}: the log holds no messages of '{plant}' or '{trajectory}'")
    model = json.loads(data.metadata.get("fuzzyslip.fmus", {}).get(trajectory, "{}")).get("modelName")
    times, pose, reference = on_common_times(
        data.times[plant],
        {k: data.signals[f"{plant}.{k}"] for k in POSE_SIGNALS},
        data.times[trajectory],
        {
            ours: data.signals[f"{trajectory}.{theirs}"]
            for ours, theirs in zip(REFERENCE_SIGNALS, reference_signals(model))
        },
    )
    return indices_from_signals(times, reference, pose, float(scenario["start_time"]))
