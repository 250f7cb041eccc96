"""A log file read chunk by chunk: its structure at once, its messages in bounded batches.

:class:`LogFile` reads what a log says about itself (schemas, channels with their signals'
units and descriptions, metadata records, message counts) without decompressing a chunk;
:meth:`LogFile.batches` then walks the chunks in file order, a few megabytes at a time, and
gives per batch the columns asked for (an instance's fields, a time window): memory is bounded
by the batch, not by the run's length.

Inside a chunk the messages are found through the chunk's message index (the MCAP records the
writer puts after every chunk: each message's offset), so no Python runs per message; where a
chunk has no index (or an index that does not match the chunk), the records' framing is walked
instead. The payloads of a channel are then decoded with numpy (:mod:`fuzzyslip.signal_codec`).

A damaged chunk (its CRC, its decompression, its framing or its messages do not hold) is skipped
and named in :attr:`LogFile.losses` with the simulated time span it held; the rest of the file
is read. A file without its summary (a killed run, a copy in progress) is read record by record
up to its last complete chunk. Logs of fuzzyslip 0.1 (JSON channels) are read too.
"""

from __future__ import annotations

import io
import json
import math
import struct
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Metadata, Schema

from .errors import FuzzyslipError
from .signal_codec import TIME_FIELD, ChannelDecoder, DecodeFailure

MAGIC = b"\x89MCAP0\r\n"
# the metadata record of the instances logged through a variable map (written by mcap_log)
VARIABLE_MAP_RECORD = "fuzzyslip.variable_map"
_FRAME = struct.Struct("<BQ")  # opcode, record length
_MESSAGE_HEADER = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<QQQII")  # start and end log time, uncompressed size and CRC, compression's length
_PAYLOAD_START = _FRAME.size + _MESSAGE_HEADER.size
# decompressed chunk bytes gathered before a batch is decoded: the batch's memory bound
BATCH_BYTES = 8 * 1024 * 1024
# a chunk may hold at most this many decompressed bytes (a hostile size field is not allocated)
MAX_CHUNK_BYTES = 256 * 1024 * 1024


# the metadata values that hold JSON: (record, key or None for every key, the type it parses to)
_JSON_VALUES = (
    ("fuzzyslip.scenario", "roles", dict),
    ("fuzzyslip.scenario", "report", dict),
    ("fuzzyslip.scenario", "overrides", list),
    ("fuzzyslip.scenario", "substituted", list),
    ("fuzzyslip.scenario", "start_values", dict),
    ("fuzzyslip.scenario", "order", list),
    ("fuzzyslip.scenario", "steps", dict),
    ("fuzzyslip.scenario", "plant_swapped", bool),
    ("fuzzyslip.fmus", None, dict),
    (VARIABLE_MAP_RECORD, None, dict),
)


class DamagedChunk(Exception):
    """A chunk that cannot be read; the message says why."""


@dataclass
class ChannelInfo:
    """A signal channel of the log: the instance it logs and its fields' descriptions."""

    channel: Channel
    schema: Schema | None
    instance: str
    described: dict  # field -> {"variable", "unit", "description", "type", "shape", ...}
    decoder: ChannelDecoder = field(repr=False)

    def row(self, field_name: str) -> dict:
        """How the field is described (a log of 0.1 describes none: the field is the variable)."""
        return self.described.get(field_name, {"variable": field_name, "unit": "", "description": ""})

    @property
    def fields(self) -> list[str]:
        """The channel's fields, time first."""
        return self.decoder.fields


@dataclass
class _Chunk:
    """One chunk's place in the file and, once read, its records."""

    offset: int  # of the chunk record in the file
    start_ns: int
    end_ns: int
    index_offset: int | None = None  # of its message index records (summary), if known
    index_length: int = 0


