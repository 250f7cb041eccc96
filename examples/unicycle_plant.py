"""A plant of your own: a dynamic unicycle with first-order wheel drives (not one of ours).

Build, check and run it (docs/plants.md):

    fuzzyslip build-fmu examples/unicycle_plant.py --out build/examples
    fuzzyslip check-plant build/examples/UnicyclePlant.fmu
    fuzzyslip run scenarios/paper_case1.toml --plant build/examples/UnicyclePlant.fmu

Every variable is declared once, in ``signals``: name, causality, unit, description and
start value. The line ``class UnicyclePlant(Fmi2Slave):`` must keep that form (pythonfmu's
loader looks for it), hence the import alias.
"""

import math

from fuzzyslip_models.slave import PlantSlave as Fmi2Slave
from fuzzyslip_models.slave import Signal


class UnicyclePlant(Fmi2Slave):
    description = "Dynamic unicycle: side torques drive speed and yaw rate through wheel inertia, no slip"
    signals = (
        Signal("tau_left", "input", "N.m", "total drive torque of the left side"),
        Signal("tau_right", "input", "N.m", "total drive torque of the right side"),
        Signal("x", "output", "m", "x of the axle centre in the world frame"),
        Signal("y", "output", "m", "y of the axle centre in the world frame"),
        Signal("phi", "output", "rad", "heading, continuous"),
        Signal("v_meas", "output", "m/s", "longitudinal speed"),
        Signal("omega_meas", "output", "rad/s", "yaw rate"),
        Signal("mass", "parameter", "kg", "total mass", start=18.0),
        Signal("yaw_inertia", "parameter", "kg.m2", "yaw inertia", start=0.55),
        Signal("wheel_radius", "parameter", "m", "wheel radius", start=0.0965),
        Signal("track_width", "parameter", "m", "distance between the left and right wheels", start=0.386),
        Signal("damping", "parameter", "1/s", "viscous speed and yaw-rate damping", start=0.5),
    )

    def do_step(self, current_time, step_size):
        # semi-implicit Euler: velocities from the torques, then the pose from the new velocities
        h, r = step_size, self.wheel_radius
        force = (self.tau_left + self.tau_right) / r
        moment = (self.tau_right - self.tau_left) * self.track_width / (2.0 * r)
        self.v_meas = (self.v_meas + h * force / self.mass) / (1.0 + h * self.damping)
        self.omega_meas = (self.omega_meas + h * moment / self.yaw_inertia) / (1.0 + h * self.damping)
        self.phi += h * self.omega_meas
        self.x += h * self.v_meas * math.cos(self.phi)
        self.y += h * self.v_meas * math.sin(self.phi)
        return True
