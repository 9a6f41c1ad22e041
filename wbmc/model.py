"""The COMAN model in both engines, and state conversion between them.

One MJCF (``assets/coman/coman.xml``) is loaded by MuJoCo (the plant) and by pinocchio (the
controller's dynamics). Joints are matched by name. The two engines differ in how they write
the floating base:

======================  ==============================  ==============================
quantity                MuJoCo (``qpos``, ``qvel``)      pinocchio (``q``, ``v``)
======================  ==============================  ==============================
base orientation        quaternion ``w x y z``           quaternion ``x y z w``
base linear velocity    world frame                      base (Waist) frame
base angular velocity   base frame                       base frame
base generalized force  force world, torque base         force base, torque base
======================  ==============================  ==============================

With ``R`` the base orientation, ``v_mj = T v_pin`` where ``T = diag(R, I_3, I_n)``; power
invariance gives ``f_pin = T^T f_mj`` and ``M_pin = T^T M_mj T``.

**Any MJCF robot** (:func:`load_robot`): joints, motors and limits are read from the file. A
*fixed-base* model (no free joint: the paper's 1- and 2-link robots) gets a free-flyer root in
pinocchio all the same, held by a permanent 6D contact at the frame ``base`` of its root body:
Eq. 3 with that contact is ``P = S`` and the gravity compensation ``g`` of the joints, exactly
a fixed base, and every attractor, the compiled tick included, runs unchanged. MuJoCo's
``qpos`` then holds the joints only; the base pose is the root body's placement.
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

REPO_ROOT = Path(__file__).resolve().parent.parent
COMAN_XML = REPO_ROOT / "assets" / "coman" / "coman.xml"

ROOT_BODY = "Waist"
SOLE_SITES = ("l_sole", "r_sole")
HAND_SITES = ("l_wrist", "r_wrist")
TORSO_SITE = "torso"

# The 23 actuated joints of the paper's COMAN (legs 2x6, waist 3, arms 2x4), in model order.
JOINT_NAMES: tuple[str, ...] = (
    "WaistLat", "WaistSag", "WaistYaw",
    "RShSag", "RShLat", "RShYaw", "RElbj",
    "LShSag", "LShLat", "LShYaw", "LElbj",
    "RHipSag", "RHipLat", "RHipYaw", "RKneeSag", "RAnkLat", "RAnkSag",
    "LHipSag", "LHipLat", "LHipYaw", "LKneeSag", "LAnkLat", "LAnkSag",
)  # fmt: skip

DEFAULT_EFFORT_LIMIT = 50.0  # [N m] the reference's placeholder; configurable per joint
BASE_SITE = "base"  # a fixed-base robot's permanent contact: its root body's frame


def load_mujoco(
    xml_path: Path | str = COMAN_XML, effort_limit: float | np.ndarray = DEFAULT_EFFORT_LIMIT
) -> mujoco.MjModel:
    """Load the MJCF into MuJoCo, with every motor's ctrlrange set to +-``effort_limit`` [N m]."""
    model = mujoco.MjModel.from_xml_path(str(xml_path))
    limit = np.broadcast_to(np.asarray(effort_limit, dtype=float), (model.nu,))
    if not np.all(np.isfinite(limit)) or np.any(limit <= 0):
        raise ValueError(f"effort_limit must be finite and > 0 N m, got {effort_limit!r}")
    model.actuator_ctrlrange[:, 0] = -limit
    model.actuator_ctrlrange[:, 1] = limit
    return model


def load_pinocchio(xml_path: Path | str = COMAN_XML) -> pin.Model:
    """Load the same MJCF into pinocchio (free-flyer root, armature included)."""
    return pin.buildModelFromMJCF(str(xml_path))


