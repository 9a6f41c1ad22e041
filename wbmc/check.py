"""MuJoCo's compiled model as the reference for the controller's pinocchio model.

The controller's pinocchio model is built from MuJoCo's compiled model
(:mod:`wbmc.pin_from_mujoco`), so both engines read one file one way (pinocchio's own MJCF
parser reads some files differently: massless bodies whose geoms sit in a ``contype="0"``
class, other capsule inertias, no armature). :func:`agreement` still
compares the engines at a few seeded random states: the mass matrix (``M_pin = T^T M_mj T``,
module :mod:`wbmc.model`), the gravity torque and the placement of every contact frame;
:func:`verify` refuses a model whose relative error exceeds :data:`MAX_REL_ERROR`, naming the
body and the quantity.

Motors (:func:`motor_table`): the joint torque is ``gear * gain * ctrl``; a joint's torque
limit is ``ctrlrange * gear * gain`` and/or ``forcerange * gear``, capped by a scene's
``effort_limit`` [N m].

:func:`check_model` is what ``wbmc check-model FILE`` prints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from wbmc.model import Robot

MAX_REL_ERROR = 1e-8  # pinocchio vs MuJoCo: M, g and the contact frames, relative
N_CHECK_STATES = 4  # random states of the load-time check (seeded)
PLACEHOLDER_LIMIT_NM = 50.0  # [N m] a motor with no ctrlrange, forcerange or effort_limit

_OBJ = mujoco.mjtObj


class ModelError(ValueError):
    """The robot's model is unusable: pinocchio and MuJoCo disagree (naming the body and the
    quantity), or a joint is not driven by exactly one motor."""


# --- agreement -------------------------------------------------------------------------------
@dataclass
class Agreement:
    """The worst relative errors of pinocchio vs MuJoCo over the checked states, and where."""

    max_rel_error_M: float = 0.0  # noqa: N815 - the quantity's name
    max_rel_error_g: float = 0.0
    max_rel_error_frames: float = 0.0
    worst_M: str = ""  # noqa: N815 - the body where M disagrees most
    worst_g: str = ""
    worst_frame: str = ""

    def problems(self, tol: float = MAX_REL_ERROR) -> list[str]:
        out = []
        for what, err, at in (
            ("mass matrix", self.max_rel_error_M, self.worst_M),
            ("gravity torque", self.max_rel_error_g, self.worst_g),
            ("contact frame placement", self.max_rel_error_frames, self.worst_frame),
        ):
            if not err <= tol:
                out.append(f"{what} at {at}: relative error {err:.3g} > {tol:g}")
        return out


def _rel(a: np.ndarray, b: np.ndarray) -> tuple[float, int]:
    """Max |a - b| / max |b| (the scale at least 1e-9), and the index of the worst entry."""
    diff = np.abs(a - b)
    k = int(np.argmax(diff)) if diff.size else 0
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-9)
    return (float(diff.flat[k]) / scale if diff.size else 0.0), k


def _random_state(robot: Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    q = robot.q_from_mj(robot.mj.qpos0)
    lo = np.where(np.isfinite(robot.q_lower), robot.q_lower, -math.pi)
    hi = np.where(np.isfinite(robot.q_upper), robot.q_upper, math.pi)
    same = lo >= hi  # an unlimited joint: MuJoCo's range is (0, 0)
    q[7:] = rng.uniform(np.where(same, -math.pi, lo), np.where(same, math.pi, hi))
    v = np.zeros(robot.nv)
    if robot.floating:
        q[0:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        v[0:6] = rng.normal(size=6)
    v[6:] = rng.normal(size=robot.n)
    return q, v


def _dof_body(robot: Robot, k: int) -> str:
    """The MuJoCo body of pinocchio dof ``k`` (the base's for 0-5)."""
    if k < 6:
        return f"body {robot.root_body!r}"
    jid = robot.mj.joint(robot.joint_names[k - 6]).id
    return f"body {robot.mj.body(int(robot.mj.jnt_bodyid[jid])).name!r}"


def agreement(robot: Robot, n_states: int = N_CHECK_STATES, seed: int = 0) -> Agreement:
    """pinocchio vs MuJoCo at ``n_states`` seeded random states (joint angles within limits, a
    random base pose and velocity for a floating base): M, g and every contact frame."""
    mj, pm = robot.mj, robot.pin
    data, pdata = mujoco.MjData(mj), pm.createData()
    rng = np.random.default_rng(seed)
    out = Agreement()
    m_mj = np.zeros((mj.nv, mj.nv))
    frames = [(f, i) for i, f in enumerate(pm.frames) if f.type == pin.FrameType.OP_FRAME]
    sites = {mj.site(k).name for k in range(mj.nsite)} | set(robot.contact_sites)
    frames = [(f, i) for f, i in frames if f.name in sites]  # the sites and every contact
    points = robot.contact_points
    for _ in range(n_states):
        q, v = _random_state(robot, rng)
        data.qpos[:] = robot.qpos_from_pin(q, mj.qpos0)
        data.qvel[:] = 0.0
        mujoco.mj_forward(mj, data)
        t_map = robot.velocity_map(data.qpos)
        mujoco.mj_fullM(mj, data, m_mj)
        m_pin = pin.crba(pm, pdata, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(pm, pdata, q)
        g_mj = robot.force_to_pin(data.qpos, data.qfrc_bias)
        rows = slice(0, robot.nv) if robot.floating else slice(6, robot.nv)
        err, k = _rel((t_map.T @ m_mj @ t_map)[rows, rows], m_pin[rows, rows])
        if err > out.max_rel_error_M:
            width = rows.stop - rows.start
            out.max_rel_error_M, out.worst_M = err, _dof_body(robot, rows.start + k // width)
        err, k = _rel(g_mj[rows], g_pin[rows])
        if err > out.max_rel_error_g:
            out.max_rel_error_g, out.worst_g = err, _dof_body(robot, rows.start + k)
        pin.framesForwardKinematics(pm, pdata, q)
        for frame, fid in frames:
            placement = pdata.oMf[fid]
            body, pos, rot = _mj_frame(robot, data, frame.name, points)
            err = max(
                float(np.max(np.abs(placement.translation - pos)))
                / max(float(np.max(np.abs(pos))), 1.0),  # [m] relative, at least to 1 m
                float(np.max(np.abs(placement.rotation - rot))),
            )
            if err > out.max_rel_error_frames:
                out.max_rel_error_frames = err
                out.worst_frame = f"frame {frame.name!r} (body {body!r})"
    return out


def _mj_frame(
    robot: Robot, data: mujoco.MjData, name: str, points: dict
) -> tuple[str, np.ndarray, np.ndarray]:
    """(body name, world position, world rotation) of a contact frame in MuJoCo."""
    mj = robot.mj
    if name in points:
        point = points[name]
        rot_b = data.xmat[point.body].reshape(3, 3)
        pos = data.xpos[point.body] + rot_b @ point.pos
        return mj.body(point.body).name, pos, rot_b @ point.rot
    sid = mujoco.mj_name2id(mj, _OBJ.mjOBJ_SITE, name)
    if sid >= 0:
        body = mj.body(int(mj.site_bodyid[sid])).name
        return body, data.site_xpos[sid].copy(), data.site_xmat[sid].reshape(3, 3).copy()
    # the fixed base's permanent contact: its root body's frame before that body's own joints
    root = mj.body(robot.root_body).id
    return mj.body(root).name, mj.body_pos[root].copy(), _quat_mat(mj.body_quat[root])


def verify(robot: Robot, where: str) -> Agreement:
    """:func:`agreement`, refusing a model beyond :data:`MAX_REL_ERROR`.

    Raises:
        ModelError: naming the body and the quantity where the engines disagree.
    """
    found = agreement(robot)
    problems = found.problems()
    if problems:
        raise ModelError(
            f"{where}: pinocchio's model disagrees with MuJoCo's compiled model: "
            + "; ".join(problems)
            + " (refusing to run a wrong model)"
        )
    return found


# --- contact points --------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactPoint:
    """Where a contact named by a scene is on the robot: a site, a geom (a sphere: its centre;
    a capsule or cylinder: the end lower in the reference pose; a box: the centre of its
    lowest face; other shapes: the centre) or a body (its frame).

    Attributes:
        name: the contact's name (the site's, geom's or body's).
        kind: ``"site"``, ``"geom"`` or ``"body"``.
        body: the MuJoCo body id it is fixed to; pos (3,) [m], rot (3, 3): its placement in
            that body's frame.
        geoms: the MuJoCo geoms that touch for it (its collision geoms).
        point: a point foot (a 3D contact): a sphere, a capsule's or cylinder's tip.
        radius: [m] a point foot's radius (0 otherwise).
    """

    name: str
    kind: str
    body: int
    pos: np.ndarray
    rot: np.ndarray
    geoms: tuple[int, ...]
    point: bool = False
    radius: float = 0.0


def _collides(mj: mujoco.MjModel, g: int) -> bool:
    return bool(mj.geom_contype[g] or mj.geom_conaffinity[g])


def body_collision_geoms(mj: mujoco.MjModel, body: int) -> tuple[int, ...]:
    return tuple(g for g in range(mj.ngeom) if mj.geom_bodyid[g] == body and _collides(mj, g))


def _quat_mat(quat: np.ndarray) -> np.ndarray:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out.reshape(3, 3)


def _geom_point(mj: mujoco.MjModel, ref: mujoco.MjData, g: int) -> ContactPoint:
    name = mujoco.mj_id2name(mj, _OBJ.mjOBJ_GEOM, g) or ""
    rot = _quat_mat(mj.geom_quat[g])
    pos = np.array(mj.geom_pos[g], dtype=float)
    kind, size = int(mj.geom_type[g]), mj.geom_size[g]
    geom_t = mujoco.mjtGeom
    world_rot = ref.geom_xmat[g].reshape(3, 3)
    point, radius = False, 0.0
    if kind == int(geom_t.mjGEOM_SPHERE):
        point, radius = True, float(size[0])
    elif kind in (int(geom_t.mjGEOM_CAPSULE), int(geom_t.mjGEOM_CYLINDER)):
        sign = -1.0 if world_rot[2, 2] > 0 else 1.0  # the end lower in the reference pose
        pos = pos + rot @ np.array([0.0, 0.0, sign * float(size[1])])
        point, radius = kind == int(geom_t.mjGEOM_CAPSULE), float(size[0])
    elif kind == int(geom_t.mjGEOM_BOX):
        axis = int(np.argmax(np.abs(world_rot[2, :])))  # the local axis closest to vertical
        offset = np.zeros(3)
        offset[axis] = -math.copysign(float(size[axis]), float(world_rot[2, axis]))
        pos = pos + rot @ offset
    return ContactPoint(
        name, "geom", int(mj.geom_bodyid[g]), pos, rot, (g,), point=point, radius=radius
    )


def contact_point(mj: mujoco.MjModel, name: str, foot_geom: str | None = None) -> ContactPoint:
    """The :class:`ContactPoint` a contact's name stands for: a site, else a geom, else a body.
    ``foot_geom``: a site's foot geom (``wbmc:foot_geom:<site>``), else its body's collision
    geoms.

    Raises:
        ValueError: no site, geom or body of that name.
    """
    sid = mujoco.mj_name2id(mj, _OBJ.mjOBJ_SITE, name)
    if sid >= 0:
        body = int(mj.site_bodyid[sid])
        gid = mujoco.mj_name2id(mj, _OBJ.mjOBJ_GEOM, foot_geom or name)
        geoms = (gid,) if gid >= 0 else body_collision_geoms(mj, body)
        sphere = gid >= 0 and int(mj.geom_type[gid]) == int(mujoco.mjtGeom.mjGEOM_SPHERE)
        return ContactPoint(
            name,
            "site",
            body,
            np.array(mj.site_pos[sid], dtype=float),
            _quat_mat(mj.site_quat[sid]),
            geoms,
            point=sphere,
            radius=float(mj.geom_size[gid, 0]) if sphere else 0.0,
        )
    gid = mujoco.mj_name2id(mj, _OBJ.mjOBJ_GEOM, name)
    if gid >= 0:
        ref = mujoco.MjData(mj)
        mujoco.mj_kinematics(mj, ref)  # the reference pose (qpos0)
        return _geom_point(mj, ref, gid)
    bid = mujoco.mj_name2id(mj, _OBJ.mjOBJ_BODY, name)
    if bid > 0:
        return ContactPoint(
            name, "body", bid, np.zeros(3), np.eye(3), body_collision_geoms(mj, bid)
        )
    raise ValueError(
        f"unknown contact site {name!r} (no site, geom or body of that name); the model's "
        f"sites are {sorted(_all(mj, _OBJ.mjOBJ_SITE, mj.nsite))}"
    )


def _all(mj: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(mj, obj, i) or "" for i in range(count)]


def _body_frames(pm: pin.Model) -> dict[str, pin.Frame]:
    return {f.name: f for f in pm.frames if f.type == pin.FrameType.BODY}


def add_contact_frame(pm: pin.Model, mj: mujoco.MjModel, point: ContactPoint) -> None:
    """A pinocchio OP frame named like a geom or body contact, at its :class:`ContactPoint`."""
    body = _body_frames(pm).get(mj.body(point.body).name)
    if body is None:
        raise ModelError(f"contact {point.name!r}: its body has no frame in pinocchio's model")
    local = pin.SE3(np.asarray(point.rot, dtype=float), np.asarray(point.pos, dtype=float))
    pm.addFrame(
        pin.Frame(point.name, body.parentJoint, body.placement * local, pin.FrameType.OP_FRAME)
    )


# --- motors ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Motor:
    """The one motor driving a joint: ``tau = torque_per_ctrl * ctrl`` (gear times gain)."""

    joint: str
    actuator: int
    name: str
    gear: float
    torque_per_ctrl: float  # [N m per ctrl unit]
    model_limit: float  # [N m] from ctrlrange and forcerange (inf: none in the model)
    servo: str = ""  # what the actuator was, when a servo is driven as a torque motor


def _actuator_kind(mj: mujoco.MjModel, a: int) -> str | None:
    """None for a motor (force = gain * ctrl), else what the actuator is."""
    dyn, gain, bias = (int(x[a]) for x in (mj.actuator_dyntype, mj.actuator_gaintype,
                                            mj.actuator_biastype))  # fmt: skip
    if bias != int(mujoco.mjtBias.mjBIAS_NONE):
        prm = mj.actuator_biasprm[a]
        if prm[1] != 0:
            return SERVO_POSITION
        if prm[2] != 0:
            return SERVO_VELOCITY
        return "a general actuator with a bias force"
    if gain != int(mujoco.mjtGain.mjGAIN_FIXED) or dyn != int(mujoco.mjtDyn.mjDYN_NONE):
        return "an actuator with activation dynamics or a non-constant gain"
    return None


SERVO_POSITION = "a position actuator (a servo: force = kp (ctrl - q))"
SERVO_VELOCITY = "a velocity actuator (force = kv (ctrl - qdot))"
SERVOS_AS_MOTORS_HELP = (
    "to drive it as a torque motor within its forcerange (or the joint's actuatorfrcrange), "
    "set servos_as_motors = true in the scene or pass --servos-as-motors"
)


def _forcerange_limit(mj: mujoco.MjModel, a: int) -> float:
    """[N m] an actuator's ``forcerange`` times its gear (inf: no forcerange)."""
    if not mj.actuator_forcelimited[a]:
        return math.inf
    lo, hi = mj.actuator_forcerange[a]
    return float(min(-lo, hi) * abs(float(mj.actuator_gear[a, 0])))


def _servo_force_limit(mj: mujoco.MjModel, a: int, jid: int) -> float:
    """[N m] what a servo driven as a torque motor may apply: its ``forcerange`` times gear,
    else the joint's ``actuatorfrcrange`` (inf: neither is given)."""
    limit = _forcerange_limit(mj, a)
    if mj.jnt_actfrclimited[jid]:
        lo, hi = mj.jnt_actfrcrange[jid]
        limit = min(limit, -lo, hi)
    return float(limit)


def as_torque_motor(mj: mujoco.MjModel, a: int) -> None:
    """Make actuator ``a`` of ``mj`` a torque motor in place: force = gear * ctrl (its servo
    gains, bias and activation dynamics removed; :func:`motor_table` sets its range)."""
    mj.actuator_dyntype[a] = int(mujoco.mjtDyn.mjDYN_NONE)
    mj.actuator_gaintype[a] = int(mujoco.mjtGain.mjGAIN_FIXED)
    mj.actuator_biastype[a] = int(mujoco.mjtBias.mjBIAS_NONE)
    mj.actuator_gainprm[a, :] = 0.0
    mj.actuator_gainprm[a, 0] = 1.0
    mj.actuator_biasprm[a, :] = 0.0


def _tendon_joints(mj: mujoco.MjModel, tendon: int) -> list[int]:
    adr, num = int(mj.tendon_adr[tendon]), int(mj.tendon_num[tendon])
    joint = int(mujoco.mjtWrap.mjWRAP_JOINT)
    return [int(mj.wrap_objid[i]) for i in range(adr, adr + num) if mj.wrap_type[i] == joint]


def motor_table(
    mj: mujoco.MjModel, joints: tuple[str, ...], where: str, servos_as_motors: bool = False
) -> list[Motor]:
    """The motor of each joint, in ``joints``' order (any actuator order in the file).

    ``servos_as_motors``: a joint driven by a position or velocity actuator is driven as a
    torque motor (``mj`` is changed in place, :func:`as_torque_motor`) within its
    ``forcerange`` or the joint's ``actuatorfrcrange``; without it such a joint is refused.

    Raises:
        ModelError: naming a joint with no motor, several actuators, an actuator that is not a
            motor (position, velocity ...), or a tendon transmission.
    """
    joint_trn = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))
    by_joint: dict[int, list[int]] = {}
    for a in range(mj.nu):
        trn = int(mj.actuator_trntype[a])
        if trn in joint_trn:
            by_joint.setdefault(int(mj.actuator_trnid[a, 0]), []).append(a)
        elif trn == int(mujoco.mjtTrn.mjTRN_TENDON):
            for j in _tendon_joints(mj, int(mj.actuator_trnid[a, 0])):
                by_joint.setdefault(j, []).append(a)
    out = []
    for joint in joints:
        jid = mj.joint(joint).id
        acts = by_joint.get(jid, [])
        names = [mj.actuator(a).name or f"#{a}" for a in acts]
        if len(acts) != 1:
            raise ModelError(
                f"{where}: joint {joint!r} needs exactly one motor, is driven by {len(acts)} "
                f"actuator(s) {names}"
            )
        a = acts[0]
        if int(mj.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_TENDON):
            raise ModelError(
                f"{where}: joint {joint!r} is driven through a tendon by actuator {names[0]!r}; "
                "wbmc needs one motor on the joint itself (<motor joint=...>)"
            )
        kind = _actuator_kind(mj, a)
        servo = kind in (SERVO_POSITION, SERVO_VELOCITY)
        if servo and not servos_as_motors:
            raise ModelError(
                f"{where}: joint {joint!r} is driven by actuator {names[0]!r}, {kind}; wbmc "
                f"computes torques itself: {SERVOS_AS_MOTORS_HELP}"
            )
        if servo:
            limit = _servo_force_limit(mj, a, jid)
            as_torque_motor(mj, a)
            gear = float(mj.actuator_gear[a, 0])
            out.append(Motor(joint, a, names[0], gear, gear, limit, servo=kind))
            continue
        if kind is not None:
            raise ModelError(
                f"{where}: joint {joint!r} is driven by actuator {names[0]!r}, {kind}; wbmc "
                "computes torques itself and needs a <motor> (force = gear * ctrl)"
            )
        gear, gain = float(mj.actuator_gear[a, 0]), float(mj.actuator_gainprm[a, 0])
        if gear * gain == 0.0 or not math.isfinite(gear * gain):
            raise ModelError(f"{where}: motor {names[0]!r} of joint {joint!r} has gear {gear:g}")
        limit = math.inf
        if mj.actuator_ctrllimited[a]:
            lo, hi = mj.actuator_ctrlrange[a]
            limit = min(limit, min(-lo, hi) * abs(gear * gain))
        limit = min(limit, _forcerange_limit(mj, a))
        if not limit > 0:
            raise ModelError(
                f"{where}: motor {names[0]!r} of joint {joint!r}: its ctrlrange/forcerange "
                "must contain 0 on both sides (a torque in each direction)"
            )
        out.append(Motor(joint, a, names[0], gear, gear * gain, limit))
    return out


def torque_limits(
    motors: list[Motor], effort_limit: float | np.ndarray | None
) -> tuple[np.ndarray, list[str]]:
    """Each joint's torque limit [N m]: the model's (``ctrlrange * gear``, ``forcerange *
    gear``), capped by ``effort_limit`` [N m] (None: no cap); a motor limited nowhere gets
    :data:`PLACEHOLDER_LIMIT_NM`. Returns (limits, notes).

    Raises:
        ValueError: ``effort_limit`` not finite and > 0.
    """
    model = np.array([m.model_limit for m in motors], dtype=float)
    notes = []
    if effort_limit is not None:
        cap = np.broadcast_to(np.asarray(effort_limit, dtype=float), model.shape)
        if not np.all(np.isfinite(cap)) or np.any(cap <= 0):
            raise ValueError(f"effort_limit must be finite and > 0 N m, got {effort_limit!r}")
        model = np.minimum(model, cap)
    unlimited = [m.joint for m, x in zip(motors, model, strict=True) if not np.isfinite(x)]
    if unlimited:
        notes.append(
            f"no torque limit in the model for {unlimited}: {PLACEHOLDER_LIMIT_NM:g} N m "
            "(give ctrlrange, forcerange or a scene's effort_limit)"
        )
    return np.where(np.isfinite(model), model, PLACEHOLDER_LIMIT_NM), notes


# --- check-model ------------------------------------------------------------------------------
def candidate_feet(mj: mujoco.MjModel, below_m: float = 0.05) -> list[dict[str, object]]:
    """Sites and collision geoms (spheres, boxes, capsules) of the robot near its lowest point
    in the reference pose (``qpos0``): within ``below_m`` [m] of it, for a floating base."""
    data = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, data)
    shapes = {int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere", int(mujoco.mjtGeom.mjGEOM_BOX): "box",
              int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule"}  # fmt: skip
    found: list[dict[str, object]] = []
    for g in range(mj.ngeom):
        if mj.geom_bodyid[g] == 0 or not _collides(mj, g) or int(mj.geom_type[g]) not in shapes:
            continue
        point = _geom_point(mj, data, g)
        rot = data.xmat[point.body].reshape(3, 3)
        z = float((data.xpos[point.body] + rot @ point.pos)[2]) - point.radius
        name = mujoco.mj_id2name(mj, _OBJ.mjOBJ_GEOM, g)
        if name:
            found.append({"name": name, "kind": f"geom ({shapes[int(mj.geom_type[g])]})", "z": z})
    for s in range(mj.nsite):
        name = mujoco.mj_id2name(mj, _OBJ.mjOBJ_SITE, s)
        if name and mj.site_bodyid[s] != 0:
            found.append({"name": name, "kind": "site", "z": float(data.site_xpos[s, 2])})
    if not found:
        return []
    low = min(float(f["z"]) for f in found)  # type: ignore[arg-type]
    return [
        {**f, "z": round(float(f["z"]), 4)}  # type: ignore[arg-type]
        for f in sorted(found, key=lambda f: f["z"])  # type: ignore[arg-type, return-value]
        if float(f["z"]) <= low + below_m  # type: ignore[arg-type]
    ]


def robot_mass_mujoco(robot: Robot) -> float:
    """[kg] the robot's mass in MuJoCo's compiled model: its root body's subtree (a fixed base:
    every body), not the bodies welded to the world beside it."""
    mj = robot.mj
    if not robot.floating:
        return float(np.sum(mj.body_mass))
    return float(mj.body_subtreemass[mj.body(robot.root_body).id])


def check_model(path: Path | str, servos_as_motors: bool = False) -> dict[str, object]:
    """What ``wbmc check-model FILE`` prints: joints, motors (joint, gear, torque limit [N m]),
    total mass [kg], candidate feet, pinocchio vs MuJoCo (``max_rel_error_M``, ``_g``,
    ``_frames``) and the load's notes. A model that cannot load gives ``ok`` False
    and the ``error``.
    """
    from wbmc.model import load_robot  # (wbmc.model imports this module)

    path = Path(path)
    try:
        robot = load_robot(
            path, effort_limit=None, contact_sites=None, servos_as_motors=servos_as_motors
        )
    except (ValueError, OSError) as exc:
        return {"ok": False, "path": str(path), "error": str(exc)}
    found = robot.agreement
    return {
        "ok": True,
        "path": str(path),
        "model": robot.name,
        "floating_base": robot.floating,
        "joints": list(robot.joint_names),
        "motors": [
            {
                "joint": m.joint,
                "actuator": m.name,
                "gear": m.gear,
                "torque_limit_nm": float(x),
                "servo_as_motor": bool(m.servo),
            }
            for m, x in zip(robot.motors, robot.tau_limit, strict=True)
        ],
        "total_mass_kg": robot.total_mass,
        "mujoco_total_mass_kg": robot_mass_mujoco(robot),
        "candidate_feet": candidate_feet(robot.mj) if robot.floating else [],
        "contacts": list(robot.contact_sites),
        "max_rel_error_M": found.max_rel_error_M,
        "max_rel_error_g": found.max_rel_error_g,
        "max_rel_error_frames": found.max_rel_error_frames,
        "notes": list(robot.load_notes),
    }
