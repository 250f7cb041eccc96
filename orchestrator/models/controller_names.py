"""The composed controller's names: its model name, its parts and the wires between them, the
reference it tracks; constants only, for readers that need them without building anything
(:mod:`fuzzyslip.models.controller` builds the FMU)."""

NAME = "FuzzySlipController"
# (prefix, native twin), in the order the parts step
PARTS = (
    ("trajectory", "NativeReferenceTrajectory"),
    ("kinematic", "NativeKinematicController"),
    ("fuzzy", "NativeAdaptiveFuzzyController"),
)
REFERENCE_PART = "trajectory"
REFERENCE = ("x_d", "y_d", "phi_d", "v_d", "omega_d")  # what the trajectory gives the kinematic controller
PLANT_INPUTS = {"x": "kinematic", "y": "kinematic", "phi": "kinematic", "v_meas": "fuzzy", "omega_meas": "fuzzy"}
WIRES = (
    *(("trajectory", name, "kinematic", name) for name in REFERENCE),
    *(("kinematic", name, "fuzzy", name) for name in ("v_cmd", "omega_cmd", "v_cmd_dot", "omega_cmd_dot")),
)
# the reference the controller tracks, out (the trajectory role's signals: x_ref, y_ref, phi_ref)
REFERENCE_OUTPUTS = {name: name.replace("_d", "_ref") for name in REFERENCE}
