"""The co-simulation components: thin adapters from FMI variables to the math core.

Three plants, the reference trajectory and the two controllers. Variable names, units and
the execution semantics follow the project's interface specification, documented for
users in docs/fmus.md, docs/plants.md and docs/orchestrator.md.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields

import numpy as np

from . import kinematic as kin
from .component import Component, Variable, inp, out, param, parse_numbers, require, require_finite
from .fuzzy import AdaptiveFuzzyLaw, FuzzyLawParams, MembershipGrid, consistent_gains, fuzzy_params_check
from .ideal import VELOCITY_STATES as IDEAL_VELOCITY_STATES
from .ideal import NoSlipModel
from .integrate import DEFAULT_ATOL, DEFAULT_RTOL, Ros2
from .plant import VELOCITY_STATES as FULL_VELOCITY_STATES
from .plant import PlantParams, SlipModel, odometry
from .reduced import VELOCITY_STATES as REDUCED_VELOCITY_STATES
from .reduced import ReducedModel
from .trajectory import TrajectoryParams, desired_wheel_speeds, make_path


def parameter_variables(settings_type, docs: dict, tunable=()) -> tuple[Variable, ...]:
    """FMI parameters for every field of a settings dataclass, start = field default.

    ``docs`` maps field name to ``(description, unit)``.
    """
    result = []
    for f in fields(settings_type):
        description, unit = docs[f.name]
        start = f.default if f.default is not MISSING else f.default_factory()
        result.append(param(f.name, description, unit, start, f.name in tunable))
    return tuple(result)


# --------------------------------------------------------------------------- plants
PLANT_DOCS = {
    "wheelbase": ("L, distance between front and rear wheel axles", "m"),
    "track_width": ("W, distance between left and right wheel contact points", "m"),
    "wheel_radius": ("r, wheel radius", "m"),
    "mass_platform": ("m0, mass of the platform", "kg"),
    "mass_wheel": ("m_w, mass of one wheel (4 wheels)", "kg"),
    "mass_belt": ("m_b, mass of one toothed belt (2 belts)", "kg"),
    "cog_height": ("h, height of the centre of mass above ground", "m"),
    "spin_inertia": ("I_s, spin inertia of one side (2 wheels + belt); 0 = (m_w + m_b) r^2", "kg.m2"),
    "yaw_inertia": ("I_z, yaw inertia of the whole robot about R", "kg.m2"),
    "peak_adhesion": ("mu_p, Kiencke peak adhesion coefficient", "1"),
    "peak_slip": ("lambda_p, slip at peak adhesion", "1"),
    "lateral_friction_ratio": ("k_y, lateral / longitudinal friction ratio", "1"),
    "rolling_resistance": ("f_r, rolling resistance coefficient (tunable: the paper's disturbance)", "1"),
    "bearing_torque": ("M_b, Coulomb bearing torque per wheel (a2)", "N.m"),
    "slip_velocity_floor": ("v_eps, floor of the slip denominator; omega_eps = v_eps / r", "m/s"),
    "gravity": ("g, gravitational acceleration", "m/s2"),
    "x0": ("initial x of point R", "m"),
    "y0": ("initial y of point R", "m"),
    "phi0": ("initial heading", "rad"),
    "substeps": (
        "minimum integrator substeps per communication step (ROS2, L-stable); more are taken "
        "where the error estimate needs them",
        "",
    ),
    "jacobian_interval": (
        "re-form the integrator Jacobian every this many accepted substeps (and after every rejected one)",
        "",
    ),
    "rtol": ("relative tolerance of the integrator's local error estimate per substep", "1"),
    "atol": (
        "absolute tolerance of the integrator's local error estimate per substep, in the units of "
        "each state (m, rad, m/s, rad/s)",
        "1",
    ),
    "max_substeps": (
        "substep floor as a count: a communication step that would need more substeps "
        "fails with an error instead of losing accuracy",
        "",
    ),
    "measurement": (
        "what v_meas/omega_meas report: 'odometry' (eq. 8 from wheel speeds) or 'body' "
        "(true body velocity, as from an IMU)",
        "",
    ),
}
PLANT_TUNABLE = ("rolling_resistance", "peak_adhesion", "peak_slip", "lateral_friction_ratio", "bearing_torque")
MEASUREMENTS = ("odometry", "body")


@dataclass(frozen=True)
class PlantSettings(PlantParams):
    """Physical parameters plus the initial pose, integrator and sensor settings."""

    x0: float = 0.0
    y0: float = 0.0
    phi0: float = 0.0
    substeps: int = 1
    jacobian_interval: int = 10
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    max_substeps: int = 1000
    measurement: str = "odometry"

    def __post_init__(self):
        super().__post_init__()
        require(self.substeps >= 1, "substeps", self.substeps, "must be >= 1")
        require(self.jacobian_interval >= 1, "jacobian_interval", self.jacobian_interval, "must be >= 1")
        require(self.rtol >= 0.0, "rtol", self.rtol, "must be >= 0")
        require(self.atol > 0.0, "atol", self.atol, "must be > 0")
        require(
            self.max_substeps >= self.substeps,
            "max_substeps",
            self.max_substeps,
            f"must be >= substeps ({self.substeps})",
        )
        require(
            self.measurement in MEASUREMENTS,
            "measurement",
            self.measurement,
            f"must be one of {', '.join(MEASUREMENTS)}",
        )


PLANT_INPUTS = (
    inp("tau_left", "total drive torque of the left side (paper tau_3)", "N.m"),
    inp("tau_right", "total drive torque of the right side (paper tau_4)", "N.m"),
    inp("tau_dist_left", "additive disturbance torque on the left side (paper tau_z)", "N.m"),
    inp("tau_dist_right", "additive disturbance torque on the right side (paper tau_z)", "N.m"),
)
POSE_OUTPUTS = (
    out("x", "x of point R in the world frame", "m"),
    out("y", "y of point R in the world frame", "m"),
    out("phi", "heading, continuous (not wrapped)", "rad"),
    out("v_meas", "longitudinal velocity fed back to the velocity controller", "m/s"),
    out("omega_meas", "yaw rate fed back to the velocity controller", "rad/s"),
    out("v_x", "true longitudinal body velocity of R", "m/s"),
    out("v_y", "true lateral body velocity of R", "m/s"),
    out("omega", "true yaw rate", "rad/s"),
    out("v_odo", "odometric velocity r (Omega_L + Omega_R) / 2", "m/s"),
    out("omega_odo", "odometric yaw rate r (Omega_R - Omega_L) / W", "rad/s"),
    out("omega_wheel_left", "spin rate of the left side (paper theta_dot_3)", "rad/s"),
    out("omega_wheel_right", "spin rate of the right side (paper theta_dot_4)", "rad/s"),
    out("theta_left", "spin angle of the left side", "rad"),
    out("theta_right", "spin angle of the right side", "rad"),
    out("a_x", "longitudinal acceleration of R in the body frame (paper a_Rx)", "m/s2"),
    out("a_y", "lateral acceleration of R in the body frame (paper a_Ry)", "m/s2"),
    out("rolling_resistance_active", "rolling resistance coefficient in force during the last step", "1"),
)
WHEEL_OUTPUTS = tuple(
    v
    for i in range(1, 5)
    for v in (
        out(f"slip_long_{i}", f"longitudinal slip of wheel {i} (1 FL, 2 FR, 3 RL, 4 RR)", "1"),
        out(f"slip_lat_{i}", f"lateral slip of wheel {i}", "1"),
        out(f"normal_force_{i}", f"normal load of wheel {i}", "N"),
        out(f"force_long_{i}", f"longitudinal contact force of wheel {i}", "N"),
        out(f"force_lat_{i}", f"lateral contact force of wheel {i}", "N"),
    )
)


# the per-wheel output names by quantity, wheels in order (for _publish_wheels)
_WHEEL_OUTPUT_NAMES = tuple(
    tuple(f"{quantity}_{k}" for k in range(1, 5))
    for quantity in ("slip_long", "slip_lat", "normal_force", "force_long", "force_lat")
)


class _PlantBase(Component):
    """Shared plant lifecycle: ROS2 integration over held torques, outputs at step end."""

    parameters_type = PlantSettings
    state_attributes = ("_state", "_integrator")
    # the pose, the velocities, the wheels' spin and contact forces follow the state (integrated
    # over the step); only the accelerations are computed from the torques applied now
    feedthrough = {
        acceleration: ("tau_left", "tau_right", "tau_dist_left", "tau_dist_right") for acceleration in ("a_x", "a_y")
    }
    model_type: type
    velocity_states: tuple
    state_size: int

    def _configure(self, params) -> None:
        self._model = self.model_type(params)
        settings = (params.jacobian_interval, params.rtol, params.atol, params.max_substeps)
        integrator = getattr(self, "_integrator", None)
        if integrator is None or integrator.settings != settings:
            self._integrator = Ros2(self.velocity_states, *settings)

    def _outputs_at_start(self, start_time: float) -> None:
        p = self.params
        self._state = np.zeros(self.state_size)
        self._state[0:3] = (p.x0, p.y0, p.phi0)
        self._publish(0.0, 0.0)

    def do_step(self, t: float, h: float) -> None:
        self._refresh_parameters()
        torque_left = self.tau_left + self.tau_dist_left
        torque_right = self.tau_right + self.tau_dist_right
        model = self._model

        def f(X):
            return model.derivatives(X, torque_left, torque_right)

        self._state = self._advance(f, self._state, t, h)
        self._publish(torque_left, torque_right)

    def _advance(self, f, state: np.ndarray, t: float, h: float) -> np.ndarray:
        """Integrate ``X' = f(X)`` over one communication step, error-controlled (integrate.py)."""
        return self._integrator.advance(f, state, h, t, self.params.substeps)

    def _publish_wheels(self, slip_long, slip_lat, normal_force, force_long, force_lat) -> None:
        """Per-wheel outputs from 4-tuples in wheel order (1 FL, 2 FR, 3 RL, 4 RR)."""
        for names, values in zip(_WHEEL_OUTPUT_NAMES, (slip_long, slip_lat, normal_force, force_long, force_lat)):
            for name, value in zip(names, values):
                setattr(self, name, value)

    def _publish_common(self, x, y, phi, v_x, v_y, om, spin_left, spin_right, th_left, th_right):
        p = self.params
        self.x, self.y, self.phi = x, y, phi
        self.v_x, self.v_y, self.omega = v_x, v_y, om
        self.omega_wheel_left, self.omega_wheel_right = spin_left, spin_right
        self.theta_left, self.theta_right = th_left, th_right
        self.v_odo, self.omega_odo = odometry(spin_left, spin_right, p)
        if p.measurement == "odometry":
            self.v_meas, self.omega_meas = self.v_odo, self.omega_odo
        else:
            self.v_meas, self.omega_meas = v_x, om
        self.rolling_resistance_active = p.rolling_resistance