def load_pinocchio_fixed_base(xml_path: Path | str) -> pin.Model:
    """A fixed-base MJCF into pinocchio with a free-flyer root and a frame :data:`BASE_SITE`
    on the root joint (the permanent contact). The file's keyframes are left out: they are
    sized for MuJoCo's joints-only ``qpos``, which pinocchio's parser refuses."""
    text = re.sub(r"<keyframe>.*?</keyframe>", "", Path(xml_path).read_text(), flags=re.S)
    with tempfile.TemporaryDirectory() as tmp:  # (no meshes to resolve: a copy is enough)
        copy = Path(tmp) / Path(xml_path).name
        copy.write_text(text)
        model = pin.buildModelFromMJCFAndRootJoint(str(copy), pin.JointModelFreeFlyer(), "root")
    model.addFrame(pin.Frame(BASE_SITE, 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model


@dataclass
class Coman:
    """Both engines' models of a robot (COMAN by default) and the index maps between them.

    Attributes:
        mj: MuJoCo model (the plant).
        pin: pinocchio model (the controller's dynamics).
        joint_names: the actuated joints, in pinocchio's order (v[6:]).
        mj_qpos_idx / mj_dof_idx: MuJoCo qpos / qvel address of each joint of ``joint_names``.
        mj_act_idx: MuJoCo actuator driving each joint of ``joint_names``.
        q_lower / q_upper: joint limits [rad], in ``joint_names`` order.
        tau_limit: actuator effort limit [N m] per joint.
    """

    mj: mujoco.MjModel
    pin: pin.Model
    joint_names: tuple[str, ...]
    mj_qpos_idx: np.ndarray
    mj_dof_idx: np.ndarray
    mj_act_idx: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    tau_limit: np.ndarray
    xml_path: Path = field(default=COMAN_XML)
    floating: bool = True  # False: a fixed base, held by the permanent contact ``base``
    base_q: np.ndarray = field(default_factory=lambda: np.zeros(0))  # fixed: pinocchio's base q
    contact_sites: tuple[str, ...] = SOLE_SITES  # the sites that may be supports
    point_contacts: tuple[str, ...] = ()  # of those, the point feet (3D contacts, not 6D)
    root_body: str = ROOT_BODY  # MuJoCo's root body (the free one, or the fixed base)

    @property
    def name(self) -> str:
        """The MuJoCo model's name (``coman``, ``one_link`` ...)."""
        return str(self.mj.names[: self.mj.names.index(b"\0")].decode()) if self.mj.names else ""

    @property
    def sites(self) -> tuple[str, ...]:
        """Every site of the MuJoCo model, by name."""
        return tuple(self.mj.site(i).name for i in range(self.mj.nsite))

    def contact_rows(self, site: str) -> int:
        """Rows of a contact's constraint: 3 for a point foot (its velocity), 6 for a sole."""
        return 3 if site in self.point_contacts else 6

    @property
    def hand_sites(self) -> tuple[str, ...]:
        """The sites that carry an end effector by default: COMAN's wrists (when present)."""
        return tuple(s for s in HAND_SITES if s in self.sites)

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @property
    def nv(self) -> int:
        return self.pin.nv

    @property
    def total_mass(self) -> float:
        return float(pin.computeTotalMass(self.pin))

    # --- state conversion -------------------------------------------------------------
    def q_from_mj(self, qpos: np.ndarray) -> np.ndarray:
        """pinocchio configuration q (nq) from MuJoCo qpos."""
        q = np.empty(self.pin.nq)
        if self.floating:
            q[0:3] = qpos[0:3]
            q[3:6] = qpos[4:7]
            q[6] = qpos[3]
        else:
            q[0:7] = self.base_q
        q[7:] = qpos[self.mj_qpos_idx]
        return q

    def qpos_from_pin(self, q: np.ndarray, qpos: np.ndarray | None = None) -> np.ndarray:
        """MuJoCo qpos from pinocchio q (joints the pin model lacks keep ``qpos``'s values)."""
        out = np.zeros(self.mj.nq) if qpos is None else np.array(qpos, dtype=float)
        if self.floating:
            out[0:3] = q[0:3]
            out[3] = q[6]
            out[4:7] = q[3:6]
        out[self.mj_qpos_idx] = q[7:]
        return out

    def v_from_mj(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """pinocchio velocity v (nv) from MuJoCo qpos, qvel (a fixed base: zero base twist)."""
        v = np.empty(self.pin.nv)
        if self.floating:
            rot = base_rotation_from_mj(qpos)
            v[0:3] = rot.T @ qvel[0:3]
            v[3:6] = qvel[3:6]
        else:
            v[0:6] = 0.0
        v[6:] = qvel[self.mj_dof_idx]
        return v

    def qvel_from_pin(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo qvel from pinocchio (q, v)."""
        out = np.zeros(self.mj.nv)
        if self.floating:
            rot = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
            out[0:3] = rot @ v[0:3]
            out[3:6] = v[3:6]
        out[self.mj_dof_idx] = v[6:]
        return out

    def force_to_pin(self, qpos: np.ndarray, f_mj: np.ndarray) -> np.ndarray:
        """A MuJoCo generalized force (nv) in pinocchio's coordinates: ``f_pin = T^T f_mj``
        (a fixed base takes no generalized force: zero base part)."""
        f = np.empty(self.pin.nv)
        if self.floating:
            rot = base_rotation_from_mj(qpos)
            f[0:3] = rot.T @ f_mj[0:3]
            f[3:6] = f_mj[3:6]
        else:
            f[0:6] = 0.0
        f[6:] = f_mj[self.mj_dof_idx]
        return f

    def velocity_map(self, qpos: np.ndarray) -> np.ndarray:
        """T (mj nv x pin nv) with ``v_mj = T v_pin`` (in MuJoCo dof order for the joints)."""
        t = np.zeros((self.mj.nv, self.pin.nv))
        if self.floating:
            t[0:3, 0:3] = base_rotation_from_mj(qpos)
            t[3:6, 3:6] = np.eye(3)
        t[self.mj_dof_idx, np.arange(6, self.pin.nv)] = 1.0
        return t

    def ctrl_from_tau(self, tau: np.ndarray) -> np.ndarray:
        """MuJoCo ctrl (nu) from joint torques in ``joint_names`` order."""
        ctrl = np.zeros(self.mj.nu)
        ctrl[self.mj_act_idx] = tau
        return ctrl


def base_rotation_from_mj(qpos: np.ndarray) -> np.ndarray:
    """Base rotation matrix (world from base) from MuJoCo's wxyz quaternion in qpos[3:7]."""
    w, x, y, z = (float(c) for c in qpos[3:7])
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
            [s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)],
            [s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)],
        ]
    )


