"""A robot's supports found from its model alone: the collision geoms that touch the floor in
the start posture, grouped by body.

- A body whose touching geoms are one sphere is a **point foot** (a 3D contact, Eq. 3 with
  three rows): its contact point is the sphere's lowest point, ``geom_xpos - radius e_z``, not
  its centre. The scene names it by the sphere's geom (the controller's frame is then the
  sphere's centre, whose velocity is the lowest point's while the sphere does not spin).
- Any other touching set (several geoms on one body: H1's three capsules, G1's four corner
  spheres; one box or capsule) is a **sole** (a 6D contact): the scene names it by its body.
  Its corners are the touching geoms' lowest points (a box: its bottom face's corners; a
  capsule or cylinder: both ends), their hull its part of the support polygon.

"Touch": a geom's distance to a floor geom (a plane of the world body, MuJoCo's
``mj_geomDistance``) within :data:`TOUCH_M` of the lowest geom's. This module imports
neither viser nor rerun.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from wbmc.stepping.support import geom_bottom_points

TOUCH_M = 0.005  # [m] a geom this close to the floor (beyond the lowest one's gap) touches it
_SEARCH_M = 1.0  # [m] the distance mj_geomDistance looks up to
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)


@dataclass(frozen=True)
class Support:
    """One support of the robot in its start posture.

    Attributes:
        name: the scene's contact name (a sole: its body; a point foot: its sphere's geom).
        body: the MuJoCo body it belongs to.
        kind: ``"sole"`` (6D contact) or ``"point"`` (3D contact).
        geoms: the touching geoms' names (``#id`` for an unnamed geom).
        point_m: (3,) [m] world contact point: a point foot's sphere bottom; a sole's corners'
            mean.
        corners_m: (k, 3) [m] world points of the support polygon it contributes.
    """

    name: str
    body: str
    kind: str
    geoms: tuple[str, ...]
    point_m: np.ndarray
    corners_m: np.ndarray


def floor_geoms(mj: mujoco.MjModel) -> list[int]:
    """The floor: the world body's planes that collide (any world geom if there is no plane)."""
    world = [g for g in range(mj.ngeom) if mj.geom_bodyid[g] == 0 and _collides(mj, g)]
    planes = [g for g in world if int(mj.geom_type[g]) == _PLANE]
    return planes or world


def _collides(mj: mujoco.MjModel, g: int) -> bool:
    return bool(mj.geom_contype[g] or mj.geom_conaffinity[g])


def _pair_collides(mj: mujoco.MjModel, a: int, b: int) -> bool:
    return bool(
        (mj.geom_contype[a] & mj.geom_conaffinity[b])
        or (mj.geom_contype[b] & mj.geom_conaffinity[a])
    )


def robot_geoms(mj: mujoco.MjModel, root_body: int) -> list[int]:
    """The collision geoms of the robot (the tree of ``root_body``), not the world's or a
    mocap marker's."""
    return [
        g
        for g in range(mj.ngeom)
        if mj.geom_bodyid[g] != 0
        and int(mj.body_rootid[mj.geom_bodyid[g]]) == root_body
        and _collides(mj, g)
    ]


def floor_distances(mj: mujoco.MjModel, data: mujoco.MjData, root_body: int) -> dict[int, float]:
    """Each robot collision geom's distance [m] to the nearest floor geom it can collide with
    (negative: penetrating), at ``data``'s kinematics. Geoms farther than 1 m are left out."""
    floors = floor_geoms(mj)
    out: dict[int, float] = {}
    fromto = np.zeros(6)
    for g in robot_geoms(mj, root_body):
        best = np.inf
        for f in floors:
            if not _pair_collides(mj, g, f):
                continue
            best = min(best, float(mujoco.mj_geomDistance(mj, data, g, f, _SEARCH_M, fromto)))
        if best < _SEARCH_M:
            out[g] = best
    return out


def _geom_name(mj: mujoco.MjModel, g: int) -> str:
    return mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"


def find_supports(
    mj: mujoco.MjModel, data: mujoco.MjData, root_body: int, touch_m: float = TOUCH_M
) -> list[Support]:
    """The supports at ``data``'s posture (kinematics computed), in body order.

    Raises:
        ValueError: no floor geom, or no robot geom within 1 m of it.
    """
    if not floor_geoms(mj):
        raise ValueError("the model has no floor (no colliding geom of the world body)")
    dist = floor_distances(mj, data, root_body)
    if not dist:
        raise ValueError("no collision geom of the robot is within 1 m of the floor")
    low = min(dist.values())
    touching = sorted(g for g, d in dist.items() if d <= low + touch_m)
    by_body: dict[int, list[int]] = {}
    for g in touching:
        by_body.setdefault(int(mj.geom_bodyid[g]), []).append(g)
    out = []
    for body, geoms in sorted(by_body.items()):
        corners = np.vstack([geom_bottom_points(mj, data, g) for g in geoms])
        single_sphere = len(geoms) == 1 and int(mj.geom_type[geoms[0]]) == _SPHERE
        named = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_GEOM, geoms[0])
        body_name = mj.body(body).name
        if single_sphere and named:
            kind, name = "point", named
        else:
            kind, name = "sole", body_name
        out.append(
            Support(
                name=name,
                body=body_name,
                kind=kind,
                geoms=tuple(_geom_name(mj, g) for g in geoms),
                point_m=corners.mean(axis=0),
                corners_m=corners,
            )
        )
    return out