class RobotPlant(_PlantBase):
    """Full slip model (spec plant.md sections 1-5)."""

    variables = (
        parameter_variables(PlantSettings, PLANT_DOCS, PLANT_TUNABLE) + PLANT_INPUTS + POSE_OUTPUTS + WHEEL_OUTPUTS
    )
    model_type = SlipModel
    velocity_states = FULL_VELOCITY_STATES
    state_size = 10

    def _publish(self, torque_left, torque_right) -> None:
        X = self._state.tolist()  # outputs as Python floats: numpy scalars slow every consumer's arithmetic
        self._publish_common(*X)
        c = self._model.contact(X[3], X[4], X[5], X[6], X[7])
        self.a_x, self.a_y = c.a_x, c.a_y
        self._publish_wheels(c.slip_long, c.slip_lat, c.normal_force, c.force_long, c.force_lat)


class ReducedPlant(_PlantBase):
    """Eq. 7 with a1..a8 from the physical parameters (spec plant.md section 6)."""

    variables = (
        parameter_variables(PlantSettings, PLANT_DOCS, PLANT_TUNABLE) + PLANT_INPUTS + POSE_OUTPUTS + WHEEL_OUTPUTS
    )
    model_type = ReducedModel
    velocity_states = REDUCED_VELOCITY_STATES
    state_size = 9

    def _publish(self, torque_left, torque_right) -> None:
        x, y, phi, v, om, spin_left, spin_right, th_left, th_right = self._state.tolist()
        self._publish_common(x, y, phi, v, 0.0, om, spin_left, spin_right, th_left, th_right)
        slip_l, slip_r, t_l, t_r, ax, ay = self._model.side_terms(v, om, spin_left, spin_right)
        self.a_x, self.a_y = ax, ay
        n_left, n_right = self._model.normal_forces(ax, ay)
        f_left, f_right = (t / (2.0 * self.params.wheel_radius) for t in (t_l, t_r))
        self._publish_wheels((slip_l, slip_r) * 2, (0.0,) * 4, (n_left, n_right) * 2, (f_left, f_right) * 2, (0.0,) * 4)


