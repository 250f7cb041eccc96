"""Fault-injection FMUs for the reliability tests (built with pythonfmu in the test)."""

from pathlib import Path

SLAVE = """
import math
import time
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String


class Faulty(Fmi2Slave):
    description = "fault injection: mode raise | discard | nan | hang | none from fail_time on; hang_on_set: u hangs"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = "none"
        self.fail_time = 0.5
        self.y = 0.0
        self.register_variable(String("mode", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                      description="fault to inject"))
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description="time of the fault"))
        self.register_variable(Real("y", causality=Fmi2Causality.output, description="signal"))
        self.u = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, description="an input (an event's target)",
                                    setter=self._set_u))

    def _set_u(self, value):
        if self.mode == "hang_on_set":
            time.sleep(3600)
        self.u = value

    def do_step(self, t, h):
        if t + 1e-12 >= self.fail_time:
            if self.mode == "raise":
                raise RuntimeError(f"injected failure at t = {t}")
            if self.mode == "discard":
                return False
            if self.mode == "nan":
                self.y = math.nan
                return True
            if self.mode == "hang":
                time.sleep(3600)
        self.y = t + h
        return True
"""


def build_faulty(folder: Path) -> Path:
    """Built as a user's slave script is (``fuzzyslip build``): pythonfmu behind our status shim,
    which keeps its messages and statuses here but releases pythonfmu's interpreter state in order
    at process exit (pythonfmu 0.7's own teardown corrupts the heap now and then: docs/fmus.md)."""
    from fuzzyslip.models.build import build_slave_fmu

    script = folder / "Faulty.py"
    script.write_text(SLAVE)
    return build_slave_fmu(script, folder)


def faulty_scenario(folder: Path, mode: str, fail_time=0.5, stop=2.0, timeout=None, event_time=None) -> Path:
    event = (
        ""
        if event_time is None
        else f'[[events]]\ntime = {event_time}\nvariable = "faulty.u"\naction = "set"\nvalue = 1.0\n'
    )
    text = f'''
name = "faulty_{mode}"
[run]
stop_time = {stop}
step = 0.001
{"" if timeout is None else f"step_timeout = {timeout}"}
[instances.faulty]
fmu = "Faulty.fmu"
start = {{ mode = "{mode}", fail_time = {fail_time} }}
{event}'''
    path = folder / f"faulty_{mode}.toml"
    path.write_text(text)
    return path
