"""A robot (COMAN by default) in both engines, and state conversion between them.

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

**Model data**: what the code needs to know about a robot beyond its dynamics (which sites
are feet, which are hands, the joint a figure studies, where a push lands, when it has
fallen) is the model's own, in its MJCF's ``<custom>`` elements (keys ``wbmc:...``, read by
:func:`model_data`; generic defaults where a model says nothing). No robot's names are
written in the code: COMAN's are in ``assets/coman/coman.xml``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from wbmc.check import (
    Agreement,
    ContactPoint,
    ModelError,
    Motor,
    add_contact_frame,
    contact_point,
    motor_table,
    torque_limits,
    verify,
)
from wbmc.line_soles import free_rows
from wbmc.pin_from_mujoco import build as build_pinocchio

REPO_ROOT = Path(__file__).resolve().parent.parent
COMAN_XML = REPO_ROOT / "assets" / "coman" / "coman.xml"  # the project's robot: the default

DEFAULT_EFFORT_LIMIT = 50.0  # [N m] the reference's placeholder; configurable per joint
BASE_SITE = "base"  # a fixed-base robot's permanent contact: its root body's frame
AXES = {3: "x axis", 4: "y axis", 5: "z axis"}  # a sole's rotational rows
KEY_PREFIX = "wbmc:"  # the model data this project reads from an MJCF's <custom> elements


@dataclass(frozen=True)
class FallRule:
    """When a floating robot has fallen: its root body (the free joint's) lower than
    ``height_m`` [m] (absolute; None: ``height_fraction`` of its height at the start), or its
    z axis tilted more than ``tilt_deg`` [deg] from the world's."""

    height_m: float | None = None
    height_fraction: float = 0.6
    tilt_deg: float = 50.0

    def height_threshold(self, start_height_m: float) -> float:
        """The root body's height [m] below which the robot has fallen."""
        if self.height_m is not None:
            return self.height_m
        return self.height_fraction * float(start_height_m)


@dataclass(frozen=True)
class ModelData:
    """What an MJCF states about its robot in ``<custom>`` (keys :data:`KEY_PREFIX` ...), with
    the generic defaults where it says nothing (see :func:`model_data`)."""

    studied_joints: tuple[str, ...]  # the joints a run's figure studies, preferred first
    feet: tuple[str, ...]  # the sites that may be supports (a floating base)
    hands: tuple[str, ...]  # the sites that carry an end effector by default
    push_body: str  # the body a push acts on
    fall_rule: FallRule


_TEXT_KEYS = ("studied_joints", "feet", "hands", "push_body")
_NUMERIC_KEYS = {  # key: (lowest excluded, highest included, unit)
    "fall_height_m": (0.0, math.inf, "m"),
    "fall_height_fraction": (0.0, 1.0, ""),
    "fall_tilt_deg": (0.0, 180.0, "deg"),
}
_PER_SITE_KEYS = ("foot_geom:", "touch_sensor:", "label:")  # wbmc:foot_geom:<site>, ...


def _names(mj: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(mj, obj, i) or "" for i in range(count)]


def custom_text(mj: mujoco.MjModel, key: str) -> str | None:
    """The ``<custom><text name=key data=.../>`` of a model (None when absent)."""
    i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_TEXT, key)
    if i < 0:
        return None
    adr, size = int(mj.text_adr[i]), int(mj.text_size[i])
    return bytes(mj.text_data[adr : adr + size]).split(b"\0", 1)[0].decode()


def _custom_number(mj: mujoco.MjModel, key: str, where: str) -> float | None:
    i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_NUMERIC, key)
    if i < 0:
        return None
    adr, size = int(mj.numeric_adr[i]), int(mj.numeric_size[i])
    lo, hi, unit = _NUMERIC_KEYS[key.removeprefix(KEY_PREFIX)]
    value = float(mj.numeric_data[adr]) if size == 1 else math.nan
    if not (size == 1 and math.isfinite(value) and lo < value and value <= hi):
        shown = mj.numeric_data[adr : adr + size].tolist()
        raise ValueError(
            f"{where}: <custom> {key} must be one number in ({lo:g}, {hi:g}] {unit}".rstrip()
            + f", got {shown}"
        )
    return value


