"""Progress that suits long work: a line every few seconds where stderr is not a terminal, with
the rate and the time left; a study's failures counted (the clock is the test's)."""

import io

from fuzzyslip.cli import common


class FakeClock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def test_a_line_every_interval_with_the_rate_and_the_time_left(monkeypatch):
    clock, err = FakeClock(), io.StringIO()
    monkeypatch.setattr(common.time, "monotonic", clock)
    monkeypatch.setattr(common.sys, "stderr", err)
    bar = common.ProgressBar("hour")
    n = 3_600_000
    for k in range(0, n, 1000):  # 3600 reports, 1/32 s apart (exact in binary): 112.5 s in all
        clock.now += 1 / 32
        bar(k, n)
    lines = err.getvalue().splitlines()
    # a line at 5, 10, ... 110 s: 22, not one per report
    assert len(lines) == 22
    assert lines[0] == "hour: 4 % (159000 of 3600000 steps, 3.18e+04 steps/s, 108 s left)"
    assert lines[-1].startswith("hour: 98 % (3519000 of 3600000 steps, ")
    bar(n, n)  # the end writes no line of its own: the command's summary follows
    assert len(err.getvalue().splitlines()) == len(lines)


def test_a_study_says_how_many_points_failed(monkeypatch):
    clock, err = FakeClock(), io.StringIO()
    monkeypatch.setattr(common.time, "monotonic", clock)
    monkeypatch.setattr(common.sys, "stderr", err)
    bar = common.ProgressBar("design", unit="runs")
    clock.now += 6.0
    bar(3, 12, 1)
    clock.now += 6.0
    bar(6, 12, 0)
    assert err.getvalue().splitlines() == [
        "design: 25 % (3 of 12 runs, 1 failed, 2 s per run, 18 s left)",
        "design: 50 % (6 of 12 runs, 2 s per run, 12 s left)",
    ]


def test_on_a_terminal_the_bar_is_redrawn_in_place(monkeypatch):
    clock, err = FakeClock(), io.StringIO()
    err.isatty = lambda: True
    monkeypatch.setattr(common.time, "monotonic", clock)
    monkeypatch.setattr(common.sys, "stderr", err)
    bar = common.ProgressBar("run")
    clock.now += 1.0
    bar(500, 1000)
    clock.now += 1.0
    bar(1000, 1000)
    text = err.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and "\n" not in text[:-1]
    assert "[###############...............]  50.0 % (500 of 1000 steps, 500 steps/s, 1 s left)" in text
