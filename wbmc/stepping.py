"""Stepping past the feet-in-place limit (issue 24): the capture point, the region the feet in
place can recover, the step choice and the one-step capture limit.

The linear inverted pendulum (LIP) of the CoM at height ``z_c`` over a flat floor:

    omega = sqrt(g / z_c),   xi = c + cd / omega            (the instantaneous capture point)

With the centre of pressure held at p, ``xi(t) = p + (xi_0 - p) exp(omega t)``: the capture
point runs away from p. The feet in place recover while xi stays in the support polygon shrunk
by a margin (:func:`in_recoverable_region`); beyond it a step is chosen (:func:`choose_step`):

* **which foot**: a foot already off the floor (the unloaded one), else the foot on the side
  of the capture point's lateral excursion (the stance foot is then the other one);
* **where**: the capture point predicted at touchdown about the stance foot's nearest sole
  point, plus ``step_margin`` along the excursion; limited by the leg's reach (``max_step``
  from where the foot stands), by not crossing the other foot (at least ``min_width`` beside
  the stance foot, at most ``max_width``), the swing lasting at least ``swing_s``.

The one-step capture limit (:func:`one_step_limit`; Koolen et al. 2012, Part 1, Eq. for d_1 with
a finite foot; Pratt et al. 2006): with the CoP on the polygon's edge, a push leaving the
capture point ``e`` beyond the edge is caught by one step of reach ``l_max`` beyond that edge,
taken after ``t_s``, when ``e exp(omega t_s) <= l_max``:

    J_1 = m omega (d_edge + l_max exp(-omega t_s))           (J_0 = m omega d_edge: feet in place)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G = 9.81  # [m/s^2]


def omega_of(z_c: float) -> float:
    """The LIP's natural frequency [1/s] for a CoM height ``z_c`` [m] above the floor."""
    if not (math.isfinite(z_c) and z_c > 0.0):
        raise ValueError(f"z_c: must be a finite height > 0 m, got {z_c!r}")
    return math.sqrt(G / z_c)


def capture_point(com_world: np.ndarray, com_vel_world: np.ndarray) -> np.ndarray:
    """The instantaneous capture point ``xi = c + cd / omega`` (2D, world x-y) [m], omega from
    the CoM's own height (floor at z = 0)."""
    c = np.asarray(com_world, dtype=float)
    cd = np.asarray(com_vel_world, dtype=float)
    return c[:2] + cd[:2] / omega_of(float(c[2]))


def offset_polygon(hull: np.ndarray, margin: float) -> np.ndarray:
    """A convex CCW polygon (k x 2) with every edge moved ``margin`` [m] inward (outward for a
    negative margin): the region drawn on the floor. Empty (0 x 2) when it shrinks away."""
    pts = np.asarray(hull, dtype=float)[:, :2]
    k = len(pts)
    if k < 3:
        return np.zeros((0, 2))
    lines = []  # (point on the moved edge, its direction)
    for a, b in zip(pts, np.roll(pts, -1, axis=0), strict=True):
        edge = b - a
        u = edge / np.linalg.norm(edge)
        lines.append((a + margin * np.array([-u[1], u[0]]), u))
    out = []
    for i in range(k):
        (p0, u0), (p1, u1) = lines[i - 1], lines[i]
        mat = np.column_stack([u0, -u1])
        if abs(np.linalg.det(mat)) < 1e-12:
            out.append(p1)
            continue
        s, _ = np.linalg.solve(mat, p1 - p0)
        out.append(p0 + s * u0)
    poly = np.array(out)
    if margin <= 0:
        return poly
    # past the polygon's inradius the moved edges cross (the result turns inside out):
    # nothing is left when a vertex is not margin inside the original
    from wbmc.support import signed_distance_inside

    hull = convex_hull_ccw(pts)
    if any(signed_distance_inside(v, hull) < margin - 1e-9 for v in poly):
        return np.zeros((0, 2))
    return poly


