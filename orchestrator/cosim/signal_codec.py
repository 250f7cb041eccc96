"""Binary signal messages: a protobuf schema per instance, encoded and decoded with numpy.

Every logged instance gets one protobuf message type, ``fuzzyslip.<instance>``, whose
fields are ``double t = 1`` (simulated time [s]) and one field per logged output in
signal order, typed after the FMI variable (:data:`FIELD_TYPES`): a ``double`` for a 64-bit
float logged exactly, a ``float`` for one logged in single precision (:data:`PRECISIONS`;
which is which is the caller's choice, see docs/orchestrator.md) and for FMI 3.0 Float32,
``sfixed32``/``fixed32``/``sfixed64``/``fixed64`` for the integer types and Enumerations,
``bool``, ``string`` and ``bytes``; an FMI 3.0 array is a repeated field (packed for
numbers and booleans) of its elements in row-major order, its shape in the channel
metadata. Foxglove and any protobuf library decode these messages from the schema (a
serialized ``FileDescriptorSet``, as MCAP's protobuf profile prescribes).

Writing every field, zeros included, in field-number order gives each message the same
bytes layout wherever no string or bytes field is logged: a tag (and for a packed array its
length), then the value bytes, per field; strings and bytes follow after all the others. The
encoder is that layout as a byte template and the positions of the value bytes in it, so
encoding a step is a fancy-indexed numpy copy from the FMU's Float64 output buffer (and, for
single-precision fields, one conversion into a preallocated float32 array), an assignment
per other-typed output into a numpy view of its bytes, and a ``bytes()``: no per-value Python
for the Float64 outputs. The decoder (:class:`ChannelDecoder`, through :meth:`FixedLayout.decode`)
reads a batch of a channel's messages at once: every tag checked, the bytes of the fields asked
for gathered from the batch's buffer and viewed as their types. Messages of another layout (a
tool that omits zero fields, say, or any channel with strings) are decoded by a protobuf parser
instead (:func:`decode_messages`).
"""

from __future__ import annotations

import json
import keyword
import math
import re
import struct
from dataclasses import dataclass

import numpy as np
from google.protobuf import descriptor_pb2

from .errors import FuzzyslipError
from .log_options import PRECISIONS

TIME_FIELD = "t"
_DOUBLE = struct.Struct("<d")
_PROTO = descriptor_pb2.FieldDescriptorProto
# the protobuf field type of each kind of FMI value (FMI 2.0 Real and Integer are Float64 and Int32)
FIELD_TYPES = {
    "Float64": _PROTO.TYPE_DOUBLE,
    "Float32": _PROTO.TYPE_FLOAT,
    **dict.fromkeys(("Int8", "Int16", "Int32"), _PROTO.TYPE_SFIXED32),
    **dict.fromkeys(("UInt8", "UInt16", "UInt32"), _PROTO.TYPE_FIXED32),
    "Int64": _PROTO.TYPE_SFIXED64,
    "Enumeration": _PROTO.TYPE_SFIXED64,
    "UInt64": _PROTO.TYPE_FIXED64,
    "Boolean": _PROTO.TYPE_BOOL,
    "String": _PROTO.TYPE_STRING,
    "Binary": _PROTO.TYPE_BYTES,
}
FMI3_INTEGERS = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
# the numpy type of each kind of FMI value, as read back (and as fmpy's typed getters give it)
NUMPY_TYPES = {
    "Float64": np.float64,
    "Float32": np.float32,
    **{kind: getattr(np, kind.lower()) for kind in FMI3_INTEGERS},
    "Enumeration": np.int64,
    "Boolean": np.bool_,
}
# a fixed-width field type's wire type, bytes per value and numpy type
_FIXED = {
    _PROTO.TYPE_DOUBLE: (1, 8, "<f8"),
    _PROTO.TYPE_FLOAT: (5, 4, "<f4"),
    _PROTO.TYPE_SFIXED32: (5, 4, "<i4"),
    _PROTO.TYPE_FIXED32: (5, 4, "<u4"),
    _PROTO.TYPE_SFIXED64: (1, 8, "<i8"),
    _PROTO.TYPE_FIXED64: (1, 8, "<u8"),
    _PROTO.TYPE_BOOL: (0, 1, "u1"),  # a varint, always one byte (0 or 1)
}
_LENGTH_DELIMITED = 2


