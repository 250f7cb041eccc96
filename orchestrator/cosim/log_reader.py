"""Reading a log back: whole channels decoded into numpy arrays, incomplete logs flagged.

The mcap library reads the file's structure (summary, chunk indexes, metadata, chunks and
their decompression). Inside a chunk we only walk the record framing (opcode, length) to
find each message's payload, because the library builds a Python object per message
(about 8 us each, 1.2 s for a paper log); the payloads of a channel are then gathered
into one byte matrix and decoded at once (:mod:`fuzzyslip.signal_codec`). A file without
its summary (a killed run, a copy in progress) is streamed record by record up to its
last complete chunk instead. Logs of fuzzyslip 0.1 (JSON channels) are read too.
"""

from __future__ import annotations

import io
import json
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, get_chunk_data_stream

from .errors import FuzzyslipError
from .fmu import NUMPY_TYPES
from .mcap_log import VARIABLE_MAP_RECORD
from .signal_codec import TIME_FIELD, decode_fixed, decode_messages

_FRAME = struct.Struct("<BQ")
_MESSAGE_HEADER = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


@dataclass
class LogData:
    """A log read back: per instance, times and signals; units, descriptions, metadata records.

    ``complete`` is False when the file ends early (a run killed before it could finish
    the log): everything up to the last chunk written is still returned.
    :attr:`incomplete` says in words why the log does not cover the whole run, if it does not.
    """

    metadata: dict
    times: dict  # instance -> np.ndarray of simulated time [s]
    signals: dict  # "instance.variable" -> np.ndarray: (n,), or (n, *shape) for an array; numbers and
    # booleans in their own numpy types, strings and bytes as object arrays
    complete: bool = True
    units: dict = field(default_factory=dict)  # "instance.variable" -> unit ("" if none)
    descriptions: dict = field(default_factory=dict)  # "instance.variable" -> description

    @property
    def incomplete(self) -> str | None:
        """Why the log does not cover the run (``"interrupted at t = 12.835 s of 23 s"``), or None."""
        scenario = self.metadata.get("fuzzyslip.scenario", {})
        stop = _float(scenario.get("stop_time"))
        of = f" of {stop:g} s" if stop is not None else ""
        result = self.metadata.get("fuzzyslip.result")
        covered = max((float(t[-1]) for t in self.times.values() if len(t)), default=None)
        if result is not None and result.get("status") == "completed" and self.complete:
            return None
        if result is None or not self.complete:
            last = f"messages up to t = {covered:g} s{of}" if covered is not None else f"no messages{of}"
            return f"the file ends before the run's end record; {last}"
        status, message = result.get("status", "ended"), result.get("message", "")
        reached = f" at t = {covered:g} s{of}" if covered is not None else of
        if status == "interrupted":
            return f"interrupted{reached}"
        return f"the run {status}{reached}: {message}" if message else f"the run {status}{reached}"