class LogFile:
    """The structure of an MCAP log, read without decoding its messages.

    Parameters
    ----------
    path : Path or str
        The log.
    """

    def __init__(self, path: Path | str):
        self.path = Path(path)
        _check_file(self.path)
        self.schemas: dict[int, Schema] = {}
        self.raw_channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict] = {}
        self.message_counts: dict[str, int] | None = None  # instance -> messages, from the summary
        self.losses: list[str] = []  # the damaged parts skipped, in words
        self.complete = False  # the file ends with its footer and summary
        self._chunks: list[_Chunk] | None = None  # from the summary; None: walk the file
        self._read_summary()
        if self._chunks is None:
            self._walk_structure()
        self._check_metadata()
        self.channels = self._signal_channels()
        self._learn_json_fields()

    # -------------------------------------------------------------------- structure
    def _read_summary(self) -> None:
        with open(self.path, "rb") as handle:
            try:
                reader = SeekingReader(handle)
                summary = reader.get_summary()
                metadata = list(reader.iter_metadata()) if summary is not None else []
            except Exception:  # a damaged or missing summary: the mcap library and struct raise their own
                return
        if summary is None or not summary.chunk_indexes:
            return
        self.schemas.update(summary.schemas)
        self.raw_channels.update(summary.channels)
        for record in metadata:
            self.metadata[record.name] = dict(record.metadata)
        self._chunks = [
            _Chunk(
                c.chunk_start_offset,
                c.message_start_time,
                c.message_end_time,
                c.chunk_start_offset + c.chunk_length if c.message_index_length else None,
                c.message_index_length,
            )
            for c in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        ]
        if summary.statistics is not None:
            counts = summary.statistics.channel_message_counts
            self.message_counts = {
                ch.topic[1:]: counts.get(ch.id, 0) for ch in summary.channels.values() if ch.topic.startswith("/")
            }
        self.complete = True

    def _walk_structure(self) -> None:
        """A file without a usable summary: every record in order (the chunks' places and their
        message indexes noted), then each chunk decompressed for the schema and channel records
        inside it."""
        self._chunks = []
        last: _Chunk | None = None
        for offset, opcode, body in self._records():
            if opcode == Opcode.CHUNK:
                try:
                    start, end, _, _, _ = _CHUNK_HEAD.unpack_from(body)
                except struct.error:
                    self.losses.append(f"a damaged chunk at byte {offset}")
                    last = None
                    continue
                last = _Chunk(offset, start, end)
                self._chunks.append(last)
                continue
            if opcode == Opcode.MESSAGE_INDEX and last is not None:
                if last.index_offset is None:
                    last.index_offset = offset
                last.index_length = offset + _FRAME.size + len(body) - last.index_offset
                continue
            last = None
            if opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA):
                self._add(opcode, body)
            elif opcode == Opcode.FOOTER:
                self.complete = True
        readable = []
        with open(self.path, "rb") as handle:
            for chunk in self._chunks:
                try:
                    data, index = self._read_chunk(handle, chunk)
                    _, others = _frame_walk(data, index, set())
                except (DamagedChunk, struct.error) as exc:
                    self._lose(f"a damaged chunk at byte {chunk.offset} ({exc}): {self._span(chunk)} lost")
                    continue
                for kind, record in others:
                    self._add(kind, record)
                readable.append(chunk)
        self._chunks = readable

    def _records(self) -> Iterator[tuple[int, int, bytes]]:
        """``(offset, opcode, body)`` of every top-level record, up to the end or the first
        record the file does not hold whole (a truncated tail)."""
        size = self.path.stat().st_size
        with open(self.path, "rb") as handle:
            handle.seek(len(MAGIC))
            offset = len(MAGIC)
            while offset + _FRAME.size <= size:
                opcode, length = _FRAME.unpack(handle.read(_FRAME.size))
                if offset + _FRAME.size + length > size or length > MAX_CHUNK_BYTES:
                    return  # a truncated tail: the file is incomplete (complete stays False)
                body = handle.read(length)
                yield offset, opcode, body
                offset += _FRAME.size + length

    def _add(self, opcode: int, record) -> None:
        if not isinstance(record, Schema | Channel | Metadata):
            kind: type[Schema | Channel | Metadata] = {
                int(Opcode.SCHEMA): Schema,
                int(Opcode.CHANNEL): Channel,
                int(Opcode.METADATA): Metadata,
            }[int(opcode)]
            try:
                record = kind.read(ReadDataStream(io.BytesIO(record)))
            except Exception as exc:  # the mcap library raises struct, unicode and its own errors
                self.losses.append(f"a damaged {kind.__name__.lower()} record ({type(exc).__name__})")
                return
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.raw_channels[record.id] = record
        else:
            self.metadata[record.name] = dict(record.metadata)

    def _check_metadata(self) -> None:
        """Drop the metadata values a damaged file garbled (JSON that does not parse, or not of its
        shape; times that are no numbers), each named in :attr:`losses`: readers then see them as
        absent, never as an error of theirs."""
        for record, key, shape in _JSON_VALUES:
            values = self.metadata.get(record)
            if not isinstance(values, dict):
                continue
            for name in list(values) if key is None else [key]:
                if name not in values:
                    continue
                try:
                    ok = isinstance(json.loads(values[name]), shape)
                except (ValueError, TypeError):
                    ok = False
                if not ok:
                    del values[name]
                    self._lose(f"the metadata {record}.{name} (damaged)")
        scenario = self.metadata.get("fuzzyslip.scenario")
        if scenario is None:
            return
        for name in ("name", "start_time", "stop_time"):  # what every reader of a run needs
            try:
                ok = name == "name" or math.isfinite(float(scenario[name]))
            except (KeyError, ValueError):
                ok = False
            if name not in scenario or not ok:
                raise FuzzyslipError(f"{self.path}: its fuzzyslip.scenario record is damaged (no valid {name})")

    def _signal_channels(self) -> dict[str, ChannelInfo]:
        """Instance -> its signal channel (``/<instance>``, schema ``fuzzyslip.*`` or JSON of 0.1)."""
        channels = {}
        for channel in self.raw_channels.values():
            schema = self.schemas.get(channel.schema_id)
            if schema is None or not schema.name.startswith("fuzzyslip."):
                continue
            try:
                described = {row["field"]: row for row in json.loads(channel.metadata.get("fuzzyslip.signals", "[]"))}
                decoder = ChannelDecoder(channel.message_encoding, schema)
            except (ValueError, KeyError, TypeError, DecodeFailure) as exc:
                raise FuzzyslipError(f"{self.path}: channel '{channel.topic}' is not readable ({exc})") from None
            channels[channel.topic[1:]] = ChannelInfo(channel, schema, channel.topic[1:], described, decoder)
        return channels

    def source(self, instance: str, variable: str) -> tuple[str, float, float] | None:
        """Where a signal ``instance.variable`` comes from: ``(field, factor, offset)`` of the
        field an instance logged through a variable map holds it in (the scenario's name, the
        FMU's values: ``factor * value + offset``), or else of the channel's own field (factor 1,
        offset 0); None if the log has no such signal. The map comes first: where the FMU has a
        variable of the scenario's name too, the run meant the scenario's."""
        info = self.channels.get(instance)
        if info is None:
            return None
        by_variable = {info.row(f)["variable"]: f for f in info.fields if f != TIME_FIELD}
        try:
            mapped = json.loads(self.metadata.get(VARIABLE_MAP_RECORD, {}).get(instance, "{}")).get(variable)
        except ValueError:
            mapped = None
        if mapped and mapped.get("variable") in by_variable:
            return by_variable[mapped["variable"]], float(mapped["factor"]), float(mapped["offset"])
        if variable in by_variable:
            return by_variable[variable], 1.0, 0.0
        return None

    def _learn_json_fields(self) -> None:
        """The fields of fuzzyslip 0.1's JSON channels, which no schema lists: from their first messages."""
        unknown = [name for name, info in self.channels.items() if not info.fields]
        if unknown:
            for _ in self.batches({name: None for name in unknown}):
                if all(self.channels[name].fields for name in unknown):
                    break

    # -------------------------------------------------------------------- time
    def _time_base(self) -> tuple[int, float] | None:
        """The log time of the run's start [ns] and its simulated start time [s], if the log says."""
        try:
            origin = int(self.metadata["fuzzyslip.log"]["start_log_time_ns"])
            start = float(self.metadata["fuzzyslip.scenario"]["start_time"])
        except (KeyError, ValueError, TypeError):
            return None
        return origin, start

    def sim_time(self, log_time_ns: int) -> float | None:
        """The simulated time [s] of a message log time (from the log's time base), if known."""
        base = self._time_base()
        return base[1] + (log_time_ns - base[0]) / 1e9 if base is not None else None

    def _log_time(self, t: float | None) -> int | None:
        """The log time [ns] the writer gives simulated time ``t`` (its rounding), if known."""
        base = self._time_base()
        if t is None or base is None:
            return None
        return base[0] + int(round((t - base[1]) * 1e9))

    def _span(self, chunk: _Chunk) -> str:
        first, last = self.sim_time(chunk.start_ns), self.sim_time(chunk.end_ns)
        if first is None or last is None:
            return "its messages"
        return f"t = {first:.6g}..{last:.6g} s"

    # -------------------------------------------------------------------- messages
    def batches(
        self, wanted: Mapping[str, list[str] | None], start: float | None = None, stop: float | None = None
    ) -> Iterator[dict[str, dict[str, np.ndarray]]]:
        """Per batch of chunks, instance -> field -> column of the messages in ``[start, stop]``.

        ``wanted``: instance -> the fields to decode (None: all); the time field ``t`` always
        comes along. Chunks that hold no message of the window are not read. Damaged chunks are
        skipped and added to :attr:`losses` (once, however often the file is read).
        """
        channels = {self.channels[name].channel.id: name for name in wanted if name in self.channels}
        # the window in log times, a microsecond wider (the writer rounds to nanoseconds)
        first_ns, last_ns = self._log_time(start), self._log_time(stop)
        first_ns = first_ns - 1000 if first_ns is not None else None
        last_ns = last_ns + 1000 if last_ns is not None else None
        pending: list[tuple[_Chunk, bytes, dict]] = []
        size = 0
        for chunk, data, positions in self._chunk_payloads(channels, first_ns, last_ns):
            pending.append((chunk, data, positions))
            size += len(data)
            if size >= BATCH_BYTES:
                yield from self._decoded(pending, channels, wanted, start, stop)
                pending, size = [], 0
        if pending:
            yield from self._decoded(pending, channels, wanted, start, stop)

    def _chunk_payloads(self, channels: dict, first_ns, last_ns) -> Iterator[tuple[_Chunk, bytes, dict]]:
        """``(chunk, decompressed data, {channel id: (payload offsets, lengths)})`` of every
        readable chunk in the window, in file order."""
        assert self._chunks is not None
        with open(self.path, "rb") as handle:
            for chunk in self._chunks:
                if (first_ns is not None and chunk.end_ns < first_ns) or (
                    last_ns is not None and chunk.start_ns > last_ns
                ):
                    continue
                try:
                    data, index = self._read_chunk(handle, chunk)
                    # (its schema and channel records are known already: the summary's, or the walk's)
                    positions, _ = _frame_walk(data, index, set(channels))
                except (DamagedChunk, struct.error, OSError) as exc:
                    self._lose(f"a damaged chunk at byte {chunk.offset} ({exc}): {self._span(chunk)} lost")
                    continue
                yield chunk, data, positions

    def _read_chunk(self, handle, chunk: _Chunk) -> tuple[bytes, dict | None]:
        handle.seek(chunk.offset)
        opcode, length = _FRAME.unpack(_read_exactly(handle, _FRAME.size))
        if opcode != Opcode.CHUNK or length > MAX_CHUNK_BYTES:
            raise DamagedChunk("no chunk record where the summary places one")
        data = _decompress(_read_exactly(handle, length))
        index = None
        if chunk.index_offset is not None:
            handle.seek(chunk.index_offset)
            index = _message_index(_read_exactly(handle, chunk.index_length))
        return data, index

    def _lose(self, what: str) -> None:
        if what not in self.losses:
            self.losses.append(what)

    def _decoded(self, pending, channels: dict, wanted: Mapping, start, stop) -> Iterator[dict]:
        """One batch's columns (a batch whose messages do not decode is split into its chunks,
        so that only the damaged ones are lost)."""
        try:
            batch = _decode_batch(pending, channels, self.channels, wanted, start, stop)
        except DecodeFailure as exc:
            if len(pending) == 1:
                chunk = pending[0][0]
                self._lose(f"a damaged chunk at byte {chunk.offset} ({exc}): {self._span(chunk)} lost")
                return
            for one in pending:
                yield from self._decoded([one], channels, wanted, start, stop)
            return
        yield batch