@dataclass(frozen=True)
class Signal:
    """One logged variable: its name in the FMU, unit and description (from the modelDescription),
    the kind of its values (``type``, FMI 3.0 names: ``Float64``, ``Int32``, ``Boolean``,
    ``String``, ``Enumeration``...), its shape (an FMI 3.0 array's dimensions; empty for a scalar)
    and, for an Enumeration, its items as ``(value, name)`` pairs. ``precision`` applies to
    Float64 signals only."""

    name: str
    unit: str = ""
    description: str = ""
    precision: str = "double"
    aliases: tuple = ()  # other names of the same variable (FMI 3.0 <Alias>, FMI 2.0 a shared value reference)
    type: str = "Float64"
    shape: tuple = ()
    items: tuple = ()

    @property
    def fast(self) -> bool:
        """A Float64 scalar: taken from the master's float64 output buffer."""
        return self.type == "Float64" and not self.shape

    @property
    def field_type(self) -> int:
        if self.type == "Float64" and self.precision == "single":
            return _PROTO.TYPE_FLOAT
        return FIELD_TYPES[self.type]

    @property
    def count(self) -> int:
        """The number of values: an array's elements, else 1."""
        return math.prod(self.shape)


def varint(value: int) -> bytes:
    """Protobuf's base-128 varint of a non-negative integer."""
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _tag(number: int, wire: int) -> bytes:
    return varint(number << 3 | wire)


def identifier(name: str) -> str:
    """``name`` as a protobuf identifier: ``der(x)`` -> ``der_x_``, ``a.b[1]`` -> ``a_b_1_``."""
    base = re.sub(r"\W", "_", name, flags=re.ASCII)
    if not base or not (base[0].isalpha() or base[0] == "_") or keyword.iskeyword(base):
        base = "v_" + base
    return base


def field_names(variables) -> list[str]:
    """Protobuf field names for FMI variable names: identifiers, unique, never ``t`` (a clash gets a suffix)."""
    taken = {TIME_FIELD}
    names = []
    for variable in variables:
        base = identifier(variable)
        name, suffix = base, 1
        while name in taken:
            suffix += 1
            name = f"{base}_{suffix}"
        taken.add(name)
        names.append(name)
    return names