class IdealPlant(_PlantBase):
    """Ideal no-slip plant: a dynamic unicycle with the same mass and inertias (ideal.py)."""

    variables = ReducedPlant.variables
    model_type = NoSlipModel
    velocity_states = IDEAL_VELOCITY_STATES
    state_size = 9

    def _publish(self, torque_left, torque_right) -> None:
        x, y, phi, v, om, spin_left, spin_right, th_left, th_right = self._state.tolist()
        self._publish_common(x, y, phi, v, 0.0, om, spin_left, spin_right, th_left, th_right)
        d = self._model.derivatives(self._state, torque_left, torque_right)
        self.a_x, self.a_y = d[3], v * om
        p = self.params
        rr_left, rr_right = self._model.rolling_torques(spin_left, spin_right)
        f_left, f_right = (
            (t - rr) / (2.0 * p.wheel_radius) for t, rr in ((torque_left, rr_left), (torque_right, rr_right))
        )
        self._publish_wheels((0.0,) * 4, (0.0,) * 4, (p.mass * p.gravity / 4.0,) * 4, (f_left, f_right) * 2, (0.0,) * 4)


# ----------------------------------------------------------------------- trajectory
TRAJECTORY_DOCS = {
    "shape": ("path shape: paper, straight, circle, figure_eight or csv", ""),
    "speed": ("V0, cruise speed", "m/s"),
    "accel_time": ("T_a, duration of the start-up speed blend", "s"),
    "brake_start": ("t_b, time braking starts", "s"),
    "brake_time": ("T_b, duration of the braking blend", "s"),
    "yaw_rate": ("Omega, magnitude of the turn rate of the arc / circle / figure eight", "rad/s"),
    "ramp_time": ("T_w, duration of the yaw-rate ramps", "s"),
    "turn_start": ("start of the arc (shape paper)", "s"),
    "turn_end": ("end of the arc (shape paper)", "s"),
    "clockwise": ("turn clockwise (shapes paper and circle)", ""),
    "csv_file": (
        "CSV file with header t,x,y[,phi] (shape csv); relative paths are resolved against the working directory",
        "",
    ),
    "x0": ("start x", "m"),
    "y0": ("start y", "m"),
    "phi0": ("start heading", "rad"),
    "wheel_radius": ("r, for the desired wheel speeds", "m"),
    "track_width": ("W, for the desired wheel speeds", "m"),
}