def load_coman(
    xml_path: Path | str = COMAN_XML, effort_limit: float | np.ndarray = DEFAULT_EFFORT_LIMIT
) -> Coman:
    """Load COMAN (or another floating-base MJCF with its sole sites) into both engines."""
    return load_robot(xml_path, effort_limit)


def load_robot(
    xml_path: Path | str = COMAN_XML,
    effort_limit: float | np.ndarray = DEFAULT_EFFORT_LIMIT,
    contact_sites: tuple[str, ...] | None = None,
) -> Coman:
    """Load any MJCF robot into both engines and build the name maps between them.

    A model with a free joint is a floating base (its supports: ``contact_sites``, COMAN's
    soles by default); one without is a fixed base held by the permanent contact
    :data:`BASE_SITE` (see the module docstring). Every hinge joint must have exactly one
    motor.

    Raises:
        ValueError: naming what the model lacks (no actuated joint, a joint without a motor,
            an unknown contact site).
    """
    xml_path = Path(xml_path)
    mj = load_mujoco(xml_path, effort_limit)
    floating = bool(mj.njnt) and int(mj.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
    if floating:
        pm = load_pinocchio(xml_path)
        if pm.joints[1].shortname() != "JointModelFreeFlyer":
            raise ValueError(
                f"{xml_path}: the root joint must be free, got {pm.joints[1].shortname()}"
            )
        root_body = mj.body(int(mj.jnt_bodyid[0])).name
        contacts = SOLE_SITES if contact_sites is None else tuple(contact_sites)
        base_q = np.zeros(0)
    else:
        if mj.nu == 0:
            raise ValueError(f"{xml_path}: the model has no actuators (motors) to control")
        pm = load_pinocchio_fixed_base(xml_path)
        root_body = mj.body(1).name if mj.nbody > 1 else "world"
        contacts = (BASE_SITE,)
        pos, quat = mj.body_pos[1], mj.body_quat[1]  # the root body's placement in the world
        base_q = np.concatenate([pos, quat[1:], quat[:1]])  # pinocchio: x y z w
    joint_names = tuple(pm.names[2:])
    if not joint_names:
        raise ValueError(f"{xml_path}: the model has no actuated joints")
    qpos_idx, dof_idx, act_idx = [], [], []
    lower, upper = [], []
    for name in joint_names:
        jid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ValueError(f"{xml_path}: joint {name!r} is in pinocchio's model but not MuJoCo's")
        qpos_idx.append(mj.jnt_qposadr[jid])
        dof_idx.append(mj.jnt_dofadr[jid])
        acts = np.flatnonzero(
            (mj.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT) & (mj.actuator_trnid[:, 0] == jid)
        )
        if len(acts) != 1:
            raise ValueError(f"{xml_path}: joint {name!r} needs exactly one motor, has {len(acts)}")
        act_idx.append(acts[0])
        lower.append(mj.jnt_range[jid, 0])
        upper.append(mj.jnt_range[jid, 1])
    frames = {f.name for f in pm.frames if f.type == pin.FrameType.OP_FRAME}
    unknown = [s for s in contacts if s not in frames]
    if unknown:
        raise ValueError(
            f"{xml_path}: unknown contact site(s) {unknown}; the model's sites are {sorted(frames)}"
        )
    geom_types = {mj.geom(i).name: int(mj.geom_type[i]) for i in range(mj.ngeom)}
    point = tuple(  # a contact site with a sphere of its name: a point foot
        s for s in contacts if geom_types.get(s) == int(mujoco.mjtGeom.mjGEOM_SPHERE)
    )
    act = np.array(act_idx)
    return Coman(
        mj=mj,
        pin=pm,
        joint_names=joint_names,
        mj_qpos_idx=np.array(qpos_idx),
        mj_dof_idx=np.array(dof_idx),
        mj_act_idx=act,
        q_lower=np.array(lower),
        q_upper=np.array(upper),
        tau_limit=mj.actuator_ctrlrange[act, 1].copy(),
        xml_path=xml_path,
        floating=floating,
        base_q=base_q,
        contact_sites=contacts,
        point_contacts=point,
        root_body=root_body,
    )


Robot = Coman  # any robot loaded by :func:`load_robot` (COMAN is one)
