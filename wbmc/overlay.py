"""What the viewer draws over the robot: CoM, support polygon, centre of pressure, contacts.

:func:`overlay_data` is a pure function of the model, the data and the tick's contacts: it
reads, never updates, the contact estimator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from wbmc.contacts import SoleContacts
from wbmc.stepping.support import centre_of_pressure, convex_hull


@dataclass(frozen=True)
class OverlayData:
    """What the viewer draws over the robot [m], world frame (copies).

    Attributes:
        com_world: the centre of mass (of every body: the robot's).
        support_polygon: (k, 2), CCW, from the feet the controller counts as supports (a
            box foot's bottom corners, a point foot's site).
        cop: the centre of pressure on the floor (None without contact force).
        contact_points: (m, 3) foot-floor contact points.
        contact_forces: (m, 3) [N] the floor's force on the foot at each of them (MuJoCo's).
        contact_feet: (m,) the foot of each (its index in the estimator's ``sites``).
        sites: world position of each model site, by name.
    """

    com_world: np.ndarray
    support_polygon: np.ndarray
    cop: np.ndarray | None
    contact_points: np.ndarray
    contact_forces: np.ndarray
    contact_feet: np.ndarray
    sites: dict[str, np.ndarray]


@dataclass(frozen=True)
class _ModelFacts:
    """Names and ids the overlay needs, looked up once per model (MuJoCo's named accessors
    cost microseconds each)."""

    site_names: tuple[str, ...]
    site_ids: dict[str, int]
    box_corners_local: dict[int, np.ndarray]  # box geom id -> (4, 3) bottom corners, geom frame


_FACTS: dict[int, tuple[mujoco.MjModel, _ModelFacts]] = {}


def _facts(model: mujoco.MjModel) -> _ModelFacts:
    found = _FACTS.get(id(model))
    if found is not None and found[0] is model:
        return found[1]
    corners = {}
    for gid in range(model.ngeom):
        if int(model.geom_type[gid]) == int(mujoco.mjtGeom.mjGEOM_BOX):
            hx, hy, hz = model.geom_size[gid]
            corners[gid] = np.array(
                [[hx, hy, -hz], [-hx, hy, -hz], [-hx, -hy, -hz], [hx, -hy, -hz]]
            )
    names = tuple(model.site(i).name for i in range(model.nsite))
    facts = _ModelFacts(
        site_names=names,
        site_ids={n: i for i, n in enumerate(names)},
        box_corners_local=corners,
    )
    if len(_FACTS) > 16:
        _FACTS.clear()
    _FACTS[id(model)] = (model, facts)
    return facts


_HULL_CACHE: dict[bytes, np.ndarray] = {}


def _hull(corners: np.ndarray) -> np.ndarray:
    """The support polygon of the sole corners, recomputed only when a corner moved by more
    than 0.1 mm (a standing robot's feet do not move)."""
    key = np.round(corners[:, :2], 4).tobytes()
    found = _HULL_CACHE.get(key)
    if found is None:
        found = convex_hull(corners)
        found.setflags(write=False)
        if len(_HULL_CACHE) > 64:
            _HULL_CACHE.clear()
        _HULL_CACHE[key] = found
    return found


def overlay_data(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    contacts: Sequence[str],
    estimator: SoleContacts,
) -> OverlayData:
    """The overlay of ``data``, with ``contacts`` (the tick's supports) for the polygon."""
    facts = _facts(model)
    corners = []
    foot_points = []
    geom_xmat, geom_xpos, site_xpos = data.geom_xmat, data.geom_xpos, data.site_xpos
    for gid, s in getattr(estimator, "foot_geoms", {}).items():
        if s not in contacts:
            continue
        local = facts.box_corners_local.get(gid)
        if local is not None:  # a sole: its bottom face's corners
            rot = geom_xmat[gid].reshape(3, 3)
            corners.append(geom_xpos[gid] + local @ rot.T)
        elif s in facts.site_ids:  # a point foot: its site
            foot_points.append(site_xpos[facts.site_ids[s]])
        else:  # a geom of a support that is a body (G1's corner spheres): its centre
            foot_points.append(geom_xpos[gid])
    if not corners and len(foot_points) >= 3:  # point feet: the polygon of their points
        corners = [np.array(foot_points)]
    hull = _hull(np.vstack(corners)) if corners else np.zeros((0, 2))
    points, forces, feet = estimator.foot_forces(model, data)
    return OverlayData(
        com_world=data.subtree_com[0].copy(),  # the world body's subtree: every body
        support_polygon=hull,
        cop=centre_of_pressure(points, forces),
        contact_points=points,
        contact_forces=forces,
        contact_feet=feet,
        sites=dict(zip(facts.site_names, data.site_xpos.copy(), strict=True)),
    )
