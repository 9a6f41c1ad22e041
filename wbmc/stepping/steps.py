"""Stepping past the feet-in-place limit: the capture point, the region the feet in
place can recover, the step choice and the one-step capture limit.

The linear inverted pendulum (LIP) of the CoM at height ``z_c`` over a flat floor:

    omega = sqrt(g / z_c),   xi = c + cd / omega            (the instantaneous capture point)

With the centre of pressure held at p, ``xi(t) = p + (xi_0 - p) exp(omega t)``: the capture
point runs away from p. The feet in place recover while xi stays in the support polygon shrunk
by a margin (:func:`in_recoverable_region`); beyond it a step is chosen (:func:`choose_step`):

* **which foot**: the one whose step catches the most (:func:`best_swing`, the rule of the
  one-step limit :func:`one_step_limit_by_feet`): diagonally the unloaded one;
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


def offset_polygon(hull: np.ndarray, margin: float | np.ndarray) -> np.ndarray:
    """A convex CCW polygon (k x 2) with every edge moved ``margin`` [m] inward (outward for a
    negative margin; an array: each edge its own, edge i from vertex i to i + 1): the region
    drawn on the floor. Empty (0 x 2) when it shrinks away. Vertex i is where the moved edges
    i-1 and i meet (``n . p = b + margin``, Cramer's rule)."""
    pts = np.asarray(hull, dtype=float)[:, :2]
    if len(pts) < 3:
        return np.zeros((0, 2))
    normals, offsets = halfplanes(pts)
    m = np.broadcast_to(np.asarray(margin, dtype=float), (len(pts),))
    n0, n1 = _rolled(normals, 1), normals  # edges i-1 and i
    c0, c1 = _rolled(offsets + m, 1), offsets + m
    det = n0[:, 0] * n1[:, 1] - n0[:, 1] * n1[:, 0]
    parallel = np.abs(det) < 1e-12
    safe = np.where(parallel, 1.0, det)
    poly = np.empty_like(pts)
    poly[:, 0] = (c0 * n1[:, 1] - c1 * n0[:, 1]) / safe
    poly[:, 1] = (n0[:, 0] * c1 - n1[:, 0] * c0) / safe
    if parallel.any():  # a straight corner: on edge i
        poly[parallel] = pts[parallel] + m[parallel, None] * n1[parallel]
    if np.max(m) > 0 and np.min(poly @ normals.T - offsets - m) < -1e-9:
        # past the polygon's inradius the moved edges cross (the result turns inside out):
        # nothing is left when a vertex is not its edge's margin inside every edge
        return np.zeros((0, 2))
    return poly


def edge_margins(
    normals: np.ndarray, margin: float, heading: np.ndarray, front_margin: float
) -> np.ndarray:
    """Each edge's margin of the feet-in-place region [m]: ``margin``, plus ``front_margin``
    times how squarely the edge faces ``heading`` (the feet's forward direction, x-y: its
    outward normal's component along it; nothing for an edge that faces back or sideways). In
    front the push rolls the feet onto their toes before the capture point reaches the edge:
    the region ends sooner there, and so a step comes sooner."""
    facing = -(np.asarray(normals, dtype=float) @ np.asarray(heading, dtype=float))
    return margin + front_margin * np.maximum(0.0, facing)


def region_distance(
    planes: tuple[np.ndarray, np.ndarray],
    xi: np.ndarray,
    margin: float,
    heading: np.ndarray,
    front_margin: float,
) -> float:
    """How far inside the feet-in-place region ``xi`` is [m] (negative: outside): the least
    over the support polygon's edges (``planes``: :func:`halfplanes`) of its distance to the
    edge less that edge's margin (:func:`edge_margins`)."""
    normals, offsets = planes
    inside = normals @ np.asarray(xi, dtype=float)[:2] - offsets
    return float(np.min(inside - edge_margins(normals, margin, heading, front_margin)))


def _rolled(a: np.ndarray, shift: int) -> np.ndarray:
    """``np.roll(a, shift, axis=0)`` for ``shift`` 1 (row i the one before it) or -1 (the
    one after it), without np.roll's cost (~10 us on a few rows)."""
    out = np.empty_like(a)
    if shift == 1:
        out[1:], out[0] = a[:-1], a[-1]
    else:
        out[:-1], out[-1] = a[1:], a[0]
    return out


def halfplanes(hull: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A convex CCW polygon as half-planes ``n_i . p >= b_i`` (``n_i`` its edges' inward unit
    normals): ``n . p - b`` is then each edge line's distance, positive inside."""
    pts = np.asarray(hull, dtype=float)
    edges = _rolled(pts, -1) - pts  # to the next vertex
    length = np.hypot(edges[:, 0], edges[:, 1])
    normals = np.empty_like(pts)
    normals[:, 0] = -edges[:, 1] / length
    normals[:, 1] = edges[:, 0] / length
    return normals, normals[:, 0] * pts[:, 0] + normals[:, 1] * pts[:, 1]


def in_recoverable_region(xi: np.ndarray, hull: np.ndarray, margin: float) -> bool:
    """Whether the capture point lies in the support polygon shrunk by ``margin`` [m] (what
    the feet in place can recover)."""
    if len(hull) < 3:
        return False
    # inside a convex polygon the distance to its boundary is the least distance to its edges'
    # lines (outside, some line's is negative): the region test with no front margin
    return region_distance(halfplanes(hull), xi, margin, np.zeros(2), 0.0) >= 0.0


def nearest_in_rectangle(point: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The point of a convex polygon (a sole's 4 corners, 2D) nearest to ``point`` (itself if
    inside)."""
    from wbmc.stepping.support import convex_hull, nearest_on_boundary

    p = np.asarray(point, dtype=float)[:2]
    q, outside = nearest_on_boundary(p, convex_hull(corners))
    return q if outside else p.copy()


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


def _excursion(
    xi: np.ndarray, soles: dict[str, tuple[np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, np.ndarray]:
    """The feet's midpoint (2D) [m] and the unit direction of the capture point ``xi`` from it
    (+x when ``xi`` is there)."""
    mid = np.mean([c for c, _ in soles.values()], axis=0)
    u = np.asarray(xi, dtype=float)[:2] - mid
    norm = float(np.linalg.norm(u))
    return mid, (u / norm if norm > 1e-9 else np.array([1.0, 0.0]))


def _swing_scores(
    mid: np.ndarray,
    u: np.ndarray,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    side: dict[str, float],
    limits: StepLimits,
    omega: float,
    t_left: float,
) -> tuple[str, float]:
    """The foot whose step catches the most along ``u`` and how far past ``mid`` it catches
    [m]: ``d_s + L_s exp(-omega t)`` (:func:`stance_and_reach`)."""
    best, best_score = "", -math.inf
    for swing in sorted(soles):  # a later foot must catch more by 1e-9 m (rounding ties)
        d_s, reach = stance_and_reach(swing, mid, u, soles, side, limits)
        score = d_s + reach * math.exp(-omega * t_left)
        if score > best_score + 1e-9:
            best, best_score = swing, score
    return best, best_score


def best_swing(
    xi: np.ndarray,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    side: dict[str, float],
    limits: StepLimits,
    omega: float,
    t_left: float,
) -> str:
    """Which foot steps: the one whose step catches the most, ``d_s + L_s exp(-omega t)``
    along the capture point's excursion from the feet's midpoint (:func:`stance_and_reach`,
    the rule of :func:`one_step_limit_by_feet`): in a push to the front or back either
    (the first by name on a tie), diagonally the unloaded one, stepping past the loaded one."""
    mid, u = _excursion(xi, soles)
    return _swing_scores(mid, u, soles, side, limits, omega, t_left)[0]


def step_gain(
    xi: np.ndarray,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    side: dict[str, float],
    limits: StepLimits,
    omega: float,
    hull: np.ndarray,
) -> float:
    """How much farther [m] the best step catches than the feet in place, along the capture
    point's excursion from the feet's midpoint: :func:`best_swing`'s score (a step of
    ``limits.swing_s``) less the support polygon's (``hull``, k x 2) extent past the midpoint.
    0 in a sideways push, where no step gains (the loaded foot cannot leave, the other cannot
    cross); the step would only take away the foot the ankle and hip strategies push on."""
    mid, u = _excursion(xi, soles)
    _, score = _swing_scores(mid, u, soles, side, limits, omega, limits.swing_s)
    h = np.asarray(hull, dtype=float).reshape(-1, 2)
    return score - float(np.max((h - mid) @ u)) if len(h) else math.inf


def choose_step(
    xi: np.ndarray,
    omega: float,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    side: dict[str, float],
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
        remaining_s: the time left to touchdown [s] (default: ``limits.swing_s``).
        swing: the swing foot when already chosen (a replanned step keeps its foot).
        start_xy: the swing sole's centre at lift-off (default: where it is now), the reach's
            origin.
    """
    centres = {s: c for s, (c, _) in soles.items()}
    t_left = limits.swing_s if remaining_s is None else max(0.0, remaining_s)
    foot = swing or best_swing(xi, soles, side, limits, omega, t_left)
    stance = next(s for s in soles if s != foot)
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


def stance_and_reach(
    swing: str,
    com_xy: np.ndarray,
    direction: np.ndarray,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    side: dict[str, float],
    limits: StepLimits,
) -> tuple[float, float]:
    """For ``swing`` stepping and the other sole standing, along ``direction`` (2D unit):
    ``d_s``, how far past the CoM the stance sole's CoP can go [m], and ``L_s``, how far
    beyond that the swing sole can land [m] (its reach, ``max_step`` from where it stands,
    and the no-crossing band, ``min_width``-``max_width`` beside the stance sole on its own
    side; 0 when it cannot get past). See :func:`one_step_limit_by_feet`."""
    u = np.asarray(direction, dtype=float)[:2]
    c = np.asarray(com_xy, dtype=float)[:2]
    stance = next(f for f in soles if f != swing)
    c_st, q_st = soles[stance]
    d_s = float(np.max((q_st - c) @ u))
    c_sw, q_sw = soles[swing]
    fwd = _forward(q_st)
    lat = np.array([-fwd[1], fwd[0]]) * side[swing]
    centres = _reachable_extremes(c_sw, limits.max_step, c_st, lat,
                                  limits.min_width, limits.max_width, u)  # fmt: skip
    if not centres:
        return d_s, 0.0
    offsets = q_sw - c_sw  # the sole's corners about its centre, its yaw kept
    far = max(float(np.max((centre + offsets) @ u)) - float(c @ u) for centre in centres)
    return d_s, max(0.0, far - d_s)


def _reachable_extremes(
    start: np.ndarray,
    radius: float,
    stance: np.ndarray,
    lat: np.ndarray,
    w_min: float,
    w_max: float,
    u: np.ndarray,
) -> list[np.ndarray]:
    """Where a linear function ``x . u`` may be largest over the disc ``|x - start| <= radius``
    cut by the band ``w_min <= (x - stance) . lat <= w_max`` (convex: on its boundary): the
    disc's own farthest point when in the band, and the band lines' crossings with the circle.
    Empty when the band misses the disc."""
    out = []
    top = start + radius * u
    if w_min - 1e-12 <= (top - stance) @ lat <= w_max + 1e-12:
        out.append(top)
    tangent = np.array([-lat[1], lat[0]])
    for w in (w_min, w_max):
        # points x = stance + w lat + t tangent with |x - start| = radius
        base = stance + w * lat - start
        b = float(base @ tangent)
        disc = b * b - (float(base @ base) - radius * radius)
        if disc < 0.0:
            continue
        for t in (-b - math.sqrt(disc), -b + math.sqrt(disc)):
            out.append(start + base + t * tangent)
    return out


def one_step_limit_by_feet(
    com_xy: np.ndarray,
    direction: np.ndarray,
    soles: dict[str, tuple[np.ndarray, np.ndarray]],
    side: dict[str, float],
    limits: StepLimits,
    omega: float,
    mass: float,
) -> dict[str, float | str]:
    """The one-step capture limit [N s] of a push along ``direction`` for the steps this
    robot may take: one foot steps, the other stands (Koolen et al. 2012, per stance foot).

    With the stance sole's CoP as far along ``direction`` as it goes (``d_s`` past the CoM)
    and the swing sole landing ``swing_s`` later as far along it as reach and no crossing
    allow (``L_s`` beyond; :func:`stance_and_reach`):

        J_1 = m omega (d_s + L_s exp(-omega swing_s)),   the better foot's

    (1D along the push, as the feet-in-place limit ``m omega d``). A sideways push leaves no
    step to gain: the loaded foot stepping leaves the CoM past the stance sole's inner edge
    (``d_s < 0``), the other cannot cross (``L_s = 0``). Returns ``limit_Ns``, the stepping
    ``swing`` foot, ``d_stance_m`` and ``reach_m``."""
    u = np.asarray(direction, dtype=float)[:2]
    u = u / np.linalg.norm(u)
    best: dict[str, float | str] = {"limit_Ns": -math.inf, "swing": "", "d_stance_m": 0.0,
                                    "reach_m": 0.0}  # fmt: skip
    for swing in sorted(soles):
        d_s, reach = stance_and_reach(swing, com_xy, u, soles, side, limits)
        limit = mass * omega * (d_s + reach * math.exp(-omega * limits.swing_s))
        if limit > float(best["limit_Ns"]):
            best = {"limit_Ns": limit, "swing": swing, "d_stance_m": d_s, "reach_m": reach}
    return best


__all__ = [
    "G",
    "StepChoice",
    "StepLimits",
    "capture_point",
    "halfplanes",
    "choose_step",
    "edge_margins",
    "in_recoverable_region",
    "nearest_in_rectangle",
    "offset_polygon",
    "region_distance",
    "omega_of",
    "one_step_limit",
    "one_step_limit_by_feet",
    "stance_and_reach",
    "sole_sides",
    "best_swing",
    "step_gain",
]
