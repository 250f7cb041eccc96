"""The paper's quality indices of a logged run, read from the log chunk by chunk.

The plant's pose and the trajectory's reference are read batch by batch
(:meth:`fuzzyslip.cosim.log_file.LogFile.batches`), paired at the times both logged, and reduced
as they come: the maxima directly, the mean squares by :class:`~fuzzyslip.cosim.streaming.PairwiseSum`,
so the indices have the bits of :func:`fuzzyslip.paper.indices.quality_indices` over the whole
arrays while memory stays that of a batch. The pairwise sum needs the number of samples first:
it is taken from the log's message counts and checked at the end; where it is not known (a log
without its summary, channels at other steps), a first pass counts them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..cosim.errors import FuzzyslipError
from ..cosim.log_file import LogFile
from ..cosim.log_reader import incompleteness
from ..cosim.signal_codec import TIME_FIELD
from ..cosim.streaming import CommonTimes, PairwiseSum
from .indices import ERROR_NAMES, POSE_SIGNALS, REFERENCE_SIGNALS, reference_signals


@dataclass
class LogIndices:
    """The indices of a log and what a reader says about the log beside them."""

    indices: dict
    metadata: dict
    incomplete: str | None  # why the log does not cover its run (see LogData.incomplete), or None
    last_times: dict  # instance -> the last simulated time read [s]


def indices_from_log(path: Path | str) -> dict:
    """The quality indices computed from the log alone (same shape as ``run --json``)."""
    return log_indices(path).indices


def indices_and_metadata(path: Path | str) -> tuple[dict, dict]:
    """The quality indices and the metadata records of a log, from one read of the file."""
    result = log_indices(path)
    return result.indices, result.metadata


def log_indices(path: Path | str) -> LogIndices:
    """The quality indices of a log, read chunk by chunk, with its metadata and completeness."""
    return indices_of_file(LogFile(path))


def pose_sources(log: LogFile) -> tuple[str, str, dict]:
    """The plant and trajectory instances of a log and where the indices' six signals are:
    ``{our name: (instance, field, factor, offset)}`` (x, y, phi of the plant; x_d, y_d, phi_d of
    the trajectory, by its own names)."""
    path = log.path
    scenario = log.metadata.get("fuzzyslip.scenario")
    if scenario is None:
        raise FuzzyslipError(f"{path}: not a fuzzyslip log (no fuzzyslip.scenario metadata)")
    try:
        roles = json.loads(scenario["roles"])
    except (KeyError, ValueError, TypeError):
        roles = {}
    if not isinstance(roles, dict) or "plant" not in roles or "trajectory" not in roles:
        raise FuzzyslipError(f"{path}: the logged system has no plant and trajectory roles; no quality indices")
    plant, trajectory = roles["plant"], roles["trajectory"]
    if plant == trajectory:
        raise FuzzyslipError(f"{path}: the plant and trajectory roles name one instance, '{plant}'")
    try:
        model = json.loads(log.metadata.get("fuzzyslip.fmus", {}).get(trajectory, "{}")).get("modelName")
    except (ValueError, AttributeError):
        model = None
    wanted = list(zip(POSE_SIGNALS, [plant] * 3, POSE_SIGNALS)) + list(
        zip(REFERENCE_SIGNALS, [trajectory] * 3, reference_signals(model))
    )
    sources = {}
    for ours, instance, variable in wanted:
        found = log.source(instance, variable)
        if found is None:
            raise FuzzyslipError(f"{path}: the log holds no messages of '{instance}.{variable}' for the indices")
        sources[ours] = (instance, *found)
    return plant, trajectory, sources


def indices_of_file(log: LogFile) -> LogIndices:
    """:func:`log_indices` of a log already opened."""
    plant, trajectory, sources = pose_sources(log)
    start = float(log.metadata["fuzzyslip.scenario"]["start_time"])  # LogFile refuses a record without it
    counts = log.message_counts or {}
    guess = min(counts.get(plant, 0), counts.get(trajectory, 0)) - 1 if plant in counts else None
    # the samples after the start: every common time but the first, if the counts are right
    reduced = _reduce(log, plant, trajectory, sources, start, guess if guess is not None and guess >= 0 else None)
    if reduced[0] != guess:  # the count was not known or not right: sum again, knowing it
        reduced = _reduce(log, plant, trajectory, sources, start, reduced[0])
    samples, sums, maxima, last = reduced
    if samples == 0:
        raise FuzzyslipError(
            f"{log.path}: the log holds no sample of both the plant and the trajectory after the start"
        )
    indices = {
        "rmse": {name: float(np.sqrt(np.float64(sums[name].total()) / samples)) for name in ERROR_NAMES},
        "max": {name: float(maxima[name]) for name in ERROR_NAMES},
        "samples": samples,
    }
    last_times = {name: np.array([t]) for name, t in last.items()}
    return LogIndices(indices, log.metadata, incompleteness(log.metadata, log.complete, log.losses, last_times), last)


def _reduce(log: LogFile, plant: str, trajectory: str, sources: dict, start: float, n: int | None) -> tuple:
    """One pass: ``(samples, {error: PairwiseSum of its squares}, {error: max |error|}, last times)``;
    with ``n`` None (or wrong), the sums are not kept, only the samples counted."""
    fields: dict[str, list[str]] = {plant: [], trajectory: []}
    for instance, field, _, _ in sources.values():
        fields[instance].append(field)
    sums = {name: PairwiseSum(n) for name in ERROR_NAMES} if n is not None else None
    maxima = dict.fromkeys(ERROR_NAMES, np.float64(-np.inf))
    samples, last = 0, {}
    pairs = CommonTimes(TIME_FIELD)

    def reduce(times, pose, reference) -> None:
        nonlocal samples, sums
        keep = times > start
        count = int(keep.sum())
        if not count:
            return
        samples += count
        if sums is not None and samples > n:  # more samples than counted: this pass only counts them
            sums = None
        for error, ours, theirs in zip(ERROR_NAMES, REFERENCE_SIGNALS, POSE_SIGNALS):
            e = signal_of(reference, sources[ours])[keep] - signal_of(pose, sources[theirs])[keep]
            maxima[error] = np.maximum(maxima[error], np.max(np.abs(e)))
            if sums is not None:
                sums[error].add(e**2)

    for batch in log.batches(fields):
        for name, columns in batch.items():
            if len(columns[TIME_FIELD]):
                last[name] = float(columns[TIME_FIELD][-1])
        reduce(*pairs.feed(batch.get(plant), batch.get(trajectory)))
    reduce(*pairs.finish())
    return samples, sums if samples == n else None, maxima, last


def signal_of(columns: dict | None, source: tuple) -> np.ndarray:
    """A batch's values of the signal at ``source`` (``(instance, field, factor, offset)``, see
    :func:`pose_sources`): the field's column, through its variable map if it has one."""
    _, field, factor, offset = source
    assert columns is not None
    values = columns[field]
    return values if (factor, offset) == (1.0, 0.0) else factor * values + offset
