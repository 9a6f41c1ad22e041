"""A robot's start posture from its model alone: its keyframe if it has one (the first named
one, else the first), else ``qpos0``; every limited joint at its limit or inside JLim's zone
moved out of it; then the free root set down so that the lowest collision geom just touches
the floor.

JLim's zone (Eqs. 13-15) of a joint is the band ``Delta (q+ - q-)`` inside each limit
(:mod:`wbmc.attractors.joint_limits`). A joint found in it is moved to the band's edge plus
:data:`CLEARANCE_FRACTION` of its range: JLim then pushes nothing at the start (it is a
reflex against an overshoot, not a posture) and MinEff's fade toward the limit
(wbmc/attractors/min_effort.py) has room. This module imports neither viser nor rerun.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import mujoco
import numpy as np

from wbmc.bringup.supports import floor_distances

CLEARANCE_FRACTION = 0.01  # a joint moved out of JLim's zone lands this far (of its range) past it
_HINGE_OR_SLIDE = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


@dataclass
class Posture:
    """The start posture.

    Attributes:
        keyframe: the model's keyframe it starts from (None: ``qpos0``).
        initial_q: joints moved from the keyframe (or ``qpos0``) [rad] (a slide joint: [m]).
        base_height: [m] the free root's height after setting it down (None: a fixed base).
        qpos: MuJoCo's full qpos of the posture.
        moved: joint -> (from, to) [rad] of the joints moved out of JLim's zone.
    """

    keyframe: str | None
    initial_q: dict[str, float] = field(default_factory=dict)
    base_height: float | None = None
    qpos: np.ndarray = field(default_factory=lambda: np.zeros(0))
    moved: dict[str, tuple[float, float]] = field(default_factory=dict)


def pick_keyframe(mj: mujoco.MjModel) -> str | None:
    """The keyframe the robot starts from: the first named one (None: none named)."""
    for k in range(mj.nkey):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_KEY, k)
        if name:
            return name
    return None


def zone_violations(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, margin: np.ndarray
) -> np.ndarray:
    """Which joints lie at their limit or inside JLim's zone (``margin``: Delta per joint,
    a fraction of the range; a joint without a range, ``lower >= upper``, never)."""
    span = upper - lower
    limited = span > 0
    band = margin * np.where(limited, span, 0.0)
    return limited & ((q <= lower + band) | (q >= upper - band))


def out_of_zone(q: float, lower: float, upper: float, margin: float) -> float:
    """``q`` moved to just outside JLim's zone (its edge plus :data:`CLEARANCE_FRACTION` of
    the range) if it is in it; else ``q``."""
    span = upper - lower
    if not span > 0:
        return q
    edge = (margin + CLEARANCE_FRACTION) * span
    lo, hi = lower + edge, upper - edge
    if lo > hi:  # a zone wider than half the range: the middle
        return 0.5 * (lower + upper)
    return float(min(max(q, lo), hi))


def start_posture(
    mj: mujoco.MjModel,
    joint_names: tuple[str, ...],
    lower: np.ndarray,
    upper: np.ndarray,
    margin: Mapping[str, float] | np.ndarray,
    root_body: int,
    floating: bool,
) -> Posture:
    """The posture (see the module docstring): ``margin`` is JLim's Delta per joint (in
    ``joint_names`` order, or by name).

    Raises:
        ValueError: a floating robot with no collision geom within 1 m of the floor.
    """
    keyframe = pick_keyframe(mj)
    data = mujoco.MjData(mj)
    if keyframe is None:
        mujoco.mj_resetData(mj, data)
    else:
        mujoco.mj_resetDataKeyframe(mj, data, mj.key(keyframe).id)
    delta = (
        np.array([float(margin.get(j, 0.0)) for j in joint_names])
        if isinstance(margin, Mapping)
        else np.asarray(margin, dtype=float)
    )
    adr = np.array([mj.jnt_qposadr[mj.joint(j).id] for j in joint_names], dtype=int)
    q = data.qpos[adr].copy()
    bad = zone_violations(q, lower, upper, delta)
    out = Posture(keyframe=keyframe)
    for k in np.flatnonzero(bad):
        name = joint_names[k]
        if int(mj.jnt_type[mj.joint(name).id]) not in _HINGE_OR_SLIDE:
            continue
        new = out_of_zone(float(q[k]), float(lower[k]), float(upper[k]), float(delta[k]))
        out.moved[name] = (float(q[k]), new)
        out.initial_q[name] = new
        data.qpos[adr[k]] = new
    if floating:
        mujoco.mj_kinematics(mj, data)
        dist = floor_distances(mj, data, root_body)
        if not dist:
            raise ValueError("no collision geom of the robot is within 1 m of the floor")
        z = float(data.qpos[2]) - min(dist.values())
        if not (math.isfinite(z) and z > 0):
            raise ValueError(f"the robot's root would sit at {z:.3g} m set down on the floor")
        data.qpos[2] = z
        out.base_height = z
    out.qpos = data.qpos.copy()
    return out
