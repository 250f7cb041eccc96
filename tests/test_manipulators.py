"""The event manipulator (fuzzyslip.cosim.manipulators) on its own: what it writes at each point,
for set, bias and ramp events, against values worked out by hand."""

import math

import pytest

from fuzzyslip.cosim.manipulators import EventManipulator
from fuzzyslip.cosim.scenario import Event


def event(time, action, value, duration=0.0, variable="k"):
    return Event(time=time, instance="b", variable=variable, action=action, value=value, duration=duration)


def test_nothing_is_written_before_an_event_and_next_time_says_when():
    values = {"k": 2.0}
    manipulator = EventManipulator([event(0.5, "set", 7.0)], lambda inst, var: values[var])
    assert manipulator.next_time == pytest.approx(0.5 - 1e-9, abs=1e-15)
    assert manipulator.writes_at(0.49) == []
    assert manipulator.writes_at(0.5) == [("b", "k", 7.0)]
    assert manipulator.next_time == math.inf and manipulator.writes_at(0.6) == []


def test_an_event_fires_at_the_first_point_not_before_its_time_despite_rounding():
    manipulator = EventManipulator([event(12.0, "set", 1.0)], lambda inst, var: 0.0)
    # start + k h, as the master passes it (12 s on a 1 ms grid is k = 12000, rounded either way)
    assert manipulator.writes_at(0.0 + 11999 * 0.001) == []
    assert manipulator.writes_at(0.0 + 12000 * 0.001) == [("b", "k", 1.0)]
    late = EventManipulator([event(12.0, "set", 1.0)], lambda inst, var: 0.0)
    assert late.writes_at(12.0 - 2e-9) == [] and late.writes_at(12.0 - 0.5e-9) == [("b", "k", 1.0)]


def test_a_bias_adds_to_the_value_at_the_event():
    values = {"k": 0.03}
    manipulator = EventManipulator([event(1.0, "bias", 0.03)], lambda inst, var: values[var])
    assert manipulator.writes_at(1.0) == [("b", "k", 0.06)]


def test_a_ramp_moves_linearly_from_the_value_at_its_start():
    values = {"k": 1.0}
    manipulator = EventManipulator([event(0.3, "ramp", 3.0, duration=0.2)], lambda inst, var: values[var])
    assert manipulator.writes_at(0.2) == []
    assert manipulator.writes_at(0.3) == [("b", "k", 1.0)]
    assert manipulator.next_time == -math.inf  # a ramp in progress writes at every point
    values["k"] = 99.0  # what the FMU holds meanwhile does not matter: the base is the value at the start
    (write,) = manipulator.writes_at(0.4)
    assert write[2] == pytest.approx(2.0, abs=1e-15)
    (write,) = manipulator.writes_at(0.45)
    assert write[2] == pytest.approx(2.5, abs=1e-15)
    assert manipulator.writes_at(0.5) == [("b", "k", 3.0)]  # the end: the value itself
    assert manipulator.next_time == math.inf and manipulator.writes_at(0.6) == []


def test_a_ramp_that_is_past_its_end_at_the_next_point_ends_on_its_value():
    manipulator = EventManipulator([event(0.0, "ramp", -4.0, duration=0.05)], lambda inst, var: 2.0)
    assert manipulator.writes_at(0.0) == [("b", "k", 2.0)]
    assert manipulator.writes_at(0.1) == [("b", "k", -4.0)]
    assert manipulator.writes_at(0.2) == []


def test_events_come_in_time_order_and_together_at_one_point():
    values = {"k": 1.0, "u": 10.0}
    manipulator = EventManipulator(
        [event(0.2, "bias", 1.0, variable="u"), event(0.1, "set", 5.0), event(0.2, "set", 6.0)],
        lambda inst, var: values[var],
    )
    assert manipulator.writes_at(0.1) == [("b", "k", 5.0)]
    assert manipulator.next_time == pytest.approx(0.2 - 1e-9, abs=1e-15)
    assert sorted(manipulator.writes_at(0.2)) == [("b", "k", 6.0), ("b", "u", 11.0)]


def test_a_set_event_of_another_type_reads_nothing():
    def read(inst, var):
        raise AssertionError("a set event must not read its variable")

    manipulator = EventManipulator([event(0.0, "set", "label")], read)
    assert manipulator.writes_at(0.0) == [("b", "k", "label")]


def test_two_set_events_at_one_point_are_both_written_there():
    manipulator = EventManipulator([event(0.3, "set", 1.0), event(0.3, "set", 2.0, variable="u")], lambda i, v: 0.0)
    assert manipulator.writes_at(0.3) == [("b", "k", 1.0), ("b", "u", 2.0)]


def test_the_tolerance_is_inclusive():
    """An event 1e-9 s after a point (in floats, exactly the tolerance) fires at that point."""
    time = 1.0 + 1e-9
    manipulator = EventManipulator([event(time, "set", 4.0)], lambda i, v: 0.0)
    assert manipulator.writes_at(1.0) == [("b", "k", 4.0)]
