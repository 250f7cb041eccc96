"""Coordinate frames and shapes for a 3D view, moved by an instance's logged outputs.

A :class:`Frame` is a child frame's pose in its parent (translation and roll, pitch, yaw),
each coordinate a number or the name of one of the instance's logged Real outputs; the log
writes them as ``foxglove.FrameTransforms`` on ``/<instance>/tf`` on the pose grid of
:class:`~fuzzyslip.cosim.mcap_log.LogLayout`. :class:`Shape` boxes and cylinders fixed in
those frames are written once, at the start, as a ``foxglove.SceneUpdate`` on
``/<instance>/scene``: Foxglove's 3D panel then draws the moving body (docs/orchestrator.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)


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
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


class FrameEncoder:
    """The ``FrameTransforms`` message of one logged row of an instance (``names``: its logged
    signals in row order); a frame naming an output that is not logged makes no encoder
    (:meth:`of`: None), as a pose without its three outputs makes no pose channel."""

    schema = FrameTransforms.get_schema()

    def __init__(self, frames: tuple, columns: list):
        self.frames = frames
        self._columns = columns  # per frame: six (index, None) or (None, number)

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
        timestamp = Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)
        transforms = []
        for frame, columns in zip(self.frames, self._columns):
            x, y, z, roll, pitch, yaw = (float(row[i]) if i is not None else v for i, v in columns)
            qx, qy, qz, qw = quaternion(roll, pitch, yaw)
            transforms.append(
                FrameTransform(
                    timestamp=timestamp,
                    parent_frame_id=frame.parent,
                    child_frame_id=frame.child,
                    translation=Vector3(x=x, y=y, z=z),
                    rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
                )
            )
        return FrameTransforms(transforms=transforms).encode()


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