def _float(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _undefined_channel(channel_id: int) -> McapError:
    return McapError(f"a message on channel {channel_id}, which no channel record defines")


class _Scan:
    """Schemas, channels, metadata and each channel's message payload positions in the chunks.

    ``messages=False`` keeps the metadata only: chunks are not decompressed.
    """

    def __init__(self, messages: bool = True):
        self.messages = messages
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict] = {}
        self.pieces: list[bytes] = []
        self.size = 0
        self.payloads: dict = {}  # channel id -> ([offset], [length]) into the joined pieces

    def add_record(self, record) -> None:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
            self.payloads.setdefault(record.id, ([], []))
        elif isinstance(record, Metadata):
            self.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Message) and self.messages:
            offsets, lengths = self._payloads_of(record.channel_id)
            offsets.append(self.size)
            lengths.append(len(record.data))
            self._append(record.data)
        elif isinstance(record, Chunk) and self.messages:
            self.add_chunk(record)

    def _payloads_of(self, channel_id: int) -> tuple[list, list]:
        entry = self.payloads.get(channel_id)
        if entry is None:
            raise _undefined_channel(channel_id)
        return entry

    def _append(self, data: bytes) -> None:
        self.pieces.append(data)
        self.size += len(data)

    def add_chunk(self, chunk: Chunk) -> None:
        stream, size = get_chunk_data_stream(chunk)
        data = stream.read(size)
        base, pos = self.size, 0
        frame, header, payloads = _FRAME.unpack_from, _MESSAGE_HEADER.unpack_from, self.payloads
        message_opcode = Opcode.MESSAGE
        while pos < size:
            opcode, length = frame(data, pos)
            body = pos + _FRAME.size
            if opcode == message_opcode:  # the hot loop: the lookup inline, not through _payloads_of
                channel_id = header(data, body)[0]
                entry = payloads.get(channel_id)
                if entry is None:
                    raise _undefined_channel(channel_id)
                offsets, lengths = entry
                offsets.append(base + body + _MESSAGE_HEADER.size)
                lengths.append(length - _MESSAGE_HEADER.size)
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                record_type = Schema if opcode == Opcode.SCHEMA else Channel
                self.add_record(record_type.read(ReadDataStream(io.BytesIO(data[body : body + length]))))
            pos = body + length
        self._append(data)

    def buffer(self) -> np.ndarray:
        return np.frombuffer(b"".join(self.pieces), dtype=np.uint8)


def _scan(path: Path, messages: bool = True) -> tuple[_Scan, bool]:
    """Everything :func:`read_log` needs from the file (``messages=False``: its metadata
    only), and whether the file ended cleanly."""
    scan = _Scan(messages)
    with open(path, "rb") as handle:
        try:
            reader = SeekingReader(handle)
            summary = reader.get_summary()
        except (McapError, struct.error, ValueError, EOFError):
            summary = None
        if summary is not None and summary.chunk_indexes:
            for schema in summary.schemas.values():
                scan.add_record(schema)
            for channel in summary.channels.values():
                scan.add_record(channel)
            for entry in reader.iter_metadata():
                scan.add_record(entry)
            if not messages:
                return scan, True
            try:
                for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                    handle.seek(index.chunk_start_offset + _FRAME.size)
                    scan.add_chunk(Chunk.read(ReadDataStream(handle)))
            except Exception as exc:  # a damaged chunk in a file whose summary is intact: the mcap
                # library and the decompressors raise their own error types
                raise FuzzyslipError(f"{path}: a damaged MCAP log ({type(exc).__name__}: {exc})") from None
            return scan, True
        handle.seek(0)
        complete, count = False, 0
        try:
            for record in StreamReader(handle, skip_magic=False, emit_chunks=True).records:
                count += 1
                scan.add_record(record)
                complete = complete or isinstance(record, Footer)
        except Exception as exc:  # a truncated tail ends the stream with whatever decoding error it hits
            if count == 0:
                raise FuzzyslipError(f"{path}: not a readable MCAP log ({type(exc).__name__}: {exc})") from None
            complete = False
    return scan, complete


def _channel_columns(scan: _Scan, channel: Channel, buffer: np.ndarray, path: Path) -> dict:
    """Field -> float64 column of one channel's messages."""
    offsets, lengths = (np.asarray(v, dtype=np.int64) for v in scan.payloads.get(channel.id, ([], [])))
    schema = scan.schemas.get(channel.schema_id)
    if channel.message_encoding == "json":  # logs of fuzzyslip 0.1
        rows = [json.loads(buffer[o : o + n].tobytes()) for o, n in zip(offsets, lengths)]
        return {key: np.array([row[key] for row in rows], dtype=float) for key in (rows[0] if rows else {})}
    if channel.message_encoding != "protobuf" or schema is None:
        raise FuzzyslipError(
            f"{path}: channel '{channel.topic}' has encoding '{channel.message_encoding}', "
            f"which fuzzyslip cannot decode"
        )
    if len(offsets) and np.all(lengths == lengths[0]):
        payloads = buffer[offsets[:, None] + np.arange(lengths[0])]
        columns = decode_fixed(schema.name, schema.data, payloads)
        if columns is not None:
            return columns
    return decode_messages(schema, (buffer[o : o + n].tobytes() for o, n in zip(offsets, lengths)))


