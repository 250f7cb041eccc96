"""Binary signal messages: a protobuf schema per instance, encoded and decoded with numpy.

Every logged instance gets one protobuf message type, ``fuzzyslip.<instance>``, whose
fields are ``double t = 1`` (simulated time [s]) and one field per logged output in
buffer order: a ``double`` for a signal logged exactly, a ``float`` for one logged in
single precision (:data:`PRECISIONS`; which is which is the caller's choice, see
docs/orchestrator.md). Foxglove and any protobuf library decode these messages from the
schema (a serialized ``FileDescriptorSet``, as MCAP's protobuf profile prescribes).

Writing every field, zeros included, in field-number order gives each message the same
bytes layout: a tag, then eight (double) or four (float) little-endian bytes, per field.
The encoder is that layout as a byte template and the positions of the value bytes in
it, so encoding a step is a fancy-indexed numpy copy from the FMU's output buffer (and,
for single-precision fields, one conversion into a preallocated float32 array) and a
``bytes()``: no per-value Python. The decoder reads a whole channel at once: the payloads
gathered into an ``(n, size)`` byte matrix, the tags checked, the value columns viewed as
float64 or float32. Messages of another layout (a tool that omits zero fields, say) are
decoded by a protobuf parser instead (:func:`decode_messages`).
"""

from __future__ import annotations

import json
import keyword
import re
import struct
from dataclasses import dataclass

import numpy as np
from google.protobuf import descriptor_pb2

from .errors import FuzzyslipError

TIME_FIELD = "t"
PRECISIONS = ("single", "double")
_DOUBLE = struct.Struct("<d")
_FIELD_TYPE = {
    "double": descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
    "single": descriptor_pb2.FieldDescriptorProto.TYPE_FLOAT,
}
_PRECISION_OF_TYPE = {kind: precision for precision, kind in _FIELD_TYPE.items()}
# protobuf wire type and value bytes of each precision
_WIRE = {"double": (1, 8), "single": (5, 4)}


@dataclass(frozen=True)
class Signal:
    """One logged variable: its name in the FMU, unit and description (from the modelDescription)."""

    name: str
    unit: str = ""
    description: str = ""
    precision: str = "double"
    aliases: tuple = ()  # other names of the same variable (FMI 3.0 <Alias>, FMI 2.0 a shared value reference)


def varint(value: int) -> bytes:
    """Protobuf's base-128 varint of a non-negative integer."""
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _tag(number: int, precision: str) -> bytes:
    return varint(number << 3 | _WIRE[precision][0])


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
        The logged outputs, in the order of the values passed to :meth:`encode`.
    """

    PACKAGE = "fuzzyslip"

    def __init__(self, instance: str, signals):
        self.instance = instance
        self.signals = list(signals)
        for signal in self.signals:
            if signal.precision not in PRECISIONS:
                raise ValueError(f"signal {signal.name}: precision {signal.precision!r} is not one of {PRECISIONS}")
        self.fields = [TIME_FIELD] + field_names(s.name for s in self.signals)
        self.precisions = ["double"] + [s.precision for s in self.signals]
        self.schema_name = f"{self.PACKAGE}.{identifier(instance)}"
        self.schema_data = self._file_descriptor_set()
        self.layout = FixedLayout(zip(range(1, len(self.fields) + 1), self.precisions))
        self._message = bytearray(self.layout.template)
        self._message_bytes = np.frombuffer(self._message, dtype=np.uint8)
        self._time_offset = self.layout.value_offsets[0]
        # the exact signals: where each byte of theirs in the output buffer goes in the message
        exact = [i for i, s in enumerate(self.signals) if s.precision == "double"]
        self._exact_source = (np.asarray(exact, dtype=np.intp)[:, None] * 8 + np.arange(8)).ravel()
        self._exact_bytes = self.layout.field_bytes([1 + i for i in exact])
        # the single-precision ones: their buffer indices, a float32 array they are converted
        # into, and where its bytes go in the message
        single = [i for i, s in enumerate(self.signals) if s.precision == "single"]
        self._single_index = np.asarray(single, dtype=np.intp)
        self._single = np.zeros(len(single), dtype="<f4")
        self._single_as_bytes = self._single.view(np.uint8)
        self._single_bytes = self.layout.field_bytes([1 + i for i in single])
        self._all_exact = not single
        # the buffer last encoded and its views (viewed again only when another buffer comes)
        self._source: object = None
        self._source_values = np.empty(0)
        self._source_bytes = self._source_values.view(np.uint8)

    def _file_descriptor_set(self) -> bytes:
        fds = descriptor_pb2.FileDescriptorSet()
        proto = fds.file.add(name=f"{self.schema_name.replace('.', '/')}.proto", package=self.PACKAGE, syntax="proto3")
        message = proto.message_type.add(name=self.schema_name.split(".", 1)[1])
        for number, (name, precision) in enumerate(zip(self.fields, self.precisions), 1):
            message.field.add(
                name=name,
                number=number,
                type=_FIELD_TYPE[precision],
                label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL,
                json_name=name,
            )
        return fds.SerializeToString()

    def channel_metadata(self) -> dict:
        """Channel metadata: per field the FMI variable, its unit, description, precision and
        alias names (JSON)."""
        rows: list[dict] = [
            {
                "field": TIME_FIELD,
                "variable": TIME_FIELD,
                "unit": "s",
                "description": "simulated time",
                "precision": "double",
            }
        ]
        rows += [
            {
                "field": f,
                "variable": s.name,
                "unit": s.unit,
                "description": s.description,
                "precision": s.precision,
                "aliases": list(s.aliases),
            }
            for f, s in zip(self.fields[1:], self.signals)
        ]
        return {"fuzzyslip.signals": json.dumps(rows)}

    def encode(self, t: float, values) -> bytes:
        """The message for simulated time ``t`` and the outputs ``values`` (a float64 buffer or sequence).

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
        return bytes(self._message)


