"""The push bisection (wbmc.push.max_impulse): its bracket grows no further than the largest
push a simulation takes (a robot that survives it is reported there, not a traceback), and it
brackets the survived impulse otherwise. The simulation is stubbed: only the search is tested."""

from __future__ import annotations

import math

import pytest

import wbmc.push as push
from wbmc.sim import PUSH_MAX_FORCE_N


@pytest.fixture
def survives_up_to(monkeypatch):
    """Pushes up to ``limit[0]`` [N s] survived; every impulse asked is recorded."""
    limit, asked = [math.inf], []

    def survives(sim, direction_deg, impulse, push_s, after_s, stepping):
        asked.append(impulse)
        return impulse <= limit[0]

    monkeypatch.setattr(push, "settle", lambda sim: sim)
    monkeypatch.setattr(push, "survives_push", survives)
    return limit, asked


@pytest.mark.parametrize("guess", [4.0, 15.0])  # (grown 3 times; once, past the largest)
def test_a_robot_that_survives_every_push_allowed_is_reported_at_the_largest(
    survives_up_to, guess
) -> None:
    _, asked = survives_up_to
    lo, hi = push.max_impulse(lambda: None, 0.0, guess, 4, 0.05)
    cap = PUSH_MAX_FORCE_N * 0.05  # 25 N s: a 500 N push of 0.05 s
    assert (lo, hi) == (cap, math.inf)
    assert max(asked) == cap


def test_the_bracket_holds_the_limit_below_the_largest_push(survives_up_to) -> None:
    limit, asked = survives_up_to
    limit[0] = 18.0
    lo, hi = push.max_impulse(lambda: None, 0.0, 10.0, 6, 0.05)
    assert max(asked) <= PUSH_MAX_FORCE_N * 0.05
    assert lo <= 18.0 < hi and hi - lo <= (25.0 - 10.0) / 2**6 + 1e-12
