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
from wbmc.support import FOOT_GEOMS, box_sole_corners, centre_of_pressure, convex_hull


@dataclass(frozen=True)
class OverlayData:
    """What the viewer draws over the robot [m], world frame (copies).

    Attributes:
        com_world: the centre of mass.
        support_polygon: (k, 2), CCW, from the soles the controller counts as supports.
        cop: the centre of pressure on the floor (None without contact force).
        contact_points: (m, 3) foot-floor contact points.
        sites: world position of each model site, by name.
    """

    com_world: np.ndarray
    support_polygon: np.ndarray
    cop: np.ndarray | None
    contact_points: np.ndarray
    sites: dict[str, np.ndarray]


def overlay_data(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    contacts: Sequence[str],
    estimator: SoleContacts,
) -> OverlayData:
    """The overlay of ``data``, with ``contacts`` (the tick's supports) for the polygon."""
    feet = [g for g, s in zip(FOOT_GEOMS, SOLE_SITES, strict=True) if s in contacts]
    corners = [box_sole_corners(model, data, g) for g in feet]
    hull = convex_hull(np.vstack(corners)) if corners else np.zeros((0, 2))
    pf = estimator.forces(model, data)
    return OverlayData(
        com_world=data.subtree_com[model.body(ROOT_BODY).id].copy(),
        support_polygon=hull,
        cop=centre_of_pressure(pf),
        contact_points=np.array([p for p, _ in pf]) if pf else np.zeros((0, 3)),
        sites={model.site(i).name: data.site_xpos[i].copy() for i in range(model.nsite)},
    )