class SignalCodec:
    """The schema, encoder and fixed-layout decoder of one instance's signal channel.

    Parameters
    ----------
    instance : str
        Instance name; the message type is ``fuzzyslip.<instance>``.
    signals : sequence of Signal
        The logged outputs: the Float64 scalars (:attr:`Signal.fast`) in the order of the
        float64 buffer passed to :meth:`encode`, the others in the order of its ``typed`` values.
    """

    PACKAGE = "fuzzyslip"

    def __init__(self, instance: str, signals):
        self.instance = instance
        self.signals = list(signals)
        for signal in self.signals:
            if signal.type not in FIELD_TYPES:
                raise ValueError(f"signal {signal.name}: type {signal.type!r} cannot be logged")
            if signal.precision not in PRECISIONS:
                raise ValueError(f"signal {signal.name}: precision {signal.precision!r} is not one of {PRECISIONS}")
        self.fields = [TIME_FIELD] + field_names(s.name for s in self.signals)
        self.field_types = [_PROTO.TYPE_DOUBLE] + [s.field_type for s in self.signals]
        self.schema_name = f"{self.PACKAGE}.{identifier(instance)}"
        self.schema_data = self._file_descriptor_set()
        # the fixed-width fields (time first) make the template; strings and bytes follow it
        counts = [None] + [s.count if s.shape else None for s in self.signals]
        fixed = [i for i, kind in enumerate(self.field_types) if kind in _FIXED]
        self.layout = FixedLayout((i + 1, self.field_types[i], counts[i]) for i in fixed)
        position = {field: k for k, field in enumerate(fixed)}  # field index -> layout position
        self._message = bytearray(self.layout.template)
        self._message_bytes = np.frombuffer(self._message, dtype=np.uint8)
        self._time_offset = self.layout.value_offsets[0]
        fast = [i for i, s in enumerate(self.signals) if s.fast]
        # the exact fast signals: where each byte of theirs in the output buffer goes in the message
        exact = [k for k, i in enumerate(fast) if self.signals[i].precision == "double"]
        self._exact_source = (np.asarray(exact, dtype=np.intp)[:, None] * 8 + np.arange(8)).ravel()
        self._exact_bytes = self.layout.field_bytes([position[1 + fast[k]] for k in exact])
        # the single-precision ones: their buffer indices, a float32 array they are converted
        # into, and where its bytes go in the message
        single = [k for k, i in enumerate(fast) if self.signals[i].precision == "single"]
        self._single_index = np.asarray(single, dtype=np.intp)
        self._single = np.zeros(len(single), dtype="<f4")
        self._single_as_bytes = self._single.view(np.uint8)
        self._single_bytes = self.layout.field_bytes([position[1 + fast[k]] for k in single])
        self._all_exact = not single
        # a message as a numpy record of the time and the fast signals' values at their offsets
        # (the tags between them untouched): encode_rows fills a column per field
        self._fast_names = [f"v{k}" for k in range(len(fast))]
        formats = ["<f8" if self.signals[i].precision == "double" else "<f4" for i in fast]
        self._row_dtype = np.dtype(
            {
                "names": ["t", *self._fast_names],
                "formats": ["<f8", *formats],
                "offsets": [self._time_offset] + [self.layout.value_offsets[position[1 + i]] for i in fast],
                "itemsize": self.layout.size,
            }
        )
        self._fast_dtype = np.dtype(list(zip(self._fast_names, formats)))
        # the other signals, in the order of the typed values: a numpy view of their value bytes
        # in the message (fixed width), or the tag of their length-delimited field (strings, bytes)
        self._typed_fixed: list[tuple[int, np.ndarray, bool]] = []
        self._typed_variable: list[tuple[int, bytes, bool]] = []
        typed = [i for i, s in enumerate(self.signals) if not s.fast]
        for k, i in enumerate(typed):
            signal, field = self.signals[i], 1 + i
            if field in position:
                dtype = _FIXED[self.field_types[field]][2]
                view = np.frombuffer(
                    self._message, dtype=dtype, count=signal.count, offset=self.layout.value_offsets[position[field]]
                )
                self._typed_fixed.append((k, view, bool(signal.shape)))
            else:
                self._typed_variable.append((k, _tag(field + 1, _LENGTH_DELIMITED), bool(signal.shape)))
        self.has_typed = bool(typed)
        # the buffer last encoded and its views (viewed again only when another buffer comes)
        self._source: object = None
        self._source_values = np.empty(0)
        self._source_bytes = self._source_values.view(np.uint8)

    def _file_descriptor_set(self) -> bytes:
        fds = descriptor_pb2.FileDescriptorSet()
        proto = fds.file.add(name=f"{self.schema_name.replace('.', '/')}.proto", package=self.PACKAGE, syntax="proto3")
        message = proto.message_type.add(name=self.schema_name.split(".", 1)[1])
        repeated = [False] + [bool(s.shape) for s in self.signals]
        for number, (name, kind, many) in enumerate(zip(self.fields, self.field_types, repeated), 1):
            message.field.add(
                name=name,
                number=number,
                type=kind,
                label=_PROTO.LABEL_REPEATED if many else _PROTO.LABEL_OPTIONAL,
                json_name=name,
            )
        return fds.SerializeToString()

    def channel_metadata(self) -> dict:
        """Channel metadata: per field the FMI variable, its unit, description, type, precision
        (``exact`` for all but floats), shape, alias names and enumeration items (JSON)."""
        rows: list[dict] = [
            {
                "field": TIME_FIELD,
                "variable": TIME_FIELD,
                "unit": "s",
                "description": "simulated time",
                "type": "Float64",
                "precision": "double",
            }
        ]
        for f, s in zip(self.fields[1:], self.signals):
            row = {
                "field": f,
                "variable": s.name,
                "unit": s.unit,
                "description": s.description,
                "type": s.type,
                "precision": "single" if s.field_type == _PROTO.TYPE_FLOAT else "double" if s.fast else "exact",
                "aliases": list(s.aliases),
            }
            if s.shape:
                row["shape"] = list(s.shape)
            if s.items:
                row["items"] = {str(value): name for value, name in s.items}
            rows.append(row)
        return {"fuzzyslip.signals": json.dumps(rows)}

    def encode(self, t: float, values, typed=None) -> bytes:
        """The message for simulated time ``t``, the Float64 outputs ``values`` (a float64 buffer or
        sequence) and the other outputs ``typed`` (their values in signal order, arrays flat).

        A buffer (the master's memoryview of an FMU's output array) is viewed once and then
        copied into the template with one fancy-indexed assignment per step (plus the
        conversion of the single-precision signals into their float32 array).
        """
        if values is not self._source:
            self._source = values
            try:
                self._source_values = np.frombuffer(values, dtype="<f8")
            except TypeError:  # a plain sequence: no buffer to keep a view of
                self._source = None
                self._source_values = np.asarray(values, dtype="<f8")
            self._source_bytes = self._source_values.view(np.uint8)
        _DOUBLE.pack_into(self._message, self._time_offset, t)
        message = self._message_bytes
        if self._all_exact:
            message[self._exact_bytes] = self._source_bytes
        else:
            message[self._exact_bytes] = self._source_bytes[self._exact_source]
            self._single[:] = self._source_values[self._single_index]
            message[self._single_bytes] = self._single_as_bytes
        if not self.has_typed:
            return bytes(self._message)
        for k, view, many in self._typed_fixed:
            view[:] = typed[k] if many else (typed[k],)
        if not self._typed_variable:
            return bytes(self._message)
        parts = [bytes(self._message)]
        for k, tag, many in self._typed_variable:
            for value in typed[k] if many else (typed[k],):
                data = value.encode("utf-8") if isinstance(value, str) else bytes(value)
                parts += (tag, varint(len(data)), data)
        return b"".join(parts)

    def encode_rows(self, times, rows: np.ndarray) -> list[bytes]:
        """The messages of many points at once: simulated times ``times`` and an ``(n, m)``
        float64 array of the Float64 outputs, a row per point (an instance that logs only
        Float64 scalars); the same bytes as :meth:`encode` of each row."""
        from numpy.lib.recfunctions import unstructured_to_structured  # (not needed to read a log)

        if self.has_typed:
            raise ValueError(f"instance {self.instance}: encode_rows takes Float64 scalars only")
        n = len(rows)
        if not n:
            return []
        messages = np.empty(n, dtype=self._row_dtype)
        messages.view(np.uint8).reshape(n, self.layout.size)[:] = np.frombuffer(self.layout.template, dtype=np.uint8)
        messages["t"] = times
        if self._fast_names:  # a float32 field rounds as encode's conversion does
            messages[self._fast_names] = unstructured_to_structured(rows, dtype=self._fast_dtype)
        data, size = messages.tobytes(), self.layout.size
        return [data[i : i + size] for i in range(0, n * size, size)]


