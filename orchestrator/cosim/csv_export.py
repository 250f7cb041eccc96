"""``fuzzyslip export-csv``: the logged signals of an MCAP log as one CSV table."""

from __future__ import annotations

import csv
from pathlib import Path

from .errors import FuzzyslipError
from .log_reader import LogData, read_log


def export_csv(log: Path | str, out: Path | str | None = None, data: LogData | None = None) -> Path:
    """Write ``time`` plus every ``instance.variable`` column; returns the CSV path.

    All instances are logged at the same communication points, so one table holds them
    (cut to the shortest channel where a log ends early). ``data``: the log already read.
    """
    data = data if data is not None else read_log(log)
    if not data.times:
        raise FuzzyslipError(f"{log}: the log holds no messages to export")
    names = list(data.times)
    rows = min(len(t) for t in data.times.values())
    time = data.times[names[0]][:rows]
    columns = [(key, values) for key, values in data.signals.items()]
    out = Path(out) if out is not None else Path(log).with_suffix(".csv")
    with open(out, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time"] + [key for key, _ in columns])
        for i in range(rows):
            writer.writerow([repr(float(time[i]))] + [repr(float(values[i])) for _, values in columns])
    return out
