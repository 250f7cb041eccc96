"""``fuzzyslip export-csv``: the logged signals of an MCAP log as one CSV table, chunk by chunk."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np

from .errors import FuzzyslipError, folder_failure
from .log_file import VARIABLE_MAP_RECORD, LogFile
from .log_reader import element_columns, incompleteness
from .signal_codec import TIME_FIELD
from .streaming import UnionTimes

ROWS_PER_WRITE = 2000


def export_csv(log: Path | str, out: Path | str | None = None, strict: bool = False, warn=None, note=None) -> Path:
    """Write ``time`` plus every ``instance.variable`` column; returns the CSV path.

    A row per simulated time any instance logged, in order; an instance that logged nothing at
    that time (it runs at a slower step, or its message was lost) has empty cells in that row.
    An array variable has a column per element (``x[1]``, ``A[1,2]``: FMI's 1-based indices);
    floats are written to the last bit (``repr``), integers exactly, booleans as 1 and 0,
    strings as they are and bytes in hex.

    The log is read batch by batch and the table written as it goes, into a temporary file
    beside ``out`` that takes its name at the end: memory stays that of a batch, and an error
    leaves no half table. An incomplete or damaged log is exported as far as it is intact, and
    ``warn(reason, rows)`` told why; with ``strict`` it is refused (exit 3) and nothing is written.
    An existing ``out`` is replaced, and ``note(line)`` told so.
    """
    source = LogFile(log)
    if "fuzzyslip.scenario" not in source.metadata:
        raise FuzzyslipError(f"{log}: not a fuzzyslip log (no fuzzyslip.scenario metadata)")
    out = Path(out) if out is not None else Path(log).with_suffix(".csv")
    if out.is_dir():
        raise FuzzyslipError(f"--out {out}: is a folder; give the CSV file's path (e.g. {out / 'log.csv'})")
    names = _columns(source)
    partial = out.with_name(f".{out.name}.partial")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FuzzyslipError(f"--out {out}: cannot make its folder ({folder_failure(exc)})") from None
    replaced = out.exists()
    rows = UnionTimes(source.channels, TIME_FIELD)
    last: dict[str, np.ndarray] = {}
    written = 0
    opened = False  # the partial file is ours to remove only once we made it
    try:
        with open(partial, "w", newline="") as handle:
            opened = True
            writer = csv.writer(handle)
            writer.writerow(["time"] + [column for _, _, column, _ in names])
            for batch in source.batches({name: None for name in source.channels}):
                for instance, columns in batch.items():
                    if len(columns[TIME_FIELD]):
                        last[instance] = columns[TIME_FIELD][-1:]
                written += _write_rows(writer, names, *rows.feed(batch))
            written += _write_rows(writer, names, *rows.finish())
        if not last:
            raise FuzzyslipError(f"{log}: the log holds no messages to export")
        reason = incompleteness(source.metadata, source.complete, source.losses, last)
        if reason is not None and strict:
            raise FuzzyslipError(f"{log} is incomplete ({reason}) and --strict is given", category="incomplete")
        os.replace(partial, out)
    except OSError as exc:  # a full disk, a folder that vanished
        raise FuzzyslipError(f"--out {out}: cannot write the table ({exc.strerror or exc})") from None
    finally:
        if opened:
            partial.unlink(missing_ok=True)
    if reason is not None and warn is not None:
        warn(reason, written)
    if replaced and note is not None:
        note(f"note: replaced {out}")
    return out


def _columns(log: LogFile) -> list[tuple[str, str, str, tuple]]:
    """``(instance, field, column name, element index)`` of every CSV column, in the order of
    :func:`~fuzzyslip.cosim.log_reader.read_log`'s signals (the instances logged through a variable
    map: their signals under the scenario's names last, ``index`` then holding the map)."""
    columns = []
    mapped = []
    for instance, info in log.channels.items():
        for field in info.fields:
            if field == TIME_FIELD:
                continue
            row = info.row(field)
            shape = tuple(row.get("shape", ()))
            template = np.zeros((1, *shape))
            for column, _ in element_columns(f"{instance}.{row['variable']}", template):
                columns.append((instance, field, column, shape))
    for instance, text in log.metadata.get(VARIABLE_MAP_RECORD, {}).items():
        for ours in json.loads(text):
            found = log.source(instance, ours)
            if found is not None:
                mapped.append((instance, found[0], f"{instance}.{ours}", ("map", found[1], found[2])))
    # a scenario name that is also the FMU's own (a map x = "x:mm"): the column, in its place, is
    # the scenario's (as read_log's signal of that name)
    by_column = {entry[2]: entry for entry in mapped}
    own = {entry[2] for entry in columns}
    return [by_column.get(entry[2], entry) for entry in columns] + [e for e in mapped if e[2] not in own]


def _write_rows(writer, names, times: np.ndarray, parts: dict) -> int:
    """Write the rows of ``times`` (the instances' values at their ``rows``, empty cells where an
    instance logged nothing at that time); returns the rows written."""
    for begin in range(0, len(times), ROWS_PER_WRITE):  # the cells of a few thousand rows at a time
        end = min(begin + ROWS_PER_WRITE, len(times))
        cells = [_cells(times[begin:end])]
        for instance, field, column, index in names:
            if instance not in parts:
                cells.append([""] * (end - begin))
                continue
            at, columns = parts[instance]
            inside = (at >= begin) & (at < end)
            values = columns[field][inside]
            if index and index[0] == "map":
                values = index[1] * values + index[2]
            elif index:  # an array: its element
                element = column[column.rindex("[") + 1 : -1].split(",")
                values = values.reshape(len(values), *index)[(slice(None), *(int(i) - 1 for i in element))]
            if inside.all() and len(values) == end - begin:
                cells.append(_cells(values))
            else:
                row = np.full(end - begin, "", dtype=object)
                row[at[inside] - begin] = _cells(values)
                cells.append(row.tolist())
        writer.writerows(zip(*cells))
    return len(times)


def _cells(values: np.ndarray) -> list:
    """One column's values as CSV cells."""
    if values.dtype == bool:
        return ["1" if value else "0" for value in values.tolist()]
    if np.issubdtype(values.dtype, np.integer):
        return list(map(str, values.tolist()))
    if np.issubdtype(values.dtype, np.floating):
        return list(map(float.__repr__, values.astype(float).tolist()))
    return [value.hex() if isinstance(value, bytes) else str(value) for value in values.tolist()]
