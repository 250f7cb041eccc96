"""Coordinate frames and shapes for a 3D view, moved by an instance's logged outputs.

A :class:`Frame` is a child frame's pose in its parent (translation and roll, pitch, yaw),
each coordinate a number or the name of one of the instance's logged Real outputs; the log
writes them as ``foxglove.FrameTransforms`` on ``/<instance>/tf`` every 40 ms of simulated
time (``FRAME_PERIOD_S`` of :mod:`~fuzzyslip.cosim.mcap_log`, on its pose grid).
:class:`Shape` boxes and cylinders fixed in those frames are written once, at the start, as a
``foxglove.SceneUpdate`` on ``/<instance>/scene``: Foxglove's 3D panel then draws the moving
body (docs/orchestrator.md).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransforms,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from .signal_codec import varint


@dataclass(frozen=True)
class Frame:
    """Frame ``child`` in ``parent``: ``translation`` (x, y, z) [m] and ``rotation`` (roll,
    pitch, yaw) [rad], rotated as yaw about z, then pitch about y, then roll about x (the
    aerospace order); each value a number or the name of an output of the instance."""

    parent: str
    child: str
    translation: tuple = (0.0, 0.0, 0.0)
    rotation: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Shape:
    """A ``kind`` ("cube" or "cylinder") of ``size`` (x, y, z extents [m]) at ``position`` in
    ``frame``; a cylinder's axis is the frame's ``axis`` ("z", or "y" for a wheel)."""

    frame: str
    kind: str
    size: tuple
    position: tuple = (0.0, 0.0, 0.0)
    axis: str = "z"
    color: tuple = (0.5, 0.5, 0.5, 1.0)


def quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of Rz(yaw) Ry(pitch) Rx(roll)."""
    x, y, z, w = (float(q) for q in quaternions(np.float64(roll), np.float64(pitch), np.float64(yaw)))
    return x, y, z, w


class FrameEncoder:
    """The ``FrameTransforms`` message of one logged row of an instance (``names``: its logged
    signals in row order); a frame naming an output that is not logged makes no encoder
    (:meth:`of`: None), as a pose without its three outputs makes no pose channel.

    The SDK's message objects cost about 23 us a message of five frames (15 % of a native paper
    run); this writes the protobuf bytes from precompiled parts, every field present:
    ``transforms`` (1) repeated, each with ``timestamp`` (1), ``parent_frame_id`` (2),
    ``child_frame_id`` (3), ``translation`` (4: x, y, z) and ``rotation`` (5: x, y, z, w)."""

    schema = FrameTransforms.get_schema()
    _VALUES = struct.Struct("<BBBdBdBdBBBdBdBdBd")  # translation, then rotation: tags and doubles

    def __init__(self, frames: tuple, columns: list):
        self.frames = frames
        self._columns = columns  # per frame: six (index, None) or (None, number)
        self._names = [
            _field(2, frame.parent.encode()) + _field(3, frame.child.encode()) for frame in frames
        ]  # the frame ids' fields, after the timestamp

    @classmethod
    def of(cls, frames: tuple, names: list) -> FrameEncoder | None:
        columns = []
        for frame in frames:
            values: list[tuple[int | None, float | None]] = []
            for value in (*frame.translation, *frame.rotation):
                if isinstance(value, str):
                    if value not in names:
                        return None
                    values.append((names.index(value), None))
                else:
                    values.append((None, float(value)))
            columns.append(values)
        return cls(tuple(frames), columns)

    def encode(self, stamp_ns: int, row) -> bytes:
        """The message of one row."""
        return self.encode_rows([stamp_ns], np.asarray(row, dtype=float)[None, :])[0]

    def encode_rows(self, stamps: list, rows) -> list[bytes]:
        """The messages of many rows (``rows[k]`` at log time ``stamps[k]`` ns): the rotations
        computed for all at once, then one pack per frame and message."""
        count = len(stamps)
        frames = []
        for names, columns in zip(self._names, self._columns):
            x, y, z, roll, pitch, yaw = (rows[:, i] if i is not None else np.full(count, v) for i, v in columns)
            q = quaternions(roll, pitch, yaw)
            values = [
                self._VALUES.pack(0x22, 27, 0x09, a, 0x11, b, 0x19, c, 0x2A, 36, 0x09, d, 0x11, e, 0x19, f, 0x21, g)
                for a, b, c, d, e, f, g in zip(*(column.tolist() for column in (x, y, z, *q)))
            ]
            frames.append((names, values))
        messages = []
        heads: dict = {}  # a transform's tag and length, by the timestamp's length (all else is fixed)
        for k, stamp in enumerate(stamps):
            seconds, nanos = divmod(int(stamp), 1_000_000_000)
            timestamp = _field(1, b"\x08" + varint(seconds) + b"\x10" + varint(nanos))
            size = len(timestamp)
            if size not in heads:
                heads[size] = [b"\x0a" + varint(size + len(names) + self._VALUES.size) for names, _ in frames]
            messages.append(
                b"".join(head + timestamp + names + values[k] for head, (names, values) in zip(heads[size], frames))
            )
        return messages


def quaternions(roll, pitch, yaw) -> tuple:
    """(x, y, z, w) of Rz(yaw) Ry(pitch) Rx(roll), for arrays (or numpy scalars) of the angles."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def _field(number: int, payload: bytes) -> bytes:
    """A length-delimited protobuf field."""
    return varint(number << 3 | 2) + varint(len(payload)) + payload


def scene_update(name: str, shapes: tuple, stamp_ns: int) -> bytes:
    """One ``SceneUpdate``: an entity per frame holding its shapes (kept until replaced)."""
    timestamp = Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)
    by_frame: dict[str, list] = {}
    for shape in shapes:
        by_frame.setdefault(shape.frame, []).append(shape)
    entities = []
    for frame, members in by_frame.items():
        cubes, cylinders = [], []
        for shape in members:
            turn = quaternion(math.pi / 2, 0.0, 0.0) if shape.axis == "y" else (0.0, 0.0, 0.0, 1.0)
            x, y, z = shape.size
            pose = Pose(
                position=Vector3(x=shape.position[0], y=shape.position[1], z=shape.position[2]),
                orientation=Quaternion(x=turn[0], y=turn[1], z=turn[2], w=turn[3]),
            )
            color = Color(r=shape.color[0], g=shape.color[1], b=shape.color[2], a=shape.color[3])
            # a cylinder along y is drawn along z turned a quarter about x: its y and z extents swap
            size = Vector3(x=x, y=z, z=y) if shape.axis == "y" else Vector3(x=x, y=y, z=z)
            if shape.kind == "cube":
                cubes.append(CubePrimitive(pose=pose, size=size, color=color))
            else:
                cylinders.append(CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color))
        entities.append(
            SceneEntity(timestamp=timestamp, frame_id=frame, id=f"{name}:{frame}", cubes=cubes, cylinders=cylinders)
        )
    return SceneUpdate(entities=entities).encode()