def _key_allowed(kind: str, key: str) -> bool:
    if kind == "numeric":
        return key in _NUMERIC_KEYS
    return key in _TEXT_KEYS or any(key.startswith(k) and len(key) > len(k) for k in _PER_SITE_KEYS)


def _check_keys(mj: mujoco.MjModel, where: str) -> None:
    """Every ``wbmc:`` key of the model is one this project reads, of the right element."""
    allowed = [f"{KEY_PREFIX}{k}" for k in (*_TEXT_KEYS, *_NUMERIC_KEYS)]
    allowed += [f"{KEY_PREFIX}{k}<site>" for k in _PER_SITE_KEYS]
    for kind, obj, count in (
        ("text", mujoco.mjtObj.mjOBJ_TEXT, mj.ntext),
        ("numeric", mujoco.mjtObj.mjOBJ_NUMERIC, mj.nnumeric),
    ):
        for name in _names(mj, obj, count):
            if name.startswith(KEY_PREFIX) and not _key_allowed(kind, name[len(KEY_PREFIX) :]):
                raise ValueError(
                    f"{where}: unknown <custom> {kind} {name!r}; allowed: {', '.join(allowed)} "
                    "(numbers as <numeric>, names as <text>)"
                )


def _listed(
    mj: mujoco.MjModel, key: str, known: Sequence[str], what: str, where: str
) -> tuple[str, ...] | None:
    """The names a text key lists (None when absent), each checked against ``known``."""
    text = custom_text(mj, f"{KEY_PREFIX}{key}")
    if text is None:
        return None
    names = tuple(text.split())
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise ValueError(
            f"{where}: <custom> {KEY_PREFIX}{key}: unknown {what}(s) {unknown or [text]}; the "
            f"model's {what}s are {sorted(known)}"
        )
    return names