@dataclass(frozen=True)
class TrajectorySettings(TrajectoryParams):
    """Path parameters plus the geometry used for the desired wheel speeds."""

    wheel_radius: float = 0.0965
    track_width: float = 0.386

    def __post_init__(self):
        super().__post_init__()
        require(self.wheel_radius > 0.0, "wheel_radius", self.wheel_radius, "must be > 0")
        require(self.track_width > 0.0, "track_width", self.track_width, "must be > 0")


class ReferenceTrajectory(Component):
    """Outputs after ``do_step(t, h)`` are the reference at ``t + h``."""

    parameters_type = TrajectorySettings
    variables = parameter_variables(TrajectorySettings, TRAJECTORY_DOCS) + (
        out("x_d", "desired x of point R", "m"),
        out("y_d", "desired y of point R", "m"),
        out("phi_d", "desired heading", "rad"),
        out("v_d", "desired longitudinal velocity", "m/s"),
        out("omega_d", "desired yaw rate", "rad/s"),
        out("omega_wheel_left_d", "desired left spin rate (eq. 8)", "rad/s"),
        out("omega_wheel_right_d", "desired right spin rate (eq. 8)", "rad/s"),
    )

    def _configure(self, params) -> None:
        self._path = make_path(params)

    def _outputs_at_start(self, start_time: float) -> None:
        self._publish(start_time)

    def do_step(self, t: float, h: float) -> None:
        self._publish(t + h)

    def _publish(self, t: float) -> None:
        p = self.params
        self.x_d, self.y_d, self.phi_d, self.v_d, self.omega_d = self._path.sample(t)
        self.omega_wheel_left_d, self.omega_wheel_right_d = desired_wheel_speeds(
            self.v_d, self.omega_d, p.track_width, p.wheel_radius
        )