def read_log(path: Path | str, instances=None) -> LogData:
    """Read an MCAP log written by :class:`~fuzzyslip.mcap_log.McapLogger` (or by fuzzyslip 0.1).

    ``instances``: the instances whose channels to decode (default all), or a callable
    choosing them from the metadata.
    """
    path = Path(path)
    _check_file(path)
    scan, complete = _scan(path)
    meta = scan.metadata
    if "fuzzyslip.scenario" not in meta:
        raise FuzzyslipError(f"{path}: not a fuzzyslip log (no fuzzyslip.scenario metadata)")
    wanted = set(instances(meta) if callable(instances) else instances) if instances is not None else None
    buffer = scan.buffer()
    times, signals, units, descriptions = {}, {}, {}, {}
    for channel in scan.channels.values():
        schema = scan.schemas.get(channel.schema_id)
        if schema is None or not schema.name.startswith("fuzzyslip."):
            continue
        name = channel.topic[1:]
        if wanted is not None and name not in wanted:
            continue
        columns = _channel_columns(scan, channel, buffer, path)
        if TIME_FIELD not in columns:
            continue
        times[name] = columns.pop(TIME_FIELD)
        described = {row["field"]: row for row in json.loads(channel.metadata.get("fuzzyslip.signals", "[]"))}
        for field_name, values in columns.items():
            row = described.get(field_name, {"variable": field_name, "unit": "", "description": ""})
            key = f"{name}.{row['variable']}"
            kind = NUMPY_TYPES.get(row.get("type", "Float64"))
            if kind is not None and kind is not np.float64 and values.dtype != object:  # Int8 logged as sfixed32...
                values = values.astype(kind)
            if len(row.get("shape", ())) > 1:  # an FMI 3.0 matrix: its rows are logged one after another
                values = values.reshape(len(values), *row["shape"])
            signals[key], units[key], descriptions[key] = values, row["unit"], row["description"]
    _add_mapped_signals(meta, signals, units)
    return LogData(meta, times, signals, complete, units, descriptions)


def element_columns(name: str, values: np.ndarray) -> list:
    """``(column name, 1-D column)`` pairs of a logged signal: itself, or for an FMI 3.0 array
    (``(n, *shape)``) one per element, named with FMI's 1-based indices (``x[1]``, ``A[1,2]``)."""
    if values.ndim == 1:
        return [(name, values)]
    return [
        (f"{name}[{','.join(str(i + 1) for i in index)}]", values[(slice(None), *index)])
        for index in np.ndindex(*values.shape[1:])
    ]


def _check_file(path: Path) -> None:
    if not path.exists():
        raise FuzzyslipError(f"{path}: log file not found")
    if path.is_dir():
        raise FuzzyslipError(f"{path}: is a folder, not an MCAP log")
    with open(path, "rb") as handle:
        if handle.read(8) != b"\x89MCAP0\r\n":
            raise FuzzyslipError(f"{path}: not an MCAP log (it does not start with the MCAP magic bytes)")


def _add_mapped_signals(meta: dict, signals: dict, units: dict) -> None:
    """An instance logged through a variable map: its outputs also under the scenario's names and units."""
    for inst, text in meta.get(VARIABLE_MAP_RECORD, {}).items():
        for ours, mapped in json.loads(text).items():
            theirs = signals.get(f"{inst}.{mapped['variable']}")
            if theirs is not None and f"{inst}.{ours}" not in signals:
                signals[f"{inst}.{ours}"] = mapped["factor"] * theirs + mapped["offset"]
                units[f"{inst}.{ours}"] = mapped["unit"]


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
    path = Path(path)
    _check_file(path)
    return _scan(path, messages=False)[0].metadata
