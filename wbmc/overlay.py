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
from wbmc.model import ROOT_BODY, SOLE_SITES
from wbmc.support import FOOT_GEOMS, centre_of_pressure, convex_hull


@dataclass(frozen=True)
class OverlayData:
    """What the viewer draws over the robot [m], world frame (copies).

    Attributes:
        com_world: the centre of mass.
        support_polygon: (k, 2), CCW, from the soles the controller counts as supports.
        cop: the centre of pressure on the floor (None without contact force).
        contact_points: (m, 3) foot-floor contact points.
        contact_forces: (m, 3) [N] the floor's force on the foot at each of them (MuJoCo's).
        contact_feet: (m,) the sole of each (its index in ``SOLE_SITES``).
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

    root: int
    site_names: tuple[str, ...]
    sole_corners_local: dict[str, np.ndarray]  # foot geom -> (4, 3) bottom corners, geom frame
    foot_geom_ids: dict[str, int]


_FACTS: dict[int, tuple[mujoco.MjModel, _ModelFacts]] = {}


def _has_body(model: mujoco.MjModel, name: str) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0


def _facts(model: mujoco.MjModel) -> _ModelFacts:
    found = _FACTS.get(id(model))
    if found is not None and found[0] is model:
        return found[1]
    corners, ids = {}, {}
    names = {model.geom(i).name for i in range(model.ngeom)}
    for g in FOOT_GEOMS:
        if g not in names:  # a robot without COMAN's soles (a fixed base): no polygon
            continue
        hx, hy, hz = model.geom(g).size
        corners[g] = np.array([[hx, hy, -hz], [-hx, hy, -hz], [-hx, -hy, -hz], [hx, -hy, -hz]])
        ids[g] = model.geom(g).id
    facts = _ModelFacts(
        root=model.body(ROOT_BODY).id if _has_body(model, ROOT_BODY) else 0,
        site_names=tuple(model.site(i).name for i in range(model.nsite)),
        sole_corners_local=corners,
        foot_geom_ids=ids,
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
    geom_xmat, geom_xpos = data.geom_xmat, data.geom_xpos
    for g, s in zip(FOOT_GEOMS, SOLE_SITES, strict=True):
        if s in contacts and g in facts.foot_geom_ids:
            gid = facts.foot_geom_ids[g]
            rot = geom_xmat[gid].reshape(3, 3)
            corners.append(geom_xpos[gid] + facts.sole_corners_local[g] @ rot.T)
    if not corners:  # point feet: the polygon of the supporting feet's sites
        sites = [
            s for s in getattr(estimator, "sites", ()) if s in contacts and s not in SOLE_SITES
        ]
        if len(sites) >= 3:
            corners = [np.array([data.site(s).xpos for s in sites])]
    hull = _hull(np.vstack(corners)) if corners else np.zeros((0, 2))
    points, forces, feet = estimator.foot_forces(model, data)
    return OverlayData(
        com_world=data.subtree_com[facts.root].copy(),
        support_polygon=hull,
        cop=centre_of_pressure(points, forces),
        contact_points=points,
        contact_forces=forces,
        contact_feet=feet,
        sites=dict(zip(facts.site_names, data.site_xpos.copy(), strict=True)),
    )
