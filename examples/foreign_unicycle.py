"""A plant as another tool would export it: the unicycle of unicycle_plant.py with its own
names, millimetres and degrees, and no unit declarations at all.

Plain pythonfmu stands in for "another tool" here (docs/plants.md):

    python -m pythonfmu build -f examples/foreign_unicycle.py -d build/examples
    fuzzyslip run scenarios/paper_case1.toml --plant build/examples/ForeignUnicycle.fmu \
        --plant-map tau_left=TorqueL:N.m --plant-map tau_right=TorqueR:N.m --plant-map x=PosX:mm ...
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ForeignUnicycle(Fmi2Slave):
    """Dynamic unicycle in millimetres and degrees (same dynamics as UnicyclePlant)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.TorqueL = self.TorqueR = 0.0
        self.PosX = self.PosY = self.Heading = self.Speed = self.YawRate = 0.0
        for name in ("TorqueL", "TorqueR"):
            self.register_variable(Real(name, causality=Fmi2Causality.input, description="side torque"))
        for name in ("PosX", "PosY", "Heading", "Speed", "YawRate"):
            self.register_variable(Real(name, causality=Fmi2Causality.output, description="pose or velocity"))

    def do_step(self, current_time, step_size):
        h, r, mass, inertia, track, damping = step_size, 0.0965, 18.0, 0.55, 0.386, 0.5
        v, omega = self.Speed / 1000.0, math.radians(self.YawRate)
        v = (v + h * (self.TorqueL + self.TorqueR) / r / mass) / (1.0 + h * damping)
        omega = (omega + h * (self.TorqueR - self.TorqueL) * track / (2.0 * r) / inertia) / (1.0 + h * damping)
        phi = math.radians(self.Heading) + h * omega
        self.PosX += 1000.0 * h * v * math.cos(phi)
        self.PosY += 1000.0 * h * v * math.sin(phi)
        self.Heading, self.Speed, self.YawRate = math.degrees(phi), 1000.0 * v, math.degrees(omega)
        return True