class FixedLayout:
    """The bytes of a message that writes every one of the given fields, in order.

    ``fields``: ``(number, precision)`` pairs, precision ``"double"`` or ``"single"``.
    """

    def __init__(self, fields):
        fields = list(fields)
        self.precisions = [precision for _, precision in fields]
        tags = [_tag(number, precision) for number, precision in fields]
        widths = [_WIRE[precision][1] for precision in self.precisions]
        self.template = b"".join(tag + bytes(width) for tag, width in zip(tags, widths))
        self.size = len(self.template)
        self.value_offsets, self.tag_spans = [], []
        offset = 0
        for tag, width in zip(tags, widths):
            self.tag_spans.append((offset, tag))
            offset += len(tag)
            self.value_offsets.append(offset)
            offset += width
        self._widths = widths

    def field_bytes(self, positions) -> np.ndarray:
        """The positions in a message of the value bytes of the fields at ``positions``, field by field."""
        spans = [np.arange(self.value_offsets[i], self.value_offsets[i] + self._widths[i]) for i in positions]
        return np.concatenate(spans) if spans else np.zeros(0, dtype=np.intp)

    def decode(self, payloads: np.ndarray) -> list[np.ndarray] | None:
        """``(n, size)`` uint8 payloads -> one float64 column per field, or None if not this layout."""
        expected = np.frombuffer(self.template, dtype=np.uint8)
        tag_columns = np.concatenate([np.arange(o, o + len(t)) for o, t in self.tag_spans])
        if not np.array_equal(
            payloads[:, tag_columns], np.broadcast_to(expected[tag_columns], (len(payloads), tag_columns.size))
        ):
            return None
        columns = []
        for i, precision in enumerate(self.precisions):
            raw = np.ascontiguousarray(payloads[:, self.field_bytes([i])])
            columns.append(raw.view("<f8")[:, 0] if precision == "double" else raw.view("<f4")[:, 0].astype(float))
        return columns


def schema_fields(schema_name: str, schema_data: bytes) -> list[tuple[str, int, int]] | None:
    """``(name, number, type)`` of the message ``schema_name`` in a FileDescriptorSet, or None."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    for proto in fds.file:
        for message in proto.message_type:
            full = f"{proto.package}.{message.name}" if proto.package else message.name
            if full == schema_name:
                return [(f.name, f.number, f.type) for f in message.field]
    return None


def decode_fixed(schema_name: str, schema_data: bytes, payloads: np.ndarray) -> dict | None:
    """Whole-channel decode of fixed-layout messages: field name -> float64 column, or None.

    None when the schema has fields other than doubles and floats or a payload has another
    layout; the caller then uses :func:`decode_messages`.
    """
    fields = schema_fields(schema_name, schema_data)
    if not fields or any(kind not in _PRECISION_OF_TYPE for _, _, kind in fields):
        return None
    fields = sorted(fields, key=lambda f: f[1])
    layout = FixedLayout((number, _PRECISION_OF_TYPE[kind]) for _, number, kind in fields)
    if payloads.ndim != 2 or payloads.shape[1] != layout.size:
        return None
    columns = layout.decode(payloads)
    if columns is None:
        return None
    return dict(zip((name for name, _, _ in fields), columns))


def decode_messages(schema, messages) -> dict:
    """Decode protobuf messages one by one with mcap-protobuf-support: field -> float64 column."""
    from mcap_protobuf.decoder import DecoderFactory

    decoder = DecoderFactory().decoder_for("protobuf", schema)
    if decoder is None:
        raise FuzzyslipError(f"schema '{schema.name}': not a protobuf schema (encoding '{schema.encoding}')")
    decoded = [decoder(data) for data in messages]
    if not decoded:
        return {}
    names = [f.name for f in decoded[0].DESCRIPTOR.fields]
    return {name: np.array([getattr(m, name) for m in decoded], dtype=float) for name in names}
