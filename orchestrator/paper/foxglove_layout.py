"""``fuzzyslip foxglove-layout``: a Foxglove layout for a scenario's log or live view.

Built with the Foxglove SDK's layout classes (``foxglove.layouts``): the 3D view of the
plant's and the reference's poses and of the robot's body and wheels beside plots of the three
tracking errors, the drive torques and their parts, and the wheel slips. Channel names come from the scenario's
instance names, so the layout fits any scenario that uses our controllers.
"""

from __future__ import annotations

import json
from pathlib import Path

import foxglove.layouts as fl

from ..cosim.errors import FuzzyslipError
from ..models.native import TWIN_OF

SIDES = ("left", "right")
TORQUE_PARTS = (("tau", "total"), ("tau_p", "PD part"), ("tau_fuzzy", "fuzzy part"), ("tau_robust", "robust part"))


def _instance_of(scenario, model: str) -> str | None:
    for name, spec in scenario.instances.items():
        if spec.model in (model, TWIN_OF.get(model)):
            return name
    return None


def _plot(title: str, paths, y_label: str) -> fl.PlotPanel:
    return fl.PlotPanel(
        title=title,
        config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=path) for path in paths],
            y_axis_label=y_label,
            show_legend=True,
            legend_display="top",
            is_synced=True,
        ),
    )


def paper_layout(scenario) -> fl.Layout:
    """The layout for ``scenario``'s channels (needs the plant and trajectory roles)."""
    plant, trajectory = scenario.role("plant"), scenario.role("trajectory")
    if not plant or not trajectory:
        raise FuzzyslipError(f"{scenario.source}: the layout needs instances with role 'plant' and 'trajectory'")
    kinematic = _instance_of(scenario, "KinematicController")
    fuzzy = _instance_of(scenario, "AdaptiveFuzzyController")
    three_d = fl.ThreeDeePanel(
        title="robot (body, wheels and axes) and reference (arrow), frame world",
        config=fl.ThreeDeeConfig(
            follow_tf="world",
            topics={
                f"/{plant}/pose": fl.BaseRendererPoseTopicSettings(visible=True, type="axis", axis_scale=0.3),
                f"/{trajectory}/pose": fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", color="#2ca02c"),
                # the robot's body and wheels, in the frames of /<plant>/tf (paper.robot_frames)
                f"/{plant}/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            },
        ),
    )
    plots = []
    if kinematic:
        plots.append(
            _plot(
                "tracking errors e_x, e_y [m], e_phi [rad]",
                [f"/{kinematic}.{e}" for e in ("e_x", "e_y", "e_phi")],
                "m, rad",
            )
        )
    if fuzzy:
        plots.append(
            _plot(
                "drive torques and their parts [N m]",
                [f"/{fuzzy}.{part}_{side}" for part, _ in TORQUE_PARTS for side in SIDES],
                "N m",
            )
        )
    plots.append(
        _plot(
            "wheel slips: longitudinal, lateral [1]",
            [f"/{plant}.slip_{kind}_{i}" for kind in ("long", "lat") for i in range(1, 5)],
            "1",
        )
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[
                fl.SplitItem(proportion=1, content=three_d),
                fl.SplitItem(
                    proportion=1,
                    content=fl.SplitContainer(direction="column", items=[fl.SplitItem(content=p) for p in plots]),
                ),
            ],
        )
    )


def write_layout(scenario, out: Path) -> Path:
    out = Path(out)
    if out.is_dir():
        raise FuzzyslipError(f"--out {out}: is a folder; give the layout file's path (e.g. {out / 'layout.json'})")
    try:
        out.write_text(json.dumps(json.loads(paper_layout(scenario).to_json()), indent=2) + "\n")
    except OSError as exc:
        raise FuzzyslipError(f"--out {out}: cannot write the layout ({exc.strerror})") from None
    return out
