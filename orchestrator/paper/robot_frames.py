"""The robot in Foxglove's 3D view: its body and four wheels as frames the plant's outputs move,
with a box and four wheels drawn in them (:mod:`fuzzyslip.cosim.frames`; docs/orchestrator.md).

The body frame is the plant's pose (``x``, ``y``, ``phi``; with ``z``, ``roll`` and ``pitch`` where
the plant has them, as MujocoPlant does, else at axle height, level); each wheel's frame sits at its
axle, ``(+-L/2, +-W/2)``, turned about its axle by its own spin angle (``theta_wheel_i``) or its
side's (``theta_left``, ``theta_right``). The geometry is the plant instance's parameters (its start
values, else the FMU's defaults, else RobotPlant's).
"""

from __future__ import annotations

from fuzzyslip_models.components import COMPONENTS

from ..cosim.frames import Frame, Shape

WHEELS = ((1, 1, "left"), (1, -1, "right"), (-1, 1, "left"), (-1, -1, "right"))  # 1 FL, 2 FR, 3 RL, 4 RR
GEOMETRY = ("wheelbase", "track_width", "wheel_radius", "cog_height")
BODY_COLOR = (0.15, 0.35, 0.75, 1.0)
WHEEL_COLOR = (0.1, 0.1, 0.1, 1.0)
MARK_COLOR = (0.95, 0.75, 0.1, 1.0)  # a spoke on each wheel, so that its spin shows
WHEEL_WIDTH = 0.05  # m, drawn


def robot_frames(instance: str, md, start: dict) -> dict:
    """``{instance: (frames, shapes)}`` for a plant whose model description ``md`` has the pose
    outputs, else ``{}``."""
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    if not {"x", "y", "phi"} <= outputs:
        return {}
    defaults = {v.name: v.start for v in COMPONENTS["RobotPlant"].variables if v.name in GEOMETRY}
    declared = {v.name: v.start for v in md.modelVariables if v.name in GEOMETRY and v.start is not None}
    length, width, radius, height = (float(start.get(k, declared.get(k, defaults[k]))) for k in GEOMETRY)

    def output(name: str, otherwise: float | str):
        return name if name in outputs else otherwise

    body = Frame(
        "world",
        instance,
        ("x", "y", output("z", radius)),
        (output("roll", 0.0), output("pitch", 0.0), "phi"),
    )
    frames, shapes = (
        [body],
        [Shape(instance, "cube", (length, width - WHEEL_WIDTH, 0.06), (0.0, 0.0, height - radius), color=BODY_COLOR)],
    )
    for i, (sx, sy, side) in enumerate(WHEELS, start=1):
        wheel = f"{instance}/wheel_{i}"
        spin = output(f"theta_wheel_{i}", output(f"theta_{side}", 0.0))
        frames.append(Frame(instance, wheel, (sx * length / 2, sy * width / 2, 0.0), (0.0, spin, 0.0)))
        shapes.append(Shape(wheel, "cylinder", (2 * radius, WHEEL_WIDTH, 2 * radius), axis="y", color=WHEEL_COLOR))
        shapes.append(
            Shape(wheel, "cube", (0.02, 1.2 * WHEEL_WIDTH, 0.7 * radius), (0.0, 0.0, 0.45 * radius), color=MARK_COLOR)
        )
    return {instance: (tuple(frames), tuple(shapes))}