class FixedLayout:
    """The bytes of a message that writes every one of the given fixed-width fields, in order.

    ``fields``: ``(number, protobuf type, count)`` triples, count None for a scalar field and
    the number of elements for a packed repeated one.
    """

    def __init__(self, fields):
        fields = list(fields)
        self.types = [kind for _, kind, _ in fields]
        self.counts = [count for _, _, count in fields]
        self._widths = [_FIXED[kind][1] * (count or 1) for _, kind, count in fields]
        prefixes = [
            _tag(number, _FIXED[kind][0])
            if count is None
            else _tag(number, _LENGTH_DELIMITED) + varint(_FIXED[kind][1] * count)
            for number, kind, count in fields
        ]
        self.template = b"".join(prefix + bytes(width) for prefix, width in zip(prefixes, self._widths))
        self.size = len(self.template)
        self.value_offsets, self.tag_spans = [], []
        offset = 0
        for prefix, width in zip(prefixes, self._widths):
            self.tag_spans.append((offset, prefix))
            offset += len(prefix)
            self.value_offsets.append(offset)
            offset += width
        # where the tags (and packed lengths) stand in a message, and their bytes: what decode checks
        self._tag_columns = np.concatenate([np.arange(o, o + len(t)) for o, t in self.tag_spans] or [np.zeros(0, int)])
        self._tag_bytes = np.frombuffer(self.template, dtype=np.uint8)[self._tag_columns]

    def field_bytes(self, positions) -> np.ndarray:
        """The positions in a message of the value bytes of the fields at ``positions``, field by field."""
        spans = [np.arange(self.value_offsets[i], self.value_offsets[i] + self._widths[i]) for i in positions]
        return np.concatenate(spans) if spans else np.zeros(0, dtype=np.intp)

    def decode(self, buffer: np.ndarray, offsets: np.ndarray, which=None) -> list[np.ndarray] | None:
        """The messages at ``offsets`` in ``buffer`` (uint8) -> the columns of the fields at
        positions ``which`` (default all): ``(n,)``, or ``(n, count)`` for a repeated field; floats
        as float64, the others in their own types. None if a message is not of this layout (every
        tag is checked, whichever fields are asked for)."""
        tags = offsets[:, None] + self._tag_columns
        if not np.array_equal(buffer[tags], np.broadcast_to(self._tag_bytes, tags.shape)):
            return None
        columns = []
        for i in range(len(self.types)) if which is None else which:
            kind, count = self.types[i], self.counts[i]
            raw = buffer[offsets[:, None] + self.field_bytes([i])]
            if kind == _PROTO.TYPE_BOOL:
                if raw.size and raw.max() > 1:  # a longer varint: not this layout
                    return None
                values = raw.astype(bool)
            else:
                values = raw.view(_FIXED[kind][2])
                values = values.astype(float) if kind == _PROTO.TYPE_FLOAT else values
            columns.append(values[:, 0] if count is None else values)
        return columns


