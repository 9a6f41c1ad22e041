"""Support polygon of flat feet: foot corners, convex hull, point-in-polygon, edge distance."""

from __future__ import annotations

import mujoco
import numpy as np


def box_sole_corners(model: mujoco.MjModel, data: mujoco.MjData, geom: str) -> np.ndarray:
    """World positions (4 x 3) of the bottom-face corners of a box geom (the sole)."""
    g = model.geom(geom)
    hx, hy, hz = g.size
    local = np.array([[hx, hy, -hz], [-hx, hy, -hz], [-hx, -hy, -hz], [hx, -hy, -hz]])
    rot = data.geom(geom).xmat.reshape(3, 3)
    return data.geom(geom).xpos + local @ rot.T


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of 2D points (k x 2)."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points)[:, :2]})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def nearest_on_boundary(point: np.ndarray, hull: np.ndarray) -> tuple[np.ndarray, bool]:
    """The point of a convex CCW hull's boundary nearest to a 2D ``point``, and whether
    ``point`` is outside the hull."""
    p = np.asarray(point, dtype=float)[:2]
    best, d_min = p, np.inf
    outside = False
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        edge = b - a
        normal_in = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)  # CCW: left is inside
        outside |= float(normal_in @ (p - a)) < 0
        t = np.clip((p - a) @ edge / (edge @ edge), 0.0, 1.0)
        q = a + t * edge
        d = float(np.linalg.norm(p - q))
        if d < d_min:
            best, d_min = q, d
    return best, outside


def signed_distance_inside(point: np.ndarray, hull: np.ndarray) -> float:
    """Distance [m] from a 2D point to the hull's boundary, positive inside, negative outside."""
    if len(hull) < 3:
        return -np.inf
    p = np.asarray(point, dtype=float)[:2]
    q, outside = nearest_on_boundary(p, hull)
    d_min = float(np.linalg.norm(p - q))
    return -d_min if outside else d_min


def distance_to_edge_along(point: np.ndarray, hull: np.ndarray, direction: np.ndarray) -> float:
    """Distance [m] from an inside point to the hull boundary along a 2D unit ``direction``."""
    p = np.asarray(point, dtype=float)[:2]
    u = np.asarray(direction, dtype=float)[:2]
    u = u / np.linalg.norm(u)
    best = np.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        edge = b - a
        mat = np.column_stack([u, -edge])
        if abs(np.linalg.det(mat)) < 1e-14:
            continue
        s, t = np.linalg.solve(mat, a - p)
        if s >= 0 and -1e-12 <= t <= 1 + 1e-12:
            best = min(best, s)
    return float(best)


def centre_of_pressure(points: np.ndarray, forces: np.ndarray) -> np.ndarray | None:
    """CoP on the floor [m] from contact points (m, 3) [m] and forces (m, 3) [N]: the
    f_z-weighted mean point (None without a pressing force)."""
    fz = forces[:, 2]
    total = float(fz.sum())
    if fz.size == 0 or total <= 1e-6:
        return None
    cop = fz @ points / total
    cop[2] = 0.0
    return cop