def _decode_batch(pending, channels: dict, infos: dict, wanted: Mapping, start, stop) -> dict:
    buffer = np.frombuffer(b"".join(data for _, data, _ in pending), dtype=np.uint8)
    base = 0
    gathered: dict[int, tuple[list, list]] = {cid: ([], []) for cid in channels}
    for _, data, positions in pending:
        for cid, (offsets, lengths) in positions.items():
            if cid in gathered:
                gathered[cid][0].append(offsets + base)
                gathered[cid][1].append(lengths)
        base += len(data)
    batch = {}
    for cid, name in channels.items():
        offsets = np.concatenate(gathered[cid][0]) if gathered[cid][0] else np.zeros(0, dtype=np.int64)
        lengths = np.concatenate(gathered[cid][1]) if gathered[cid][1] else np.zeros(0, dtype=np.int64)
        columns = infos[name].decoder.decode(buffer, offsets, lengths, wanted[name])
        if start is not None or stop is not None:
            t = columns[TIME_FIELD]
            keep = np.ones(len(t), dtype=bool)
            if start is not None:
                keep &= t >= start
            if stop is not None:
                keep &= t <= stop
            if not keep.all():
                columns = {key: values[keep] for key, values in columns.items()}
        batch[name] = columns
    return batch


def _read_exactly(handle, n: int) -> bytes:
    data = handle.read(n)
    if len(data) != n:
        raise DamagedChunk(f"the file ends {n - len(data)} bytes early")
    return data