def convex_hull_ccw(points: np.ndarray) -> np.ndarray:
    from wbmc.support import convex_hull

    return convex_hull(points)


def in_recoverable_region(xi: np.ndarray, hull: np.ndarray, margin: float) -> bool:
    """Whether the capture point lies in the support polygon shrunk by ``margin`` [m] (what
    the feet in place can recover)."""
    pts = np.asarray(hull, dtype=float)
    if len(pts) < 3:
        return False
    # inside a convex CCW polygon the distance to its boundary is the least distance to its
    # edges' lines (outside, some line's is negative): one vector expression, every tick
    edges = np.roll(pts, -1, axis=0) - pts
    inward = np.column_stack([-edges[:, 1], edges[:, 0]]) / np.hypot(edges[:, 0], edges[:, 1])[:, None]
    p = np.asarray(xi, dtype=float)[:2]
    return bool(np.min(np.einsum("ij,ij->i", inward, p - pts)) >= margin)


def nearest_in_rectangle(point: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The point of a convex polygon (a sole's 4 corners, 2D) nearest to ``point`` (itself if
    inside)."""
    from wbmc.support import convex_hull, signed_distance_inside

    hull = convex_hull(corners)
    p = np.asarray(point, dtype=float)[:2]
    if signed_distance_inside(p, hull) >= 0:
        return p.copy()
    best, best_d = p, np.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        edge = b - a
        t = float(np.clip((p - a) @ edge / (edge @ edge), 0.0, 1.0))
        q = a + t * edge
        d = float(np.linalg.norm(p - q))
        if d < best_d:
            best, best_d = q, d
    return best


@dataclass(frozen=True)
class StepLimits:
    """Where a foot may step.

    Attributes:
        step_margin: how far past the predicted capture point the sole's centre lands [m].
        max_step: the leg's reach: at most this far from where the foot stands [m].
        min_width: the sole's centre at least this far beside the stance sole's centre, on
            its own side (the feet do not cross) [m]; max_width: at most this far [m].
        swing_s: the minimum step time: lift-off to touchdown [s].
    """

    step_margin: float = 0.03
    max_step: float = 0.25
    min_width: float = 0.12
    max_width: float = 0.35
    swing_s: float = 0.3


@dataclass(frozen=True)
class StepChoice:
    """A chosen step: the swing foot (a sole site), the stance foot, and the swing sole's
    centre at touchdown (world x-y) [m]."""

    swing: str
    stance: str
    target_xy: np.ndarray
    xi_at_touchdown: np.ndarray


def swing_foot_for(
    xi: np.ndarray,
    centres: dict[str, np.ndarray],
    lateral: dict[str, float],
    touching: tuple[str, ...],
    deadband: float = 0.02,
) -> str:
    """Which foot steps: the foot on the side of the capture point's lateral excursion from
    the feet's midpoint; within ``deadband`` [m] of the midline (a push to the front or back),
    the unloaded one (off the floor) when just one is, else the left one. ``centres``: each
    sole's centre (2D) [m]; ``lateral``: each foot's side (+1 left, -1 right)."""
    feet = sorted(centres)
    left = next(s for s in feet if lateral[s] > 0)
    right = next(s for s in feet if lateral[s] < 0)
    mid = 0.5 * (centres[left] + centres[right])
    y_axis = centres[left] - centres[right]
    y_axis = y_axis / np.linalg.norm(y_axis)
    excursion = float((np.asarray(xi, dtype=float)[:2] - mid) @ y_axis)
    if abs(excursion) < deadband:
        off = [s for s in feet if s not in touching]
        if len(off) == 1:
            return off[0]
    return left if excursion >= 0.0 else right


def choose_step(
    xi: np.ndarray,
    omega: float,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    side: dict[str, float],
    touching: tuple[str, ...],
    limits: StepLimits,
    remaining_s: float | None = None,
    swing: str | None = None,
    start_xy: np.ndarray | None = None,
) -> StepChoice:
    """The step for a capture point ``xi`` (2D) [m] (see the module docstring).

    Args:
        omega: the LIP's [1/s].
        soles: each sole's (centre (2D) [m], 4 corners (4 x 2) [m]), world.
        side: each sole's side, +1 left, -1 right.
        touching: the soles on the floor now.
        remaining_s: the time left to touchdown [s] (default: ``limits.swing_s``).
        swing: the swing foot when already chosen (a replanned step keeps its foot).
        start_xy: the swing sole's centre at lift-off (default: where it is now), the reach's
            origin.
    """
    centres = {s: c for s, (c, _) in soles.items()}
    foot = swing or swing_foot_for(xi, centres, side, touching)
    stance = next(s for s in soles if s != foot)
    t_left = limits.swing_s if remaining_s is None else max(0.0, remaining_s)
    xi = np.asarray(xi, dtype=float)[:2]
    cop = nearest_in_rectangle(xi, soles[stance][1])
    xi_td = cop + (xi - cop) * math.exp(omega * t_left)  # the LIP about the stance sole
    direction = xi_td - cop
    norm = float(np.linalg.norm(direction))
    u = direction / norm if norm > 1e-9 else np.zeros(2)
    target = xi_td + limits.step_margin * u
    # the leg's reach from where the foot stood at lift-off
    start = centres[foot] if start_xy is None else np.asarray(start_xy, dtype=float)
    move = target - start
    dist = float(np.linalg.norm(move))
    if dist > limits.max_step:
        target = start + move * (limits.max_step / dist)
    # not crossing the other foot: the lateral offset from the stance sole, in its frame
    c_st = centres[stance]
    fwd = _forward(soles[stance][1])
    lat = np.array([-fwd[1], fwd[0]]) * side[foot]  # toward the swing foot's own side
    rel = target - c_st
    width = float(np.clip(rel @ lat, limits.min_width, limits.max_width))
    target = c_st + float(rel @ fwd) * fwd + width * lat
    return StepChoice(foot, stance, target, xi_td)


def sole_sides(soles: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
    """Each of two soles' side, +1 left, -1 right: the one left of the other along the
    soles' mean forward axis. ``soles``: (centre, corners) each, as :func:`choose_step`'s."""
    if len(soles) != 2:
        raise ValueError(f"soles: stepping needs two soles, got {len(soles)}")
    (a, (ca, qa)), (b, (cb, qb)) = sorted(soles.items())
    fwd = _forward(qa) + _forward(qb)
    cross = float(fwd[0] * (ca - cb)[1] - fwd[1] * (ca - cb)[0])
    return {a: 1.0, b: -1.0} if cross >= 0 else {a: -1.0, b: 1.0}


def _forward(corners: np.ndarray) -> np.ndarray:
    """A sole's forward axis (2D unit) from its corners (ordered as box_sole_corners:
    +x+y, -x+y, -x-y, +x-y)."""
    c = np.asarray(corners, dtype=float)[:, :2]
    fwd = (c[0] + c[3]) - (c[1] + c[2])
    return fwd / np.linalg.norm(fwd)


def one_step_limit(mass: float, omega: float, edge_m: float, l_max: float, t_s: float) -> float:
    """The one-step capture limit [N s] (Koolen et al. 2012): ``m omega (d_edge + l_max
    exp(-omega t_s))``; ``l_max``: the step's reach beyond the polygon's edge [m], ``t_s``:
    the minimum step time [s]."""
    for name, value in (("mass", mass), ("omega", omega), ("l_max", l_max), ("t_s", t_s)):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
    return mass * omega * (edge_m + l_max * math.exp(-omega * t_s))


__all__ = [
    "G",
    "StepChoice",
    "StepLimits",
    "capture_point",
    "choose_step",
    "in_recoverable_region",
    "nearest_in_rectangle",
    "offset_polygon",
    "omega_of",
    "one_step_limit",
    "sole_sides",
    "swing_foot_for",
]
