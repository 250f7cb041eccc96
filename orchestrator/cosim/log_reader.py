"""Reading a log back: signals decoded into numpy arrays, incomplete and damaged logs flagged.

:func:`read_log` reads every signal of a log (or of the instances asked for) into memory, through
:class:`~fuzzyslip.cosim.log_file.LogFile`'s batches; readers that must not hold a whole run
(indices, CSV export, the lazy :class:`~fuzzyslip.api.result.Result`) use the batches directly.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import FuzzyslipError
from .log_file import VARIABLE_MAP_RECORD, LogFile
from .signal_codec import NUMPY_TYPES, TIME_FIELD


@dataclass
class LogData:
    """A log read back: per instance, times and signals; units, descriptions, metadata records.

    ``complete`` is False when the file ends early (a run killed before it could finish
    the log): everything up to the last chunk written is still returned. ``losses`` names the
    damaged parts that were skipped (a chunk and the time span it held).
    :attr:`incomplete` says in words why the log does not cover the whole run, if it does not.
    """

    metadata: dict
    times: dict  # instance -> np.ndarray of simulated time [s]
    signals: dict  # "instance.variable" -> np.ndarray: (n,), or (n, *shape) for an array; numbers and
    # booleans in their own numpy types, strings and bytes as object arrays
    complete: bool
    units: dict  # "instance.variable" -> unit ("" if none)
    descriptions: dict  # "instance.variable" -> description
    losses: list

    @property
    def incomplete(self) -> str | None:
        """Why the log does not cover the run (``"interrupted at t = 12.835 s of 23 s"``), or None."""
        return incompleteness(self.metadata, self.complete, self.losses, self.times)


def incompleteness(metadata: dict, complete: bool, losses: list, times: dict) -> str | None:
    """Why a log does not cover its run (its metadata, whether the file ended cleanly, the damaged
    parts skipped, the times read per instance), or None."""
    scenario = metadata.get("fuzzyslip.scenario", {})
    stop = _float(scenario.get("stop_time"))
    of = f" of {stop:g} s" if stop is not None else ""
    result = metadata.get("fuzzyslip.result")
    covered = max((float(t[-1]) for t in times.values() if len(t)), default=None)
    lost = "; skipped: " + "; ".join(losses) if losses else ""
    if result is not None and result.get("status") == "completed" and complete:
        return "skipped: " + "; ".join(losses) if losses else None
    if result is None or not complete:
        last = f"messages up to t = {covered:g} s{of}" if covered is not None else f"no messages{of}"
        return f"the file ends before the run's end record; {last}{lost}"
    status, message = result.get("status", "ended"), result.get("message", "")
    reached = f" at t = {covered:g} s{of}" if covered is not None else f", no messages{of}"
    if status == "interrupted":
        return f"interrupted{reached}{lost}"
    return (f"the run {status}{reached}: {message}" if message else f"the run {status}{reached}") + lost


def _float(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def typed_values(row: dict, values: np.ndarray) -> np.ndarray:
    """A decoded column in its variable's numpy type (an Int8 is logged as sfixed32) and shape
    (an FMI 3.0 matrix's rows are logged one after another)."""
    kind = NUMPY_TYPES.get(row.get("type", "Float64"))
    if kind is not None and kind is not np.float64 and values.dtype != object:
        values = values.astype(kind)
    if len(row.get("shape", ())) > 1:
        values = values.reshape(len(values), *row["shape"])
    return values


def read_log(path: Path | str, instances=None, fields=None) -> LogData:
    """Read an MCAP log written by :class:`~fuzzyslip.mcap_log.McapLogger` (or by fuzzyslip 0.1).

    ``instances``: the instances whose channels to decode (default all), or a callable
    choosing them from the metadata. ``fields``: per instance, the variables to decode (default all;
    a variable of an instance logged through a variable map is read from the FMU's own field).
    """
    log = LogFile(path)
    meta = log.metadata
    if "fuzzyslip.scenario" not in meta:
        raise FuzzyslipError(f"{log.path}: not a fuzzyslip log (no fuzzyslip.scenario metadata)")
    wanted = set(instances(meta) if callable(instances) else instances) if instances is not None else None
    chosen: dict[str, list[str] | None] = {name: None for name in log.channels if wanted is None or name in wanted}
    for name, variables in (fields or {}).items():
        if name in chosen:  # each variable's field, the FMU's own where it is logged through a variable map
            sources = (log.source(name, variable) for variable in variables)
            chosen[name] = list(dict.fromkeys(source[0] for source in sources if source is not None))
    parts: dict[str, dict[str, list]] = {name: {} for name in chosen}
    for batch in log.batches(chosen):
        for name, decoded in batch.items():
            for key, values in decoded.items():
                parts[name].setdefault(key, []).append(values)
    times: dict[str, np.ndarray] = {}
    signals: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    descriptions: dict[str, str] = {}
    for name, columns in parts.items():
        if TIME_FIELD not in columns:
            continue
        info = log.channels[name]
        times[name] = np.concatenate(columns.pop(TIME_FIELD))
        if not len(times[name]):  # a channel without messages is not a signal of the log
            del times[name]
            continue
        for field_name, pieces in columns.items():
            row = info.row(field_name)
            key = f"{name}.{row['variable']}"
            values = typed_values(row, np.concatenate(pieces))
            signals[key], units[key], descriptions[key] = values, row["unit"], row["description"]
    _add_mapped_signals(meta, signals, units, descriptions)
    return LogData(meta, times, signals, log.complete, units, descriptions, list(log.losses))


def element_columns(name: str, values: np.ndarray) -> list:
    """``(column name, 1-D column)`` pairs of a logged signal: itself, or for an FMI 3.0 array
    (``(n, *shape)``) one per element, named with FMI's 1-based indices (``x[1]``, ``A[1,2]``)."""
    if values.ndim == 1:
        return [(name, values)]
    return [
        (f"{name}[{','.join(str(i + 1) for i in index)}]", values[(slice(None), *index)])
        for index in np.ndindex(*values.shape[1:])
    ]


def _add_mapped_signals(meta: dict, signals: dict, units: dict, descriptions: dict) -> None:
    """An instance logged through a variable map: its outputs also under the scenario's names and
    units. Those win over an FMU variable of the same name (a map ``x = "x:mm"``, or the FMU's own
    ``x`` beside ``x = "PosX"``): the run meant the scenario's ``x``, and so does every reader.
    All are computed from the FMU's values first, so that one map's name may be another's FMU name."""
    for inst, text in meta.get(VARIABLE_MAP_RECORD, {}).items():
        scenario_view = {}
        for ours, mapped in json.loads(text).items():
            theirs = f"{inst}.{mapped['variable']}"
            if theirs in signals:
                values = mapped["factor"] * signals[theirs] + mapped["offset"]
                scenario_view[f"{inst}.{ours}"] = (values, mapped["unit"], descriptions[theirs])
        for key, (values, unit, description) in scenario_view.items():
            signals[key], units[key], descriptions[key] = values, unit, description


def incomplete_warning(path, data: LogData, covered: str, strict: bool) -> None:
    """Say on stderr that a log is incomplete (``covered``: what the output is computed over);
    with ``strict``, fail instead (exit 3)."""
    reason = data.incomplete
    if reason is None:
        return
    if strict:
        raise FuzzyslipError(f"{path} is incomplete ({reason}) and --strict is given", category="incomplete")
    print(f"warning: {path} is incomplete ({reason}); {covered}", file=sys.stderr)


def read_log_metadata(path: Path | str) -> dict:
    """The metadata records of a log (name -> dict), without decoding any message."""
    return LogFile(path).metadata
