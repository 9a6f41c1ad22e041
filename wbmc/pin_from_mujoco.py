"""The controller's pinocchio model, built from MuJoCo's compiled model.

MuJoCo's compiler has already read the file the way MuJoCo reads it: ``<include>``, default
classes, ``childclass``, angle units, ``fromto``, inertias from geoms, armature. Building
pinocchio's model from the compiled ``MjModel`` instead of parsing the MJCF a second time
means both engines simulate one robot by construction; :func:`wbmc.check.verify` still
compares them at random states when a model loads (mass matrix, gravity torque, frames).

MuJoCo's forward kinematics (``mj_kinematics``), mirrored joint by joint:

* a body's frame is its parent's frame times ``(body_pos, body_quat)``;
* a hinge with anchor ``a`` (``jnt_pos``), axis ``u`` (``jnt_axis``, body frame) and reference
  ``r`` (``qpos0``) rotates the body by ``q - r`` about ``u`` through ``a``: pinocchio's joint
  placement is ``T(a) R(u, -r)`` in the body frame, its motion ``R(u, q)``, and the body sits at
  ``T(-a)`` in the joint frame; several hinges on one body are chained in file order, each its
  own pinocchio joint under the MJCF joint's name;
* a slide translates by ``(q - r) u``: placement ``T(-r u)``;
* a free joint sets the body's pose (``qpos`` = position, quaternion ``w x y z``): pinocchio's
  free-flyer with the body frame as its joint frame.

Bodies welded to the world beside the robot (a table, mocap targets, terrain) become frames of
pinocchio's universe. A model without a free joint (a fixed base: the paper's 1- and 2-link
robots) gets a free-flyer root all the same, at its root body's frame (``base_q``), held by a
permanent contact (:data:`wbmc.model.BASE_SITE`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

_JNT = mujoco.mjtJoint
_OBJ = mujoco.mjtObj
_AXES = {0: pin.JointModelRX, 1: pin.JointModelRY, 2: pin.JointModelRZ}
_SLIDES = {0: pin.JointModelPX, 1: pin.JointModelPY, 2: pin.JointModelPZ}
FREE_JOINT_NAME = "root_joint"  # an unnamed free joint's (or a fixed base's root's) name
MAX_DOFS = 100  # a humanoid has 25-60; pinocchio's data grows with the cube of a wide tree's
MAX_BODIES = 1000  # (100 sibling joints: 0.19 GB, 200: 0.68 GB, 500: 8 GB)


class UnsupportedModel(ValueError):
    """A compiled MuJoCo model the controller cannot represent (naming the element and why)."""


@dataclass(frozen=True)
class Built:
    """pinocchio's model of a compiled MuJoCo model.

    Attributes:
        model: the pinocchio model (joints named as in the MJCF, a BODY frame per MuJoCo body,
            an OP frame per named site).
        floating: the robot has a free joint (else a fixed base held at ``base_q``).
        root_body: MuJoCo id of the robot's root body (the free one, or the fixed base's).
        base_q: a fixed base's pinocchio root configuration (x y z, quaternion x y z w): its
            root body's placement in the world; empty for a floating base.
        joints: MuJoCo joint id of each pinocchio joint after the root, in pinocchio's order.
    """

    model: pin.Model
    floating: bool
    root_body: int
    base_q: np.ndarray
    joints: tuple[int, ...]


def _se3(quat_wxyz: np.ndarray, pos: np.ndarray) -> pin.SE3:
    w, x, y, z = (float(c) for c in quat_wxyz)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), np.array(pos, float))


def _rotation(axis: np.ndarray, angle: float) -> pin.SE3:
    return pin.SE3(pin.AngleAxis(angle, np.asarray(axis, float)).toRotationMatrix(), np.zeros(3))


def _aligned(axis: np.ndarray) -> int | None:
    """0, 1, 2 when ``axis`` is +x, +y or +z (to 1e-12), else None."""
    for k in range(3):
        if abs(axis[k] - 1.0) <= 1e-12 and np.all(np.abs(np.delete(axis, k)) <= 1e-12):
            return k
    return None


def _name(mj: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(mj, obj, i) or ""


def _body_label(mj: mujoco.MjModel, b: int) -> str:
    return _name(mj, _OBJ.mjOBJ_BODY, b) or f"body{b}"


def _free_joints(mj: mujoco.MjModel) -> list[int]:
    return [j for j in range(mj.njnt) if int(mj.jnt_type[j]) == int(_JNT.mjJNT_FREE)]


def _subtree(mj: mujoco.MjModel, root: int) -> set[int]:
    inside = {root}
    for b in range(root + 1, mj.nbody):
        if int(mj.body_parentid[b]) in inside:
            inside.add(b)
    return inside


def robot_root(mj: mujoco.MjModel, where: str = "model") -> tuple[bool, int]:
    """(floating, root body id) of the one robot a compiled model holds.

    A floating robot is the body with the model's one free joint; without a free joint the
    robot is fixed to the world and its root is the first body of the world's children that
    has a joint.

    Raises:
        UnsupportedModel: more than one free joint, a free joint below the top level, or a
            joint outside the robot (naming it).
    """
    free = _free_joints(mj)
    if len(free) > 1:
        bodies = [_body_label(mj, int(mj.jnt_bodyid[j])) for j in free]
        raise UnsupportedModel(
            f"{where}: {len(free)} free bodies {bodies}; wbmc controls one robot (one free "
            "joint): weld the others or remove them"
        )
    if free:
        root = int(mj.jnt_bodyid[free[0]])
        if int(mj.body_parentid[root]) != 0:
            raise UnsupportedModel(
                f"{where}: the free joint of body {_body_label(mj, root)!r} is not at the top "
                "level (its body must be a child of the world)"
            )
        robot = _subtree(mj, root)
        for j in range(mj.njnt):
            if int(mj.jnt_bodyid[j]) not in robot:
                raise UnsupportedModel(
                    f"{where}: joint {_name(mj, _OBJ.mjOBJ_JOINT, j) or f'#{j}'!r} (body "
                    f"{_body_label(mj, int(mj.jnt_bodyid[j]))!r}) is outside the robot (the "
                    f"free body {_body_label(mj, root)!r} and what it carries); wbmc controls "
                    "one robot"
                )
        return True, root
    movers = [b for b in range(1, mj.nbody) if int(mj.body_jntnum[b]) > 0]
    if not movers:
        return False, 1 if mj.nbody > 1 else 0
    top = int(mj.body_rootid[movers[0]])
    return False, top


def check_size(mj: mujoco.MjModel, where: str = "model") -> None:
    """Refuse a model too large to build (before anything is built from it).

    Raises:
        UnsupportedModel: naming the count and the limit.
    """
    for what, count, limit in (
        ("degrees of freedom", int(mj.nv), MAX_DOFS),
        ("bodies", int(mj.nbody) - 1, MAX_BODIES),
    ):
        if count > limit:
            raise UnsupportedModel(
                f"{where}: the model has {count} {what}; wbmc runs models of at most {limit} "
                "(a humanoid has 25-60 degrees of freedom)"
            )


def _check_joint(mj: mujoco.MjModel, j: int, where: str) -> str:
    name = _name(mj, _OBJ.mjOBJ_JOINT, j)
    kind = int(mj.jnt_type[j])
    body = _body_label(mj, int(mj.jnt_bodyid[j]))
    if kind == int(_JNT.mjJNT_BALL):
        raise UnsupportedModel(
            f"{where}: joint {name or f'#{j}'!r} (body {body!r}) is a ball joint; wbmc drives "
            "hinge and slide joints (write it as three hinges)"
        )
    if not name:
        raise UnsupportedModel(
            f"{where}: joint #{j} of body {body!r} has no name; wbmc needs a name for every "
            "joint it drives"
        )
    return name


def build(mj: mujoco.MjModel, where: str = "model") -> Built:
    """pinocchio's model of the robot in a compiled MuJoCo model (see the module's text).

    Raises:
        UnsupportedModel: naming the element the controller cannot represent.
    """
    check_size(mj, where)
    floating, root = robot_root(mj, where)
    pm = pin.Model()
    pm.name = bytes(mj.names[: mj.names.index(b"\0")]).decode() if mj.names else ""
    universe_frame = 0
    if floating:
        free = _free_joints(mj)[0]
        root_name = _name(mj, _OBJ.mjOBJ_JOINT, free) or FREE_JOINT_NAME
        base_world = pin.SE3.Identity()
        base_q = np.zeros(0)
    else:
        root_name = FREE_JOINT_NAME
        data = mujoco.MjData(mj)
        mujoco.mj_kinematics(mj, data)  # the fixed root body's world placement
        base_world = _se3(data.xquat[root], data.xpos[root]) if root > 0 else pin.SE3.Identity()
        quat = pin.Quaternion(base_world.rotation)
        base_q = np.concatenate([base_world.translation, [quat.x, quat.y, quat.z, quat.w]])
    root_joint = pm.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), root_name)
    pm.addJointFrame(root_joint, universe_frame)
    # per MuJoCo body: (pinocchio joint it moves with, its frame in that joint's frame, frame id)
    attach: dict[int, tuple[int, pin.SE3, int]] = {0: (0, pin.SE3.Identity(), universe_frame)}
    joints: list[int] = []
    qpos0 = _reference(mj)
    for b in range(1, mj.nbody):
        parent = int(mj.body_parentid[b])
        if floating and b == root:  # the free joint: the body's frame is the joint's
            joint, placement = root_joint, pin.SE3.Identity()
            prev = int(pm.getFrameId(root_name, pin.FrameType.JOINT))
        else:
            joint, above, prev = attach[parent]
            if not floating and parent == 0:  # a fixed base: the world's children ride the root
                joint, above = root_joint, base_world.inverse()
                prev = int(pm.getFrameId(root_name, pin.FrameType.JOINT))
            placement = above * _se3(mj.body_quat[b], mj.body_pos[b])
            for j in range(int(mj.body_jntadr[b]), int(mj.body_jntadr[b] + mj.body_jntnum[b])):
                if int(mj.jnt_type[j]) == int(_JNT.mjJNT_FREE):
                    continue  # (robot_root allowed it only on the root)
                name = _check_joint(mj, j, where)
                axis = np.asarray(mj.jnt_axis[j], float)
                ref = float(qpos0[int(mj.jnt_qposadr[j])])
                k = _aligned(axis)
                lo, hi = mj.jnt_range[j] if mj.jnt_limited[j] else (-np.inf, np.inf)
                anchor = pin.SE3(np.eye(3), np.asarray(mj.jnt_pos[j], float))
                if int(mj.jnt_type[j]) == int(_JNT.mjJNT_HINGE):
                    model = _AXES[k]() if k is not None else pin.JointModelRevoluteUnaligned(axis)
                    at = placement * anchor * _rotation(axis, -ref)
                    after = anchor.inverse()
                else:  # slide
                    model = (
                        _SLIDES[k]() if k is not None else pin.JointModelPrismaticUnaligned(axis)
                    )
                    at = placement * pin.SE3(np.eye(3), -ref * axis)
                    after = pin.SE3.Identity()
                joint = pm.addJoint(
                    joint,
                    model,
                    at,
                    name,
                    np.array([np.inf]),
                    np.array([np.inf]),
                    np.array([float(lo)]),
                    np.array([float(hi)]),
                )
                prev = int(pm.addJointFrame(joint, prev))
                joints.append(j)
                placement = after
        body_to_joint = placement
        local = _body_inertia(mj, b)
        pm.appendBodyToJoint(joint, local, body_to_joint)  # (it moves Y itself)
        fid = int(pm.addBodyFrame(_body_label(mj, b), joint, body_to_joint, prev))
        attach[b] = (joint, body_to_joint, fid)
    for s in range(mj.nsite):
        name = _name(mj, _OBJ.mjOBJ_SITE, s)
        if not name:
            continue
        joint, body_to_joint, fid = attach[int(mj.site_bodyid[s])]
        local = body_to_joint * _se3(mj.site_quat[s], mj.site_pos[s])
        pm.addFrame(pin.Frame(name, joint, fid, local, pin.FrameType.OP_FRAME))
    armature = np.zeros(pm.nv)
    for k, j in enumerate(joints):
        armature[pm.joints[k + 2].idx_v] = mj.dof_armature[int(mj.jnt_dofadr[j])]
    if floating:
        adr = int(mj.jnt_dofadr[_free_joints(mj)[0]])
        armature[0:6] = mj.dof_armature[adr : adr + 6]
    pm.armature = armature
    pm.gravity = pin.Motion(np.array(mj.opt.gravity, dtype=float), np.zeros(3))
    return Built(pm, floating, root, base_q, tuple(joints))


def _reference(mj: mujoco.MjModel) -> np.ndarray:
    """Each joint's reference ``qpos0`` (a hinge's or slide's ``ref``): its zero in MuJoCo."""
    return np.asarray(mj.qpos0, float)


def _body_inertia(mj: mujoco.MjModel, b: int) -> pin.Inertia:
    """A MuJoCo body's spatial inertia in its own frame (``body_mass``, com ``body_ipos``,
    principal inertia ``body_inertia`` about the axes ``body_iquat``)."""
    rot = _se3(mj.body_iquat[b], np.zeros(3)).rotation
    return pin.Inertia(
        float(mj.body_mass[b]),
        np.array(mj.body_ipos[b], dtype=float),
        rot @ np.diag(np.asarray(mj.body_inertia[b], float)) @ rot.T,
    )
