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
"""

from __future__ import annotations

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


@dataclass
class Coman:
    """Both engines' models of COMAN and the index maps between them.

    Attributes:
        mj: MuJoCo model (the plant).
        pin: pinocchio model (the controller's dynamics).
        joint_names: the 23 actuated joints, in pinocchio's order (v[6:]).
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
        q[0:3] = qpos[0:3]
        q[3:6] = qpos[4:7]
        q[6] = qpos[3]
        q[7:] = qpos[self.mj_qpos_idx]
        return q

    def qpos_from_pin(self, q: np.ndarray, qpos: np.ndarray | None = None) -> np.ndarray:
        """MuJoCo qpos from pinocchio q (joints the pin model lacks keep ``qpos``'s values)."""
        out = np.zeros(self.mj.nq) if qpos is None else np.array(qpos, dtype=float)
        out[0:3] = q[0:3]
        out[3] = q[6]
        out[4:7] = q[3:6]
        out[self.mj_qpos_idx] = q[7:]
        return out

    def v_from_mj(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """pinocchio velocity v (nv) from MuJoCo qpos, qvel (base linear velocity to base frame)."""
        rot = base_rotation_from_mj(qpos)
        v = np.empty(self.pin.nv)
        v[0:3] = rot.T @ qvel[0:3]
        v[3:6] = qvel[3:6]
        v[6:] = qvel[self.mj_dof_idx]
        return v

    def qvel_from_pin(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo qvel from pinocchio q, v."""
        rot = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        out = np.zeros(self.mj.nv)
        out[0:3] = rot @ v[0:3]
        out[3:6] = v[3:6]
        out[self.mj_dof_idx] = v[6:]
        return out

    def force_to_pin(self, qpos: np.ndarray, f_mj: np.ndarray) -> np.ndarray:
        """A MuJoCo generalized force (nv) in pinocchio's coordinates: ``f_pin = T^T f_mj``."""
        rot = base_rotation_from_mj(qpos)
        f = np.empty(self.pin.nv)
        f[0:3] = rot.T @ f_mj[0:3]
        f[3:6] = f_mj[3:6]
        f[6:] = f_mj[self.mj_dof_idx]
        return f

    def velocity_map(self, qpos: np.ndarray) -> np.ndarray:
        """T (nv x nv) with ``v_mj = T v_pin`` (in MuJoCo dof order for the joints)."""
        t = np.zeros((self.mj.nv, self.pin.nv))
        t[0:3, 0:3] = base_rotation_from_mj(qpos)
        t[3:6, 3:6] = np.eye(3)
        t[self.mj_dof_idx, np.arange(6, self.pin.nv)] = 1.0
        return t

    def ctrl_from_tau(self, tau: np.ndarray) -> np.ndarray:
        """MuJoCo ctrl vector (nu) from joint torques in ``joint_names`` order."""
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
    """Load COMAN into both engines and build the name maps between them."""
    mj = load_mujoco(xml_path, effort_limit)
    pm = load_pinocchio(xml_path)
    if pm.joints[1].shortname() != "JointModelFreeFlyer":
        raise ValueError(f"{xml_path}: the root joint must be free, got {pm.joints[1].shortname()}")
    joint_names = tuple(pm.names[2:])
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
        xml_path=Path(xml_path),
    )