# ------------------------------------------------------------------------ kinematic
class KinematicController(Component):
    """Eq. 5-6, sampled: outputs from the inputs present at the step, held over it."""

    parameters_type = kin.KinematicGains
    state_attributes = ("_previous_command",)
    variables = parameter_variables(
        kin.KinematicGains,
        {
            "k_F": ("k_F, longitudinal error gain", "1/s"),
            "k_L": ("k_L, lateral error gain", "rad/m2"),
            "k_o": ("k_o, heading error gain", "rad/m"),
        },
        tunable=("k_F", "k_L", "k_o"),
    ) + (
        inp("x", "x of point R", "m"),
        inp("y", "y of point R", "m"),
        inp("phi", "heading", "rad"),
        inp("x_d", "desired x", "m"),
        inp("y_d", "desired y", "m"),
        inp("phi_d", "desired heading", "rad"),
        inp("v_d", "desired longitudinal velocity", "m/s"),
        inp("omega_d", "desired yaw rate", "rad/s"),
        out("v_cmd", "commanded longitudinal velocity v_s (eq. 6)", "m/s"),
        out("omega_cmd", "commanded yaw rate omega_s (eq. 6)", "rad/s"),
        out("v_cmd_dot", "discrete derivative of v_cmd over the last step", "m/s2"),
        out("omega_cmd_dot", "discrete derivative of omega_cmd over the last step", "rad/s2"),
        out("e_F", "longitudinal error in the robot frame (eq. 5)", "m"),
        out("e_L", "lateral error in the robot frame (eq. 5)", "m"),
        out("e_O", "heading error wrapped to (-pi, pi] (eq. 5)", "rad"),
        out("e_x", "x_d - x", "m"),
        out("e_y", "y_d - y", "m"),
        out("e_phi", "phi_d - phi", "rad"),
    )

    def _outputs_at_start(self, start_time: float) -> None:
        self._outputs_after_exchange()

    def _outputs_after_exchange(self) -> None:
        self._command()
        self._previous_command = (self.v_cmd, self.omega_cmd)
        self.v_cmd_dot = self.omega_cmd_dot = 0.0

    def _command(self) -> None:
        e = kin.tracking_errors((self.x, self.y, self.phi), (self.x_d, self.y_d, self.phi_d))
        self.e_x, self.e_y, self.e_phi, self.e_F, self.e_L, self.e_O = (e.e_x, e.e_y, e.e_phi, e.e_F, e.e_L, e.e_O)
        self.v_cmd, self.omega_cmd = kin.velocity_command(e, self.v_d, self.omega_d, self.params)

    def do_step(self, t: float, h: float) -> None:
        self._refresh_parameters()
        self._command()
        v_prev, om_prev = self._previous_command
        self.v_cmd_dot = (self.v_cmd - v_prev) / h
        self.omega_cmd_dot = (self.omega_cmd - om_prev) / h
        self._previous_command = (self.v_cmd, self.omega_cmd)


# ---------------------------------------------------------------------------- fuzzy
# Defaults (docs/controllers.md): the paper's k_p, the spec prototype's robust gain, and the
# consistent mapping's gains by the rule of fuzzy.consistent_gains on the default geometry.
PAPER_K_P = 20.0
ROBUST_GAIN = 0.1
_DEFAULT_GEOMETRY = (PlantParams.wheel_radius, PlantParams.track_width)
CONSISTENT_K_Q = consistent_gains(PAPER_K_P, PAPER_K_P, *_DEFAULT_GEOMETRY)
CONSISTENT_ROBUST = consistent_gains(ROBUST_GAIN, ROBUST_GAIN, *_DEFAULT_GEOMETRY)