def model_data(mj: mujoco.MjModel, where: str = "model") -> ModelData:
    """A model's data (its ``<custom>`` keys), generic defaults for what it does not state:

    ======================================  =============================================
    key (``<text>`` names, ``<numeric>``)   default
    ======================================  =============================================
    ``wbmc:studied_joints`` (joints)        the first hinge joint
    ``wbmc:feet`` (sites)                   none (a fixed base: its base contact)
    ``wbmc:hands`` (sites)                  none
    ``wbmc:push_body`` (a body)             the free joint's body; a fixed base: the last
    ``wbmc:fall_height_m`` (numeric)        unset: relative, ``wbmc:fall_height_fraction``
    ``wbmc:fall_height_fraction``           0.6 of the root body's start height
    ``wbmc:fall_tilt_deg``                  50 deg
    ``wbmc:foot_geom:<site>`` (a geom)      the geom named like the foot's site
    ``wbmc:touch_sensor:<site>``            ``<site>_touch``, else the touch sensor on the
                                            site's body
    ``wbmc:label:<site>`` (any text)        the site's name: what a page calls the site
    ======================================  =============================================

    Raises:
        ValueError: naming the key, what it names that the model lacks, or the allowed range.
    """
    _check_keys(mj, where)
    hinges = [
        mj.joint(i).name
        for i in range(mj.njnt)
        if int(mj.jnt_type[i]) == int(mujoco.mjtJoint.mjJNT_HINGE)
    ]
    sites = _names(mj, mujoco.mjtObj.mjOBJ_SITE, mj.nsite)
    bodies = _names(mj, mujoco.mjtObj.mjOBJ_BODY, mj.nbody)
    floating = bool(mj.njnt) and int(mj.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
    studied = _listed(mj, "studied_joints", hinges, "hinge joint", where)
    push = _listed(mj, "push_body", bodies, "body", where)
    if push is not None and len(push) != 1:
        raise ValueError(f"{where}: <custom> {KEY_PREFIX}push_body names one body, got {push}")
    if push is None:  # a floating robot: its trunk; a fixed base: its last body
        push = (bodies[int(mj.jnt_bodyid[0])] if floating else bodies[-1],)
    height_m = _custom_number(mj, f"{KEY_PREFIX}fall_height_m", where)
    fraction = _custom_number(mj, f"{KEY_PREFIX}fall_height_fraction", where)
    if height_m is not None and fraction is not None:
        raise ValueError(
            f"{where}: <custom> give {KEY_PREFIX}fall_height_m (absolute) or "
            f"{KEY_PREFIX}fall_height_fraction (of the start height), not both"
        )
    tilt = _custom_number(mj, f"{KEY_PREFIX}fall_tilt_deg", where)
    generic = FallRule()
    rule = FallRule(
        height_m=height_m,
        height_fraction=generic.height_fraction if fraction is None else fraction,
        tilt_deg=generic.tilt_deg if tilt is None else tilt,
    )
    return ModelData(
        studied_joints=studied or tuple(hinges[:1]),
        feet=_listed(mj, "feet", sites, "site", where) or (),
        hands=_listed(mj, "hands", sites, "site", where) or (),
        push_body=push[0],
        fall_rule=rule,
    )


def foot_geom_name(mj: mujoco.MjModel, site: str) -> str:
    """The name of a foot's geom: ``wbmc:foot_geom:<site>``, else the site's own name (a
    point foot's sphere); :func:`wbmc.contacts.foot_geom` checks that it exists."""
    return custom_text(mj, f"{KEY_PREFIX}foot_geom:{site}") or site


def load_mujoco(xml_path: Path | str = COMAN_XML) -> mujoco.MjModel:
    """Load the MJCF into MuJoCo as written (:func:`load_robot` sets the motors' limits)."""
    return mujoco.MjModel.from_xml_path(str(xml_path))


@dataclass
class Robot:
    """Both engines' models of one robot (COMAN is one), the index maps between them, and
    what its model states about it (:class:`ModelData`).

    Attributes:
        mj: MuJoCo model (the plant).
        pin: pinocchio model (the controller's dynamics).
        joint_names: the actuated joints, in pinocchio's order (v[6:]).
        mj_qpos_idx / mj_dof_idx: MuJoCo qpos / qvel address of each joint of ``joint_names``.
        mj_act_idx: MuJoCo actuator driving each joint of ``joint_names``.
        q_lower / q_upper: joint limits [rad], in ``joint_names`` order.
        tau_limit: torque limit [N m] per joint (:func:`load_robot`); torque_per_ctrl: its
            ``tau / ctrl`` (the motor's gear); motors, contact_points, agreement: wbmc.check's.
        contact_sites: the sites that may be supports (the model's feet, a scene's choice, or
            a fixed base's :data:`BASE_SITE`); point_contacts: of those, the point feet.
        root_body: MuJoCo's root body (the free joint's, or the fixed base).
        feet, hands, studied_joints, push_body, fall_rule: the model's data (:func:`model_data`).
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
    contact_sites: tuple[str, ...] = ()  # the sites that may be supports
    point_contacts: tuple[str, ...] = ()  # of those, the point feet (3D contacts, not 6D)
    line_soles: dict[str, tuple[int, int]] = field(default_factory=dict)  # wbmc.line_soles
    root_body: str = ""  # MuJoCo's root body (the free one, or the fixed base)
    feet: tuple[str, ...] = ()  # the model's feet (its default supports)
    hands: tuple[str, ...] = ()  # the sites that carry an end effector by default
    studied_joints: tuple[str, ...] = ()  # the joints a run's figure studies, preferred first
    push_body: str = ""  # where the robot is pushed
    fall_rule: FallRule = field(default_factory=FallRule)
    torque_per_ctrl: np.ndarray = field(default_factory=lambda: np.ones(0))
    motors: tuple[Motor, ...] = ()
    contact_points: dict[str, ContactPoint] = field(default_factory=dict)
    agreement: Agreement = field(default_factory=Agreement)
    load_notes: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The MuJoCo model's name (``coman``, ``one_link`` ...)."""
        return str(self.mj.names[: self.mj.names.index(b"\0")].decode()) if self.mj.names else ""

    @property
    def sites(self) -> tuple[str, ...]:
        """Every site of the MuJoCo model, by name."""
        return tuple(self.mj.site(i).name for i in range(self.mj.nsite))

    def contact_rows(self, site: str, shared: bool = True) -> int:
        """Rows of a contact's constraint: 3 for a point foot (its velocity), 6 for a sole, 5
        for a line sole (:mod:`wbmc.line_soles`)."""
        return len(self.contact_row_index(site, shared))

    def contact_row_index(self, site: str, shared: bool = True) -> tuple[int, ...]:
        """Which rows of the contact's 6D LOCAL twist (linear, then angular) it constrains;
        ``shared``: other supports share the load (a line sole alone keeps all 6 rows: its
        free roll would let the robot tip about it)."""
        if site in self.point_contacts:
            return (0, 1, 2)
        free = self.line_soles.get(site) if shared else None
        return tuple(range(6)) if free is None else tuple(k for k in range(6) if k != free[0])

    @property
    def hand_sites(self) -> tuple[str, ...]:
        """The sites that carry an end effector by default (``wbmc:hands``)."""
        return self.hands

    @property
    def studied_joint(self) -> str:
        """The joint a run's figure studies (``wbmc:studied_joints``' first)."""
        return self.studied_joints[0]

    @property
    def soles(self) -> tuple[str, ...]:
        """The supports that are soles (6D contacts of a floating base; not point feet)."""
        if not self.floating:
            return ()
        return tuple(s for s in self.contact_sites if s not in self.point_contacts)

    def site_label(self, site: str) -> str:
        """What a page calls a site: ``wbmc:label:<site>`` (COMAN: "left hand"), else its name."""
        return custom_text(self.mj, f"{KEY_PREFIX}label:{site}") or site

    def studied_joint_among(self, joints: Sequence[str]) -> str:
        """The first of ``studied_joints`` among ``joints`` (e.g. those under the WBMC), else
        the first of ``joints``."""
        return next((j for j in self.studied_joints if j in joints), joints[0])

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
        """MuJoCo ctrl (nu) from joint torques [N m] in ``joint_names`` order: ``tau / gear``."""
        ctrl = np.zeros(self.mj.nu)
        ctrl[self.mj_act_idx] = tau / self.torque_per_ctrl if self.torque_per_ctrl.size else tau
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


def load_robot(
    xml_path: Path | str = COMAN_XML,
    effort_limit: float | np.ndarray | None = None,
    contact_sites: tuple[str, ...] | None = None,
    servos_as_motors: bool = False,
) -> Robot:
    """Load any MJCF robot into both engines and build the name maps between them.

    ``servos_as_motors``: joints driven by position or velocity actuators are driven as
    torque motors within their ``forcerange`` (else refused, naming the joint).

    A free joint makes a floating base (supports: ``contact_sites``, sites, geoms or bodies,
    the model's ``wbmc:feet`` by default); else a fixed base held by :data:`BASE_SITE`. Each
    joint has one motor (``tau = gear * ctrl``), limited to ``ctrlrange * gear`` (or
    ``forcerange * gear``) capped by ``effort_limit`` [N m] (None: no cap). pinocchio's
    inertias are MuJoCo's compiled ones, checked to agree (:mod:`wbmc.check`).

    Raises:
        ModelError: (a ValueError) the engines disagree (naming the body and the quantity), or
            a joint is not driven by exactly one motor (naming it).
        ValueError: naming what the model lacks (an actuated joint, a contact, a ``<custom>``).
    """
    xml_path = Path(xml_path)
    where = str(xml_path)
    mj = load_mujoco(xml_path)
    facts = model_data(mj, where)
    built = build_pinocchio(mj, where)  # MuJoCo's compiled model, joint for joint
    pm, floating, base_q = built.model, built.floating, built.base_q
    root_body = mj.body(built.root_body).name if built.root_body > 0 else "world"
    if floating:
        contacts = facts.feet if contact_sites is None else tuple(contact_sites)
    else:
        if mj.nu == 0:
            raise ValueError(f"{where}: the model has no actuators (motors) to control")
        contacts = (BASE_SITE,)
        pm.addFrame(pin.Frame(BASE_SITE, 1, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    joint_names = tuple(pm.names[2:])
    if not joint_names:
        raise ValueError(f"{where}: the model has no actuated joints")
    unstudied = [j for j in facts.studied_joints if j not in joint_names]
    if unstudied:
        raise ValueError(
            f"{where}: <custom> {KEY_PREFIX}studied_joints: {unstudied} are not actuated "
            f"joints; the actuated joints are {list(joint_names)}"
        )
    qpos_idx, dof_idx = [], []
    for k, name in enumerate(joint_names):
        jid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ValueError(f"{where}: joint {name!r} is in pinocchio's model but not MuJoCo's")
        if pm.joints[k + 2].nq != 1 or pm.joints[k + 2].nv != 1:
            raise ModelError(f"{where}: joint {name!r}: wbmc supports hinge and slide joints")
        qpos_idx.append(mj.jnt_qposadr[jid])
        dof_idx.append(mj.jnt_dofadr[jid])
    motors = motor_table(mj, joint_names, where, servos_as_motors)
    tau_limit, notes = torque_limits(motors, effort_limit)
    servos = [m.joint for m in motors if m.servo]
    if servos:
        notes.append(
            f"{len(servos)} joints driven by servos (position or velocity actuators) are "
            f"driven as torque motors within their forcerange: {servos}"
        )
    per_ctrl = np.array([m.torque_per_ctrl for m in motors])
    act = np.array([m.actuator for m in motors], dtype=int)
    mj.actuator_ctrllimited[act] = 1  # MuJoCo clamps ctrl at the same torque limit
    mj.actuator_ctrlrange[act, 0] = -tau_limit / np.abs(per_ctrl)
    mj.actuator_ctrlrange[act, 1] = tau_limit / np.abs(per_ctrl)
    points: dict[str, ContactPoint] = {}
    sites = {f.name for f in pm.frames if f.type == pin.FrameType.OP_FRAME}
    for name in contacts if floating else ():
        points[name] = contact_point(mj, name, foot_geom_name(mj, name))
        if name not in sites:
            add_contact_frame(pm, mj, points[name])
    point = tuple(s for s in contacts if floating and points[s].point)
    robot = Robot(
        mj=mj,
        pin=pm,
        joint_names=joint_names,
        mj_qpos_idx=np.array(qpos_idx),
        mj_dof_idx=np.array(dof_idx),
        mj_act_idx=act,
        q_lower=mj.jnt_range[[mj.joint(n).id for n in joint_names], 0].copy(),
        q_upper=mj.jnt_range[[mj.joint(n).id for n in joint_names], 1].copy(),
        tau_limit=tau_limit,
        xml_path=xml_path,
        floating=floating,
        base_q=base_q,
        contact_sites=contacts,
        point_contacts=point,
        root_body=root_body,
        feet=facts.feet,
        hands=facts.hands,
        studied_joints=facts.studied_joints,
        push_body=facts.push_body,
        fall_rule=facts.fall_rule,
        torque_per_ctrl=per_ctrl,
        motors=tuple(motors),
        contact_points=points,
        load_notes=tuple(notes),
    )
    robot.agreement = verify(robot, where)
    if floating and robot.soles:
        start = mj.key_qpos[0] if mj.nkey else mj.qpos0
        robot.line_soles = free_rows(robot, robot.q_from_mj(start))
        if robot.line_soles:
            free = ", ".join(f"{s} (about its {AXES[k]})" for s, (k, _) in robot.line_soles.items())
            robot.load_notes = (
                *robot.load_notes,
                f"soles carried by legs of fewer than 6 joints, held as line feet: {free}",
            )
    return robot


def is_point_foot(mj: mujoco.MjModel, site: str) -> bool:
    """A contact site whose foot geom is a sphere: a point foot (a 3D contact)."""
    gid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, foot_geom_name(mj, site))
    return gid >= 0 and int(mj.geom_type[gid]) == int(mujoco.mjtGeom.mjGEOM_SPHERE)


@lru_cache(maxsize=1)
def _default_model() -> tuple[ModelData, tuple[str, ...]]:
    mj = mujoco.MjModel.from_xml_path(str(COMAN_XML))
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    joints = tuple(mj.joint(i).name for i in range(mj.njnt) if int(mj.jnt_type[i]) == hinge)
    return model_data(mj, str(COMAN_XML)), joints


def default_model_data() -> ModelData:
    """The default model's (:data:`COMAN_XML`'s) data, read once."""
    return _default_model()[0]


def __getattr__(name: str) -> tuple[str, ...]:
    """Deprecated names, read from the default model (COMAN): ``SOLE_SITES`` (its feet),
    ``HAND_SITES`` (its hands), ``JOINT_NAMES`` (its hinge joints, in model order)."""
    if name == "SOLE_SITES":
        return _default_model()[0].feet
    if name == "HAND_SITES":
        return _default_model()[0].hands
    if name == "JOINT_NAMES":
        return _default_model()[1]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
