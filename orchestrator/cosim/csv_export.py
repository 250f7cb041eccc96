"""``fuzzyslip export-csv``: the logged signals of an MCAP log as one CSV table."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .errors import FuzzyslipError
from .log_reader import LogData, element_columns, read_log


def export_csv(log: Path | str, out: Path | str | None = None, data: LogData | None = None) -> Path:
    """Write ``time`` plus every ``instance.variable`` column; returns the CSV path.

    All instances are logged at the same communication points, so one table holds them
    (cut to the shortest channel where a log ends early). ``data``: the log already read.
    An array variable has a column per element (``x[1]``, ``A[1,2]``: FMI's 1-based indices);
    floats are written to the last bit (``repr``), integers exactly, booleans as 1 and 0, strings
    as they are and bytes in hex.
    """
    data = data if data is not None else read_log(log)
    if not data.times:
        raise FuzzyslipError(f"{log}: the log holds no messages to export")
    names = list(data.times)
    rows = min(len(t) for t in data.times.values())
    time = data.times[names[0]][:rows]
    columns = [column for key, values in data.signals.items() for column in element_columns(key, values)]
    out = Path(out) if out is not None else Path(log).with_suffix(".csv")
    cells = [_cell_format(values) for _, values in columns]
    with open(out, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time"] + [key for key, _ in columns])
        for i in range(rows):
            writer.writerow([repr(float(time[i]))] + [cell(values[i]) for cell, (_, values) in zip(cells, columns)])
    return out


def _cell_format(values: np.ndarray):
    """How one column's values are written."""
    if values.dtype == bool:
        return lambda value: "1" if value else "0"
    if np.issubdtype(values.dtype, np.integer):
        return lambda value: str(int(value))
    if np.issubdtype(values.dtype, np.floating):
        return lambda value: repr(float(value))
    return lambda value: value.hex() if isinstance(value, bytes) else str(value)