@dataclass(frozen=True)
class FuzzySettings:
    """FMI parameters of the adaptive fuzzy controller (defaults: docs/model.md)."""

    k_p_v: float = PAPER_K_P
    k_p_omega: float = PAPER_K_P
    k_q_v: float = CONSISTENT_K_Q[0]
    k_q_omega: float = CONSISTENT_K_Q[1]
    gamma_v: float = 800.0
    gamma_omega: float = 800.0
    robust_gain: float = ROBUST_GAIN
    robust_gain_q_v: float = CONSISTENT_ROBUST[0]
    robust_gain_q_omega: float = CONSISTENT_ROBUST[1]
    boundary_layer: float = 0.01
    centres_v: str = "0 0.2 0.4"
    widths_v: str = "0.2 0.2 0.2"
    centres_omega: str = "-0.4 0 0.4"
    widths_omega: str = "0.4 0.4 0.4"
    use_command_derivative: bool = False
    centres_v_dot: str = "-0.5 0 0.5"
    widths_v_dot: str = "0.5 0.5 0.5"
    centres_omega_dot: str = "-1 0 1"
    widths_omega_dot: str = "1 1 1"
    compensation: bool = True
    robust: bool = True
    torque_mapping: str = "paper"
    wheel_radius: float = 0.0965
    track_width: float = 0.386

    def __post_init__(self):
        require_finite(self)
        for name in ("k_p_v", "k_p_omega", "k_q_v", "k_q_omega", "gamma_v", "gamma_omega"):
            require(getattr(self, name) >= 0.0, name, getattr(self, name), "must be >= 0")
        require(self.wheel_radius > 0.0, "wheel_radius", self.wheel_radius, "must be > 0")
        require(self.track_width > 0.0, "track_width", self.track_width, "must be > 0")
        self.law()  # validates memberships, mapping and robust settings

    def premise_names(self) -> tuple[str, ...]:
        base = ("v", "omega")
        return base + ("v_dot", "omega_dot") if self.use_command_derivative else base

    def law(self) -> FuzzyLawParams:
        centres, widths = [], []
        for name in self.premise_names():
            c = parse_numbers(f"centres_{name}", getattr(self, f"centres_{name}"))
            w = parse_numbers(f"widths_{name}", getattr(self, f"widths_{name}"))
            fuzzy_params_check(name, c, w)
            centres.append(c)
            widths.append(w)
        consistent = self.torque_mapping == "consistent"
        gains = (self.k_q_v, self.k_q_omega) if consistent else (self.k_p_v, self.k_p_omega)
        robust = (self.robust_gain_q_v, self.robust_gain_q_omega) if consistent else (self.robust_gain,) * 2
        return FuzzyLawParams(
            gains,
            (self.gamma_v, self.gamma_omega),
            robust,
            self.boundary_layer,
            bool(self.compensation),
            bool(self.robust),
            self.torque_mapping,
            self.wheel_radius,
            self.track_width,
            MembershipGrid(tuple(centres), tuple(widths)),
        )


FUZZY_DOCS = {
    "k_p_v": ("k_p, P gain on s_v (paper mapping: adds to tau_left)", "N.m.s/m"),
    "k_p_omega": ("k_p, P gain on s_omega (paper mapping: adds to tau_right)", "N.m.s/rad"),
    "k_q_v": ("P gain on s_v in traction force (consistent mapping; default k_p_v / r)", "N.s/m"),
    "k_q_omega": ("P gain on s_omega in yaw moment (consistent mapping; default k_p_omega W / r)", "N.m.s/rad"),
    "gamma_v": ("learning rate of the first output column of Gamma_hat (eq. 34)", "1"),
    "gamma_omega": ("learning rate of the second output column of Gamma_hat (eq. 34)", "1"),
    "robust_gain": ("eps_M + Z, magnitude of the robust term (eq. 35), paper mapping", "N.m"),
    "robust_gain_q_v": ("eps_M + Z on the traction force, consistent mapping (default robust_gain / r)", "N"),
    "robust_gain_q_omega": ("eps_M + Z on the yaw moment, consistent mapping (default robust_gain W / r)", "N.m"),
    "boundary_layer": ("eps_delta, boundary layer of the robust term on ||s||", "1"),
    "centres_v": ("membership centres on v_meas, space separated [m/s]", ""),
    "widths_v": ("membership widths on v_meas, one per centre [m/s]", ""),
    "centres_omega": ("membership centres on omega_meas [rad/s]", ""),
    "widths_omega": ("membership widths on omega_meas [rad/s]", ""),
    "use_command_derivative": ("add v_cmd_dot, omega_cmd_dot to the premise (eq. 22)", ""),
    "centres_v_dot": ("membership centres on v_cmd_dot [m/s2]", ""),
    "widths_v_dot": ("membership widths on v_cmd_dot [m/s2]", ""),
    "centres_omega_dot": ("membership centres on omega_cmd_dot [rad/s2]", ""),
    "widths_omega_dot": ("membership widths on omega_cmd_dot [rad/s2]", ""),
    "compensation": ("apply and adapt the fuzzy compensation Gamma_hat^T P", ""),
    "robust": ("apply the robust term", ""),
    "torque_mapping": ("'paper' (eq. 27 literally) or 'consistent' (J^-T of generalised forces)", ""),
    "wheel_radius": ("r, for the consistent mapping", "m"),
    "track_width": ("W, for the consistent mapping", "m"),
}
FUZZY_TUNABLE = (
    "k_p_v",
    "k_p_omega",
    "k_q_v",
    "k_q_omega",
    "gamma_v",
    "gamma_omega",
    "robust_gain",
    "robust_gain_q_v",
    "robust_gain_q_omega",
    "boundary_layer",
    "compensation",
    "robust",
)


