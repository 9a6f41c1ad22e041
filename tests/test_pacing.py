"""The real-time pacer: the steps due on its clock, and how long the loop sleeps until a batch
of ticks is due (checked against the closed form on a clock of the test's own)."""

from __future__ import annotations

import pytest

from wbmc.pacing import Pacer


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_the_wait_is_until_the_batch_is_due_within_its_bounds() -> None:
    clock = Clock()
    pacer = Pacer(clock, max_lag_s=0.25)
    pacer.restart(sim_time=2.0)  # sim 2.0 s at wall 100.0 s
    # 10 ms of ticks from sim 2.0 s are due at wall 100.01 s: 8 ms from wall 100.002 s
    assert pacer.wait_s(100.002, 2.0, 0.010, 0.002, 0.01) == pytest.approx(0.008)
    # behind the clock: the shortest wait (the loop steps what is due first)
    assert pacer.wait_s(100.05, 2.0, 0.010, 0.002, 0.01) == 0.002
    # far ahead (a batch of 50 ms): the longest wait, requests are served in between
    assert pacer.wait_s(100.0, 2.0, 0.050, 0.002, 0.01) == 0.01
    # slow motion: a quarter of the speed, 10 ms of ticks are due after 40 ms of wall time
    pacer.speed = 0.25
    assert pacer.wait_s(100.0, 2.0, 0.010, 0.0, 1.0) == pytest.approx(0.04)


def test_steps_due_follow_the_clock_and_drop_a_debt_beyond_the_lag() -> None:
    clock = Clock()
    pacer = Pacer(clock, max_lag_s=0.1)
    pacer.restart(sim_time=0.0)
    assert pacer.steps_due(100.0105, 0.0, 0.001) == 10
    assert pacer.steps_due(101.0, 0.0, 0.001) == 100  # 1 s behind: 0.1 s of it kept
    assert pacer.steps_due(101.0, 0.1, 0.001) == 0  # caught up with what was kept