def _decompress(body: bytes) -> bytes:
    """A chunk record's records, decompressed and checked against its CRC."""
    try:
        _, _, size, crc, name_length = _CHUNK_HEAD.unpack_from(body)
        at = _CHUNK_HEAD.size
        compression = body[at : at + name_length].decode()
        at += name_length
        (length,) = struct.unpack_from("<Q", body, at)
        at += 8
    except (struct.error, UnicodeDecodeError) as exc:
        raise DamagedChunk(f"a damaged chunk header ({exc})") from None
    records = body[at : at + length]
    if len(records) != length or size > MAX_CHUNK_BYTES:
        raise DamagedChunk("its lengths do not match")
    try:
        if compression == "zstd":
            import zstandard

            data = zstandard.ZstdDecompressor().decompress(records, max_output_size=size)
        elif compression == "lz4":
            import lz4.frame  # type: ignore[import-untyped]

            data = lz4.frame.decompress(records)
        elif compression == "":
            data = records
        else:
            raise DamagedChunk(f"compression '{compression[:20]}', which fuzzyslip cannot read")
    except DamagedChunk:
        raise
    except Exception as exc:  # zstandard.ZstdError, lz4's RuntimeError
        raise DamagedChunk(f"it does not decompress: {exc}") from None
    if len(data) != size:
        raise DamagedChunk(f"it decompresses to {len(data)} bytes, not the {size} it declares")
    if crc and zlib.crc32(data) != crc:
        raise DamagedChunk("its CRC does not match")
    return data