class AdaptiveFuzzyController(Component):
    """Sampled law: torques from this step's inputs, then one adaptation step of Gamma_hat."""

    parameters_type = FuzzySettings
    state_attributes = ("_law",)
    variables = parameter_variables(FuzzySettings, FUZZY_DOCS, FUZZY_TUNABLE) + (
        inp("v_cmd", "commanded longitudinal velocity (u_d)", "m/s"),
        inp("omega_cmd", "commanded yaw rate (u_d)", "rad/s"),
        inp("v_meas", "measured longitudinal velocity (u_R)", "m/s"),
        inp("omega_meas", "measured yaw rate (u_R)", "rad/s"),
        inp("v_cmd_dot", "derivative of v_cmd (premise option)", "m/s2"),
        inp("omega_cmd_dot", "derivative of omega_cmd (premise option)", "rad/s2"),
        out("tau_left", "total torque command, left side", "N.m"),
        out("tau_right", "total torque command, right side", "N.m"),
        out("tau_fuzzy_left", "fuzzy compensation part of tau_left", "N.m"),
        out("tau_fuzzy_right", "fuzzy compensation part of tau_right", "N.m"),
        out("tau_p_left", "P part of tau_left", "N.m"),
        out("tau_p_right", "P part of tau_right", "N.m"),
        out("tau_robust_left", "robust part of tau_left", "N.m"),
        out("tau_robust_right", "robust part of tau_right", "N.m"),
        out("s_v", "velocity tracking error v_cmd - v_meas (eq. 19)", "m/s"),
        out("s_omega", "yaw-rate tracking error omega_cmd - omega_meas (eq. 19)", "rad/s"),
        out("gamma_norm", "Frobenius norm of Gamma_hat", "1"),
        out("gamma_norm_v", "norm of the first column of Gamma_hat", "1"),
        out("gamma_norm_omega", "norm of the second column of Gamma_hat", "1"),
    )

    def _configure(self, params: FuzzySettings) -> None:
        law_params = params.law()
        existing = getattr(self, "_law", None)
        if existing is not None and existing.gamma_hat.shape[0] == law_params.grid.rule_count:
            existing.params = law_params
        else:
            self._law = AdaptiveFuzzyLaw(law_params)

    def _outputs_at_start(self, start_time: float) -> None:
        self._law = AdaptiveFuzzyLaw(self.params.law())
        self._evaluate()

    def _outputs_after_exchange(self) -> None:
        self._evaluate()

    def _evaluate(self):
        premise = (self.v_meas, self.omega_meas)
        if self.params.use_command_derivative:
            premise += (self.v_cmd_dot, self.omega_cmd_dot)
        result, basis = self._law.evaluate((self.v_cmd, self.omega_cmd), (self.v_meas, self.omega_meas), premise)
        self.tau_left, self.tau_right = result.tau
        self.tau_fuzzy_left, self.tau_fuzzy_right = result.fuzzy
        self.tau_p_left, self.tau_p_right = result.proportional
        self.tau_robust_left, self.tau_robust_right = result.robust
        self.s_v, self.s_omega = result.s
        return result, basis

    def do_step(self, t: float, h: float) -> None:
        self._refresh_parameters()
        result, basis = self._evaluate()
        self._law.adapt(basis, result.s, h)
        g = self._law.gamma_hat
        self.gamma_norm, self.gamma_norm_v, self.gamma_norm_omega = (_norm(g), _norm(g[:, 0]), _norm(g[:, 1]))


def _norm(a: np.ndarray) -> float:
    """``np.linalg.norm(a)`` (Frobenius, 2-norm of a vector) without its checks: the same
    ``sqrt(x . x)`` of the flattened array, the same bits."""
    x = a.ravel(order="K")
    return math.sqrt(x.dot(x))


COMPONENTS = {
    cls.__name__: cls
    for cls in (RobotPlant, ReducedPlant, IdealPlant, ReferenceTrajectory, KinematicController, AdaptiveFuzzyController)
}