def schema_fields(schema_name: str, schema_data: bytes) -> list[tuple[str, int, int, bool]] | None:
    """``(name, number, type, repeated)`` of the message ``schema_name`` in a FileDescriptorSet, or None."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    for proto in fds.file:
        for message in proto.message_type:
            full = f"{proto.package}.{message.name}" if proto.package else message.name
            if full == schema_name:
                return [(f.name, f.number, f.type, f.label == _PROTO.LABEL_REPEATED) for f in message.field]
    return None


def _repeated_counts(fields, payload: bytes) -> list | None:
    """Per field, None for a scalar or the element count of a packed repeated field, as the
    message ``payload`` writes them (every field in order), or None if it does not."""
    counts: list[int | None] = []
    position = 0
    for _, number, kind, repeated in fields:
        wire, width, _ = _FIXED[kind]
        tag = _tag(number, _LENGTH_DELIMITED if repeated else wire)
        if payload[position : position + len(tag)] != tag:
            return None
        position += len(tag)
        if not repeated:
            counts.append(None)
            position += width
            continue
        length, shift = 0, 0
        while position < len(payload):
            byte = payload[position]
            length |= (byte & 0x7F) << shift
            position, shift = position + 1, shift + 7
            if byte < 0x80:
                break
        if length % width:
            return None
        counts.append(length // width)
        position += length
    return counts


def decode_messages(schema, messages) -> dict:
    """Decode protobuf messages one by one with mcap-protobuf-support: field -> column (numbers
    and booleans in numpy types, strings and bytes as object arrays; repeated fields ``(n, count)``)."""
    from mcap_protobuf.decoder import DecoderFactory

    decoder = DecoderFactory().decoder_for("protobuf", schema)
    if decoder is None:
        raise FuzzyslipError(f"schema '{schema.name}': not a protobuf schema (encoding '{schema.encoding}')")
    decoded = [decoder(data) for data in messages]
    if not decoded:
        return {}
    columns = {}
    for descriptor in decoded[0].DESCRIPTOR.fields:
        name, kind = descriptor.name, descriptor.type
        dtype = object if kind not in _FIXED else bool if kind == _PROTO.TYPE_BOOL else _FIXED[kind][2]
        dtype = float if kind == _PROTO.TYPE_FLOAT else dtype
        if descriptor.is_repeated:
            rows = [list(getattr(m, name)) for m in decoded]
            column = np.empty((len(rows), len(rows[0])), dtype=dtype)
            column[:] = rows
        else:
            column = np.array([getattr(m, name) for m in decoded], dtype=dtype)
        columns[name] = column
    return columns


class DecodeFailure(Exception):
    """Messages that do not decode with their channel's schema (damaged bytes, another writer's
    mistake); the message says what failed."""


class ChannelDecoder:
    """The decoder of one channel's messages, batch by batch: field -> column.

    Messages in the fixed layout of :class:`SignalCodec` are decoded with numpy from the payload
    positions in a batch's buffer (only the fields asked for are gathered, after every tag of the
    layout has been checked); any other protobuf message through :func:`decode_messages`; the JSON
    messages of fuzzyslip 0.1 through ``json``.

    Parameters
    ----------
    encoding : str
        The channel's message encoding (``protobuf`` or ``json``).
    schema : mcap.records.Schema or None
        Its schema (a FileDescriptorSet for protobuf).
    """

    def __init__(self, encoding: str, schema):
        self.encoding, self.schema = encoding, schema
        self._layout: FixedLayout | None = None
        self._layout_tried = False
        if encoding == "json":
            self.fields: list[str] = []  # known once a message is decoded
            self._described: list | None = None
            return
        if encoding != "protobuf" or schema is None:
            raise DecodeFailure(f"encoding '{encoding}', which fuzzyslip cannot decode")
        try:
            described = schema_fields(schema.name, schema.data)
        except Exception as exc:  # protobuf's DecodeError on a damaged FileDescriptorSet
            raise DecodeFailure(f"its schema does not parse: {type(exc).__name__}") from None
        if described is None:
            raise DecodeFailure(f"its schema does not define the message '{schema.name}'")
        self._described = sorted(described, key=lambda f: f[1])
        self.fields = [name for name, _, _, _ in self._described]

    def decode(self, buffer: np.ndarray, offsets: np.ndarray, lengths: np.ndarray, wanted=None) -> dict:
        """Field -> column of the messages at ``offsets`` (lengths ``lengths``) in ``buffer``
        (uint8); ``wanted``: the fields to return besides the time (None: all)."""
        if self.encoding == "json":
            return self._decode_json(buffer, offsets, lengths, wanted)
        names = self.fields if wanted is None else [TIME_FIELD, *(f for f in wanted if f != TIME_FIELD)]
        unknown = [name for name in names if name not in self.fields]
        if unknown:
            raise KeyError(f"no field {unknown[0]!r} in schema '{self.schema.name}'")
        if not len(offsets):
            return {name: np.zeros(0) for name in names}
        layout = self._fixed_layout(buffer, offsets, lengths)
        if layout is not None and np.all(lengths == layout.size):
            fixed = layout.decode(buffer, offsets, [self.fields.index(name) for name in names])
            if fixed is not None:
                return dict(zip(names, fixed))
        payloads = (buffer[o : o + n].tobytes() for o, n in zip(offsets.tolist(), lengths.tolist()))
        try:
            columns = decode_messages(self.schema, payloads)
        except Exception as exc:  # protobuf's DecodeError, ragged repeated fields
            raise DecodeFailure(f"{type(exc).__name__}: {exc}"[:200]) from None
        return {name: columns[name] for name in names}

    def _fixed_layout(self, buffer, offsets, lengths) -> FixedLayout | None:
        if self._layout_tried:
            return self._layout
        self._layout_tried = True
        if self._described and all(kind in _FIXED for _, _, kind, _ in self._described):
            first = buffer[int(offsets[0]) : int(offsets[0]) + int(lengths[0])].tobytes()
            counts = _repeated_counts(self._described, first)
            if counts is not None:
                self._layout = FixedLayout(
                    (number, kind, count) for (_, number, kind, _), count in zip(self._described, counts)
                )
        return self._layout

    def _decode_json(self, buffer, offsets, lengths, wanted) -> dict:
        try:
            rows = [json.loads(buffer[o : o + n].tobytes()) for o, n in zip(offsets.tolist(), lengths.tolist())]
            if rows and not self.fields:
                self.fields = list(rows[0])
            names = self.fields if wanted is None else [TIME_FIELD, *(f for f in wanted if f != TIME_FIELD)]
            return {key: np.array([row[key] for row in rows], dtype=float) for key in names}
        except (ValueError, KeyError, TypeError) as exc:
            raise DecodeFailure(f"a JSON message that does not decode ({type(exc).__name__})") from None
