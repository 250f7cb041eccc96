"""Binary signal messages: a protobuf schema per instance, encoded and decoded with numpy.

Every logged instance gets one protobuf message type, ``fuzzyslip.<instance>``, whose
fields are ``double t = 1`` (simulated time [s]) and one ``double`` per logged output in
buffer order. Foxglove and any protobuf library decode these messages from the schema
(a serialized ``FileDescriptorSet``, as MCAP's protobuf profile prescribes).

Writing every field, zeros included, in field-number order gives each message the same
bytes layout: a tag, then eight little-endian bytes, per field. The encoder is that
layout as a byte template and the positions of the value bytes in it, so encoding a step
is one fancy-indexed numpy copy from the FMU's output buffer and a ``bytes()`` (no
per-value Python). The decoder reads a whole channel at once: the payloads gathered into
an ``(n, size)`` byte matrix, the tags checked, the value columns viewed as float64. Messages of another layout (a tool that
omits zero fields, say) are decoded by a protobuf parser instead (:func:`decode_messages`).
"""
from __future__ import annotations

import json
import keyword
import re
import struct
from dataclasses import dataclass

import numpy as np
from google.protobuf import descriptor_pb2

TIME_FIELD = "t"
_DOUBLE = struct.Struct("<d")
_WIRE_I64 = 1


@dataclass(frozen=True)
class Signal:
    """One logged variable: its name in the FMU, unit and description (from the modelDescription)."""

    name: str
    unit: str = ""
    description: str = ""


def varint(value: int) -> bytes:
    """Protobuf's base-128 varint of a non-negative integer."""
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _tag(number: int) -> bytes:
    return varint(number << 3 | _WIRE_I64)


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
        self.fields = [TIME_FIELD] + field_names(s.name for s in self.signals)
        self.schema_name = f"{self.PACKAGE}.{identifier(instance)}"
        self.schema_data = self._file_descriptor_set()
        self.layout = FixedLayout(range(1, len(self.fields) + 1))
        self._message = bytearray(self.layout.template)
        self._message_bytes = np.frombuffer(self._message, dtype=np.uint8)
        self._time_offset = self.layout.value_offsets[0]
        # where each byte of the output buffer goes in the message (after the time's 8 bytes)
        self._value_bytes = self.layout.value_bytes[8:]
        self._source, self._source_bytes = None, None

    def _file_descriptor_set(self) -> bytes:
        fds = descriptor_pb2.FileDescriptorSet()
        proto = fds.file.add(name=f"{self.schema_name.replace('.', '/')}.proto", package=self.PACKAGE,
                             syntax="proto3")
        message = proto.message_type.add(name=self.schema_name.split(".", 1)[1])
        for number, name in enumerate(self.fields, 1):
            message.field.add(name=name, number=number, type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
                              label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL, json_name=name)
        return fds.SerializeToString()

    def channel_metadata(self) -> dict:
        """Channel metadata: per field the FMI variable, its unit and description (JSON)."""
        rows = [{"field": TIME_FIELD, "variable": TIME_FIELD, "unit": "s", "description": "simulated time"}]
        rows += [{"field": f, "variable": s.name, "unit": s.unit, "description": s.description}
                 for f, s in zip(self.fields[1:], self.signals)]
        return {"fuzzyslip.signals": json.dumps(rows)}

    def encode(self, t: float, values) -> bytes:
        """The message for simulated time ``t`` and the outputs ``values`` (a float buffer or sequence).

        A buffer (the master's memoryview of an FMU's output array) is viewed once as bytes
        and then copied into the template with one fancy-indexed assignment per step.
        """
        if values is not self._source:
            self._source = values
            try:
                self._source_bytes = np.frombuffer(values, dtype=np.uint8)
            except TypeError:  # a plain sequence: no buffer to keep a view of
                self._source = None
                self._source_bytes = np.asarray(values, dtype="<f8").view(np.uint8)
        _DOUBLE.pack_into(self._message, self._time_offset, t)
        self._message_bytes[self._value_bytes] = self._source_bytes
        return bytes(self._message)


class FixedLayout:
    """The bytes of a message that writes every one of the given double fields, in order."""

    def __init__(self, numbers):
        tags = [_tag(n) for n in numbers]
        self.template = b"".join(tag + bytes(8) for tag in tags)
        self.size = len(self.template)
        self.value_offsets, self.tag_spans = [], []
        offset = 0
        for tag in tags:
            self.tag_spans.append((offset, tag))
            offset += len(tag)
            self.value_offsets.append(offset)
            offset += 8
        # the positions of every value's 8 bytes in a message, field by field
        self.value_bytes = (np.asarray(self.value_offsets)[:, None] + np.arange(8)).ravel()

    def decode(self, payloads: np.ndarray) -> np.ndarray | None:
        """``(n, size)`` uint8 payloads -> ``(n, fields)`` float64, or None if not this layout."""
        expected = np.frombuffer(self.template, dtype=np.uint8)
        tag_columns = np.concatenate([np.arange(o, o + len(t)) for o, t in self.tag_spans])
        if not np.array_equal(payloads[:, tag_columns], np.broadcast_to(expected[tag_columns],
                                                                        (len(payloads), tag_columns.size))):
            return None
        return np.ascontiguousarray(payloads[:, self.value_bytes]).view("<f8")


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

    None when the schema has fields other than doubles or a payload has another layout;
    the caller then uses :func:`decode_messages`.
    """
    fields = schema_fields(schema_name, schema_data)
    if not fields or any(kind != descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE for _, _, kind in fields):
        return None
    fields = sorted(fields, key=lambda f: f[1])
    layout = FixedLayout(number for _, number, _ in fields)
    if payloads.ndim != 2 or payloads.shape[1] != layout.size:
        return None
    values = layout.decode(payloads)
    if values is None:
        return None
    return {name: values[:, i] for i, (name, _, _) in enumerate(fields)}


def decode_messages(schema, messages) -> dict:
    """Decode protobuf messages one by one with mcap-protobuf-support: field -> float64 column."""
    from mcap_protobuf.decoder import DecoderFactory

    decoder = DecoderFactory().decoder_for("protobuf", schema)
    decoded = [decoder(data) for data in messages]
    if not decoded:
        return {}
    names = [f.name for f in decoded[0].DESCRIPTOR.fields]
    return {name: np.array([getattr(m, name) for m in decoded], dtype=float) for name in names}