def _message_index(block: bytes) -> dict[int, np.ndarray]:
    """Channel id -> the message offsets in the chunk, from its message index records."""
    index, at = {}, 0
    while at + _FRAME.size <= len(block):
        opcode, length = _FRAME.unpack_from(block, at)
        body = at + _FRAME.size
        if opcode == Opcode.MESSAGE_INDEX and length >= 6 and body + length <= len(block):
            channel_id, size = struct.unpack_from("<HI", block, body)
            entries = np.frombuffer(block, dtype="<u8", count=min(size, length - 6) // 8, offset=body + 6)
            index[channel_id] = entries[1::2].astype(np.int64)
        at = body + length
    return index


def _frame_walk(data: bytes, index: dict | None, wanted: set | None = None) -> tuple[dict, list]:
    """The payload positions of the wanted channels' messages in a decompressed chunk
    (``{channel id: (offsets, lengths)}``) and its other records (schemas, channels).

    With a message index, no Python runs per message: the index is checked against the data
    (each offset a message record of that channel, inside the chunk) and the other records are
    read from the gaps the messages leave. Without one, or when it does not hold, every
    record's framing is walked.
    """
    size = len(data)
    if index is not None and wanted is not None:
        checked = _indexed_positions(data, index, wanted)
        if checked is not None:
            return checked
    positions: dict[int, tuple[list, list]] = {}
    others = []
    pos = 0
    frame, header = _FRAME.unpack_from, _MESSAGE_HEADER.unpack_from
    message_opcode = Opcode.MESSAGE
    while pos < size:
        if pos + _FRAME.size > size:
            raise DamagedChunk("a record is cut off at the chunk's end")
        opcode, length = frame(data, pos)
        body = pos + _FRAME.size
        if body + length > size:
            raise DamagedChunk("a record runs past the chunk's end")
        if opcode == message_opcode:
            if length < _MESSAGE_HEADER.size:
                raise DamagedChunk("a message record shorter than its header")
            channel_id = header(data, body)[0]
            if wanted is None or channel_id in wanted:
                offsets, lengths = positions.setdefault(channel_id, ([], []))
                offsets.append(body + _MESSAGE_HEADER.size)
                lengths.append(length - _MESSAGE_HEADER.size)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            others.append((opcode, data[body : body + length]))
        pos = body + length
    return {
        k: (np.asarray(o, dtype=np.int64), np.asarray(n, dtype=np.int64)) for k, (o, n) in positions.items()
    }, others


def _indexed_positions(data: bytes, index: dict, wanted: set) -> tuple[dict, list] | None:
    """:func:`_frame_walk` from the message index, or None if the index does not match the data."""
    raw = np.frombuffer(data, dtype=np.uint8)
    size = len(raw)
    spans, positions = [], {}
    for channel_id, offsets in index.items():
        if not len(offsets):
            continue
        if offsets.min() < 0 or offsets.max() + _PAYLOAD_START > size:
            return None
        if not np.all(raw[offsets] == Opcode.MESSAGE):
            return None
        lengths = _gather(raw, offsets + 1, "<u8").astype(np.int64)
        if np.any(lengths < _MESSAGE_HEADER.size) or np.any(offsets + _FRAME.size + lengths > size):
            return None
        if not np.all(_gather(raw, offsets + _FRAME.size, "<u2") == channel_id):
            return None
        spans.append((offsets, offsets + _FRAME.size + lengths))
        if channel_id in wanted:
            positions[channel_id] = (offsets + _PAYLOAD_START, lengths - _MESSAGE_HEADER.size)
    starts = np.concatenate([s for s, _ in spans]) if spans else np.zeros(0, dtype=np.int64)
    ends = np.concatenate([e for _, e in spans]) if spans else np.zeros(0, dtype=np.int64)
    order = np.argsort(starts, kind="stable")
    starts, ends = starts[order], ends[order]
    if len(starts) and np.any(starts[1:] < ends[:-1]):  # overlapping messages: not this chunk's index
        return None
    # the records between the messages (schemas and channels, typically at a chunk's start)
    gaps_from = np.concatenate([[0], ends])
    gaps_to = np.concatenate([starts, [size]])
    others = []
    for a, b in zip(gaps_from[gaps_from < gaps_to].tolist(), gaps_to[gaps_from < gaps_to].tolist()):
        try:
            _, found = _frame_walk(data[a:b], None, set())
        except DamagedChunk:
            return None
        others += found
    return positions, others


def _gather(raw: np.ndarray, offsets: np.ndarray, dtype: str) -> np.ndarray:
    width = np.dtype(dtype).itemsize
    return raw[offsets[:, None] + np.arange(width)].copy().view(dtype)[:, 0]


def _check_file(path: Path) -> None:
    if not path.exists():
        raise FuzzyslipError(f"{path}: log file not found")
    if path.is_dir():
        raise FuzzyslipError(f"{path}: is a folder, not an MCAP log")
    if not path.is_file():  # a device, a pipe: no log has a summary to seek to
        raise FuzzyslipError(f"{path}: not a regular file, so not an MCAP log")
    with open(path, "rb") as handle:
        if handle.read(8) != MAGIC:
            raise FuzzyslipError(f"{path}: not an MCAP log (it does not start with the MCAP magic bytes)")


__all__ = ["LogFile", "ChannelInfo", "McapError"]
