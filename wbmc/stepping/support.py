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


def geom_bottom_points(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray:
    """World points (k x 3) [m] where a collision geom meets a level floor below it: a
    sphere's lowest point (1), a capsule's or cylinder's two ends' lowest points (2), a box's
    four bottom corners (:func:`box_sole_corners`'s order; "bottom": the face lowest now);
    any other shape: the lowest corners of its bounding box."""
    kind, size = int(model.geom_type[g]), model.geom_size[g]
    pos, rot = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
    geom = mujoco.mjtGeom
    down = np.array([0.0, 0.0, -1.0])
    if kind == int(geom.mjGEOM_SPHERE):
        return (pos + size[0] * down)[None, :]
    if kind in (int(geom.mjGEOM_CAPSULE), int(geom.mjGEOM_CYLINDER)):
        ends = pos + np.outer([1.0, -1.0], rot[:, 2] * size[1])
        if kind == int(geom.mjGEOM_CAPSULE):
            return ends + size[0] * down
        radial = rot[:, :2] @ (rot[:, :2].T @ down)  # the rim's lowest point, off the axis
        norm = float(np.linalg.norm(radial))
        return ends + (size[0] * radial / norm if norm > 1e-12 else 0.0)
    if kind == int(geom.mjGEOM_BOX):
        axis = int(np.argmax(np.abs(rot[2, :])))  # the local axis closest to vertical
        others = [k for k in range(3) if k != axis]
        sign = -np.sign(rot[2, axis]) or -1.0
        local = []
        for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
            p = np.zeros(3)
            p[axis] = sign * size[axis]
            p[others[0]], p[others[1]] = sx * size[others[0]], sy * size[others[1]]
            local.append(p)
        return pos + np.array(local) @ rot.T
    half = model.geom_aabb[g, 3:]
    centre = pos + rot @ model.geom_aabb[g, :3]
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    world = centre + (corners * half) @ rot.T
    return world[world[:, 2] <= world[:, 2].min() + 1e-9]


def contact_position(model: mujoco.MjModel, data: mujoco.MjData, point: object) -> np.ndarray:
    """World position (3,) [m] of a contact (a :class:`wbmc.check.ContactPoint`: a site, a
    geom or a body, its frame)."""
    body = int(point.body)  # type: ignore[attr-defined]
    return data.xpos[body] + data.xmat[body].reshape(3, 3) @ point.pos  # type: ignore[attr-defined]


def contact_corners(model: mujoco.MjModel, data: mujoco.MjData, point: object) -> np.ndarray:
    """World points (k x 3) [m] of a contact's part of the support polygon: the bottom points
    of its geoms (:func:`geom_bottom_points`; a sole site's box: its four corners); a contact
    without geoms: its own position."""
    geoms = tuple(point.geoms)  # type: ignore[attr-defined]
    if not geoms:
        return contact_position(model, data, point)[None, :]
    return np.vstack([geom_bottom_points(model, data, g) for g in geoms])
