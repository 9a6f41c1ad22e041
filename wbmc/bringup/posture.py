"""A robot's start posture from its model alone: its keyframe if it has one (the first named
one, else the first), else ``qpos0``; every limited joint at its limit or inside JLim's zone
moved out of it; then the free root set down so that the lowest collision geom just touches
the floor; then (:func:`centre_com`) the legs' joints moved so that the CoM lies over the
centre of the support polygon (its area centroid), every support kept level, at its height
and where it stands relative to the others. (H1's keyframe puts its CoM 2.4 cm in front of
its heels: gravity compensation alone then asks each foot for a centre of pressure behind
the heel, the feet roll back and it falls in 0.5 s.)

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

from wbmc.bringup.supports import Support, floor_distances
from wbmc.stepping.support import convex_hull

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


COM_TOL_M = 2e-3  # [m] the CoM this close to the polygon's centre: centred
COM_ITERS = 200
CONSTRAINT_WEIGHT = 100.0  # the supports' rows against the CoM's, in the damped least squares
DAMPING = 1e-4  # on the step [rad^2, m^2]
SUPPORT_TOL = 1e-5  # [m, rad] the supports' pose errors at the end
MAX_STEP = 0.02  # [rad, m] the largest joint (or root height) change of one iteration


def polygon_centroid(points: np.ndarray) -> np.ndarray:
    """The area centroid (2,) [m] of the convex hull of 2D points (k x 2 or k x 3); fewer
    than 3 hull points: their mean."""
    hull = convex_hull(np.asarray(points)[:, :2])
    if len(hull) < 3:
        return hull.mean(axis=0)
    x, y = hull[:, 0], hull[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def _chain_dofs(mj: mujoco.MjModel, body: int, root: int) -> list[int]:
    dofs = []
    while body > 0 and body != root:
        for j in range(int(mj.body_jntadr[body]), int(mj.body_jntadr[body] + mj.body_jntnum[body])):
            if int(mj.jnt_type[j]) in _HINGE_OR_SLIDE:
                dofs.append(int(mj.jnt_dofadr[j]))
        body = int(mj.body_parentid[body])
    return dofs


def centre_com(
    mj: mujoco.MjModel,
    posture: Posture,
    supports: list[Support],
    root_body: int,
    joint_names: tuple[str, ...],
    lower: np.ndarray,
    upper: np.ndarray,
    margin: np.ndarray,
) -> float:
    """Move the legs' joints (those between the root and a support) and the root's height so
    that the CoM's ground projection reaches the support polygon's area centroid, each support
    body keeping its orientation and height and the supports their relative places (damped
    least squares on MuJoCo's Jacobians), no joint entering JLim's zone; then set the root
    down again. Updates ``posture`` in place; returns the CoM's remaining distance [m] to the
    centre."""
    data = mujoco.MjData(mj)
    data.qpos[:] = posture.qpos
    bodies = [mj.body(s.body).id for s in supports]
    soles = [s.kind == "sole" for s in supports]
    cols = sorted({d for b in bodies for d in _chain_dofs(mj, b, root_body)} | {2})
    nv = mj.nv
    jacp, jacr, jcom = np.zeros((3, nv)), np.zeros((3, nv)), np.zeros((3, nv))
    adr = {j: int(mj.jnt_qposadr[mj.joint(j).id]) for j in joint_names}
    lo_q = {j: lower[k] + margin[k] * (upper[k] - lower[k]) for k, j in enumerate(joint_names)}
    hi_q = {j: upper[k] - margin[k] * (upper[k] - lower[k]) for k, j in enumerate(joint_names)}
    limited = {j: upper[k] > lower[k] for k, j in enumerate(joint_names)}
    mujoco.mj_kinematics(mj, data)
    start_pos = {b: data.xpos[b].copy() for b in bodies}  # the corners move with their bodies
    start_rot = {b: data.xmat[b].reshape(3, 3).copy() for b in bodies}
    rot_error, quat = np.zeros(3), np.zeros(4)
    error = np.inf
    for _ in range(COM_ITERS):
        mujoco.mj_forward(mj, data)
        corners = np.vstack(
            [
                s.corners_m[:, :2] + (data.xpos[b][:2] - start_pos[b][:2])
                for s, b in zip(supports, bodies, strict=True)
            ]
        )
        com = data.subtree_com[root_body][:2]
        delta = polygon_centroid(corners) - com
        error = float(np.linalg.norm(delta))
        rows, rhs = [], []
        mean_jp = np.zeros((2, nv))
        first, b0 = None, bodies[0]
        for b, sole in zip(bodies, soles, strict=True):
            mujoco.mj_jacBody(mj, data, jacp, jacr, b)
            if sole:
                rows.append(jacr.copy())  # back to its start orientation
                mujoco.mju_mat2Quat(quat, (start_rot[b] @ data.xmat[b].reshape(3, 3).T).ravel())
                mujoco.mju_quat2Vel(rot_error, quat, 1.0)
                rhs += list(rot_error)
            rows.append(jacp[2:3].copy())  # at its start height
            rhs.append(float(start_pos[b][2] - data.xpos[b][2]))
            mean_jp += jacp[:2] / len(bodies)
            if first is None:
                first, b0 = jacp[:2].copy(), b
            else:  # where it stood relative to the first support
                rows.append(jacp[:2] - first)
                want = start_pos[b][:2] - start_pos[b0][:2]
                rhs += list(want - (data.xpos[b][:2] - data.xpos[b0][:2]))
        mujoco.mj_jacSubtreeCom(mj, data, jcom, root_body)
        rows.append(jcom[:2] - mean_jp)
        rhs += list(np.clip(delta, -0.01, 0.01))
        weights = np.ones(len(rhs))
        weights[:-2] = CONSTRAINT_WEIGHT  # the supports' rows before the CoM's
        if error < COM_TOL_M and float(np.abs(rhs[:-2]).max(initial=0.0)) < SUPPORT_TOL:
            break
        a = np.vstack(rows)[:, cols] * weights[:, None]
        b = np.array(rhs) * weights
        step = np.linalg.solve(a.T @ a + DAMPING * np.eye(len(cols)), a.T @ b)
        dq = np.zeros(nv)
        dq[cols] = step * min(1.0, MAX_STEP / max(float(np.abs(step).max()), 1e-12))
        mujoco.mj_integratePos(mj, data.qpos, dq, 1.0)
        for j, i in adr.items():
            if limited[j]:
                data.qpos[i] = min(max(data.qpos[i], lo_q[j]), hi_q[j])
    mujoco.mj_kinematics(mj, data)
    data.qpos[2] -= min(floor_distances(mj, data, root_body).values())
    base = mujoco.MjData(mj)
    if posture.keyframe is None:
        mujoco.mj_resetData(mj, base)
    else:
        mujoco.mj_resetDataKeyframe(mj, base, mj.key(posture.keyframe).id)
    for j, i in adr.items():
        if abs(float(data.qpos[i] - base.qpos[i])) > 1e-9:
            posture.initial_q[j] = float(data.qpos[i])
    posture.base_height = float(data.qpos[2])
    posture.qpos = data.qpos.copy()
    return error
