"""The one-step limit with crossing steps: against a brute-force search over the reach disc,
never below the non-crossing limit, and on COMAN's feet sideways: no crossing step gains."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbmc.stepping.crossing import crossing_far, forbidden_centres, one_step_limit_crossing
from wbmc.stepping.steps import StepLimits, one_step_limit_by_feet, sole_sides

HALF_LENGTH, HALF_WIDTH = 0.10, 0.05  # COMAN's sole [m]
OMEGA, MASS = 4.2552, 28.88


def _sole(cx: float, cy: float) -> tuple[np.ndarray, np.ndarray]:
    hl, hw = HALF_LENGTH, HALF_WIDTH
    corners = np.array([[cx + hl, cy + hw], [cx - hl, cy + hw], [cx - hl, cy - hw],
                        [cx + hl, cy - hw]])  # fmt: skip
    return np.array([cx, cy]), corners


SOLES = {"l_sole": _sole(0.0325, 0.0726), "r_sole": _sole(0.0325, -0.0726)}


def _brute_far(start: np.ndarray, radius: float, stance: np.ndarray, u: np.ndarray,
               clearance: float) -> float:  # fmt: skip
    """max x . u over a 0.5 mm grid of the disc, the two axis-aligned soles at least
    ``clearance`` apart (their gap along x or along y)."""
    best = -math.inf
    for x in np.arange(start[0] - radius, start[0] + radius + 1e-9, 0.0005):
        for y in np.arange(start[1] - radius, start[1] + radius + 1e-9, 0.0005):
            if math.hypot(x - start[0], y - start[1]) > radius:
                continue
            gap_x = abs(x - stance[0]) - 2 * HALF_LENGTH
            gap_y = abs(y - stance[1]) - 2 * HALF_WIDTH
            if max(gap_x, gap_y) < clearance:  # (separated along one axis by the clearance)
                continue
            best = max(best, x * u[0] + y * u[1])
    return best


@pytest.mark.parametrize("angle_deg", [0.0, 60.0, 90.0, 135.0, 250.0])
def test_the_farthest_landing_matches_a_search_of_the_disc(angle_deg) -> None:
    a = math.radians(angle_deg)
    u = np.array([math.cos(a), math.sin(a)])
    c_sw, q_sw = SOLES["r_sole"]
    c_st, q_st = SOLES["l_sole"]
    forbidden = forbidden_centres(q_st, q_sw - c_sw, 0.02)
    far = crossing_far(c_sw, 0.25, forbidden, u)
    # the square-cornered growth forbids the corners' 2 cm squares too: the search with the
    # same rule (a gap along an axis) agrees within its grid
    assert abs(far - _brute_far(c_sw, 0.25, c_st, u, 0.02)) < 1e-3


def test_crossing_never_holds_less_than_the_steps_on_its_own_side() -> None:
    """Every step the stepping attractor may take (its own side, at least min_width = 0.12 m =
    the two half widths plus 2 cm beside the stance sole) is a crossing-allowed one."""
    limits = StepLimits()
    com = np.array([0.0065, 0.0])
    for k in range(16):
        a = 2 * math.pi * k / 16
        u = np.array([math.cos(a), math.sin(a)])
        crossing = one_step_limit_crossing(com, u, SOLES, limits, OMEGA, MASS)
        own_side = one_step_limit_by_feet(com, u, SOLES, sole_sides(SOLES), limits, OMEGA, MASS)
        assert crossing["limit_Ns"] >= own_side["limit_Ns"] - 1e-9, k


def test_sideways_no_crossing_step_gains_on_comans_feet() -> None:
    """Pushed to the left, the right sole crossing over cannot get its far edge past the left
    sole's within 0.25 m (it must clear the left sole by going 22 cm forward or back): the
    limit is the feet in place's, m omega d_edge; with a 0.40 m reach it gains."""
    com = np.array([0.0065, 0.0])
    u = np.array([0.0, 1.0])
    d_edge = 0.0726 + HALF_WIDTH - com[1]
    at_reach = one_step_limit_crossing(com, u, SOLES, StepLimits(), OMEGA, MASS)
    assert at_reach["reach_m"] == 0.0
    assert math.isclose(at_reach["limit_Ns"], MASS * OMEGA * d_edge, rel_tol=1e-12)
    longer = one_step_limit_crossing(com, u, SOLES, StepLimits(max_step=0.40), OMEGA, MASS)
    assert longer["swing"] == "r_sole" and longer["reach_m"] > 0.05
