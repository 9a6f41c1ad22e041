"""The one-step capture limit with crossing steps allowed: the swing sole may land anywhere
within the leg's reach, in front of, behind or across the stance sole, as long as the two
soles stay ``clearance`` apart (a crossover step, collision-free at the feet).

What the stepping attractor may do (:func:`wbmc.stepping.steps.one_step_limit_by_feet`) keeps
the swing sole on its own side of the stance sole (``min_width``). Sideways that leaves no step
that gains; a crossing step is the usual answer (people cross one foot over the other). This
module measures what it could gain for a robot's own feet and reach, so the bench can say
whether building one is worth it:

    J_x = m omega (d_s + L_x exp(-omega swing_s)),   the better foot's

``d_s`` as in :func:`~wbmc.stepping.steps.stance_and_reach`, ``L_x`` how far past it along the
push the swing sole's far edge can get with the sole's centre in the disc of radius
``max_step`` about where it stands, outside the stance sole grown by the swing sole and
``clearance`` (their Minkowski sum: where the swing sole's centre would make the soles closer
than ``clearance``). The disc less a convex polygon: the maximum of ``x . u`` is at the disc's
own farthest point when that is allowed, else on the polygon's boundary inside the disc.
"""

from __future__ import annotations

import math

import numpy as np

from wbmc.stepping.steps import StepLimits, halfplanes, offset_polygon
from wbmc.stepping.support import convex_hull


def forbidden_centres(
    stance_corners: np.ndarray, swing_offsets: np.ndarray, clearance: float
) -> np.ndarray:
    """Where the swing sole's centre may not be (a convex CCW polygon, k x 2): the stance
    sole's corners (4 x 2) plus the swing sole's corners about its centre reflected (the
    Minkowski sum of the two soles), grown by ``clearance`` [m] (edges moved out)."""
    sums = np.array([p - o for p in np.asarray(stance_corners)[:, :2] for o in swing_offsets])
    return offset_polygon(convex_hull(sums), -float(clearance))


def _allowed(x: np.ndarray, polygon: np.ndarray) -> bool:
    """Outside the convex CCW ``polygon`` or on its boundary (within 1e-12 m): some edge's
    line distance (:func:`~wbmc.stepping.steps.halfplanes`, positive inside) is not positive."""
    normals, offsets = halfplanes(polygon)
    return bool(np.min(normals @ x - offsets) <= 1e-12)


def crossing_far(start: np.ndarray, radius: float, forbidden: np.ndarray, u: np.ndarray) -> float:
    """The largest ``x . u`` over the disc ``|x - start| <= radius`` outside the convex
    polygon ``forbidden`` (-inf when the whole disc is inside it)."""
    start = np.asarray(start, dtype=float)
    top = start + radius * u
    candidates = [top] if _allowed(top, forbidden) else []
    for a, b in zip(forbidden, np.roll(forbidden, -1, axis=0), strict=True):
        # the edge's points in the disc: a + t (b - a), t in [0, 1], |x - start| <= radius
        d, f = b - a, a - start
        qa, qb, qc = float(d @ d), 2.0 * float(f @ d), float(f @ f) - radius * radius
        disc = qb * qb - 4.0 * qa * qc
        if disc < 0.0 or qa == 0.0:
            continue
        lo, hi = (-qb - math.sqrt(disc)) / (2 * qa), (-qb + math.sqrt(disc)) / (2 * qa)
        lo, hi = max(lo, 0.0), min(hi, 1.0)
        if lo <= hi:  # (linear along the edge: its ends are the extremes)
            candidates += [a + lo * d, a + hi * d]
    return max((float(c @ u) for c in candidates), default=-math.inf)


def one_step_limit_crossing(
    com_xy: np.ndarray,
    direction: np.ndarray,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    limits: StepLimits,
    omega: float,
    mass: float,
    clearance: float = 0.02,
) -> dict[str, float | str]:
    """The one-step capture limit [N s] of a push along ``direction`` when the swing sole may
    land anywhere in reach with the soles ``clearance`` [m] apart (see the module
    docstring): ``limit_Ns``, the stepping ``swing`` sole, ``d_stance_m`` and ``reach_m``
    (``L_x``). ``soles``: each sole's (centre, 4 corners), world x-y [m]."""
    u = np.asarray(direction, dtype=float)[:2]
    u = u / np.linalg.norm(u)
    c = float(np.asarray(com_xy, dtype=float)[:2] @ u)
    best: dict[str, float | str] = {"limit_Ns": -math.inf, "swing": "", "d_stance_m": 0.0,
                                    "reach_m": 0.0}  # fmt: skip
    for swing in sorted(soles):
        stance = next(f for f in soles if f != swing)
        q_st = np.asarray(soles[stance][1], dtype=float)
        c_sw, q_sw = (np.asarray(x, dtype=float) for x in soles[swing])
        d_s = float(np.max(q_st[:, :2] @ u)) - c
        offsets = q_sw[:, :2] - c_sw[:2]
        forbidden = forbidden_centres(q_st, offsets, clearance)
        centre_far = crossing_far(c_sw[:2], limits.max_step, forbidden, u)
        far = centre_far + float(np.max(offsets @ u)) - c
        reach = max(0.0, far - d_s)
        limit = mass * omega * (d_s + reach * math.exp(-omega * limits.swing_s))
        if limit > float(best["limit_Ns"]):
            best = {"limit_Ns": limit, "swing": swing, "d_stance_m": d_s, "reach_m": reach}
    return best


__all__ = ["crossing_far", "forbidden_centres", "one_step_limit_crossing"]
