"""A swing foot's geometry and trajectory (used by
:class:`wbmc.attractors.swing_foot.SwingFoot`): each sole's box in its site's frame, the soles
on the floor from the configuration, and the swing reference with clearance.

The reference from the lift-off pose ``x_0`` to the target ``x_T`` over ``T`` (``s = t/T``):
horizontally a minimum-jerk blend ``b(s) = 10 s^3 - 15 s^4 + 6 s^5``; vertically the straight
line plus the clearance ``h``, a parabola up to its apex at ``s = a`` and one down after
(``a = 0.3``: the sole leaves the floor fast, a loaded leg does not drag it).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import mujoco
import numpy as np
import pinocchio as pin

from wbmc.model import foot_geom_name


def sole_rectangle(mj: mujoco.MjModel, site: str) -> np.ndarray:
    """The sole's box bottom: its 4 corners (x-y, ordered +x+y, -x+y, -x-y, +x-y) in the
    site's frame [m], from the MuJoCo model (the site and its box on one body)."""
    g = mj.geom(foot_geom_name(mj, site))
    s = mj.site(site)
    if int(g.bodyid[0]) != int(s.bodyid[0]):
        raise ValueError(f"swing_foot: sole {site!r}: its geom is on another body")
    r_site, r_geom = np.zeros(9), np.zeros(9)
    mujoco.mju_quat2Mat(r_site, s.quat)
    mujoco.mju_quat2Mat(r_geom, g.quat)
    hx, hy, _ = g.size
    local = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
    in_body = g.pos + local @ r_geom.reshape(3, 3).T
    return ((in_body - s.pos) @ r_site.reshape(3, 3))[:, :2]


def soles_on_floor(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    rects: dict[str, np.ndarray],
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each sole's (centre, 4 corners) projected on the floor (x-y, world) [m] at ``q``, by
    the frames' forward kinematics in ``data`` (its own, not the tick's)."""
    pin.framesForwardKinematics(model, data, np.asarray(q))
    out = {}
    for site, rect in rects.items():
        placement = data.oMf[model.getFrameId(site)]
        corners = placement.translation[:2] + rect @ placement.rotation[:2, :2].T
        out[site] = (corners.mean(axis=0), corners)
    return out


def feet_heading(model: pin.Model, data: pin.Data, soles: Iterable[str]) -> np.ndarray:
    """The way the feet point (x-y, unit; zero if they point opposite ways): the soles' x axes
    summed, in sorted order, from ``data``'s frame placements (:func:`soles_on_floor` run just
    before). The C++ twin's ``SwingFoot::heading`` is the same sum."""
    total = np.zeros(2)
    for site in sorted(soles):
        total = total + data.oMf[model.getFrameId(site)].rotation[:2, 0]
    norm = math.sqrt(total[0] * total[0] + total[1] * total[1])  # (as the C++ twin)
    return total / norm if norm > 1e-9 else np.zeros(2)


def yaw_of(rotation: np.ndarray) -> float:
    """A rotation's heading about the vertical [rad]."""
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


def flat(yaw: float) -> np.ndarray:
    """The rotation of a flat sole heading ``yaw`` [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def swing_reference(
    x0: np.ndarray, x1: np.ndarray, s: float, duration: float, clearance: float, apex: float
) -> tuple[np.ndarray, np.ndarray]:
    """The swing reference at phase ``s`` (module docstring): position [m], velocity [m/s]."""
    x0, x1 = np.asarray(x0, dtype=float), np.asarray(x1, dtype=float)
    if s >= 1.0:
        return x1.copy(), np.zeros(3)
    s = max(0.0, s)
    b = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    bd = 30.0 * s * s * (1.0 - s) ** 2 / duration
    x = x0 + (x1 - x0) * b
    xd = (x1 - x0) * bd
    w = apex if s < apex else 1.0 - apex
    r = (s - apex) / w
    x[2] = x0[2] + (x1[2] - x0[2]) * s + clearance * (1.0 - r * r)
    xd[2] = ((x1[2] - x0[2]) - 2.0 * clearance * r / w) / duration
    return x, xd


__all__ = ["flat", "sole_rectangle", "soles_on_floor", "swing_reference", "yaw_of"]
