"""Bring a robot in from its model alone: :func:`init_scene` finds its supports
(:mod:`wbmc.bringup.supports`: the floor-touching collision geoms by body), its start posture
(:mod:`wbmc.bringup.posture`: the keyframe or ``qpos0``, out of JLim's zone, set down, the CoM
moved over the support polygon's centre), its hands and the body a push acts on, scales every
attractor's parameters to it (:mod:`wbmc.bringup.scaling`) and writes the scene file that runs
it under the WBMC: every attractor class that says it belongs there (``in_init_scene``: Eq.
17's set, MinEff, MomJ, LMomCOM, AMomCOM, JLim; FootLanding, on soles and point feet; the
per-site one, the end effector, off, on each hand), each with the parameters its own rule gives
(:meth:`~wbmc.attractors.Attractor.scaled`). ``wbmc init MODEL.xml`` (app/init_robot.py) then
checks and reports it. This package imports neither viser nor rerun.

Hands: the sites at the end of each arm chain: sites of the robot's bodies that are not on a
chain from the root to a support, at least :data:`HAND_MIN_JOINTS` joints from the root,
and not an ancestor of another such site's body (the deepest site of each arm).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from wbmc.attractors import Attractor, attractor_classes
from wbmc.bringup.posture import Posture, centre_com, start_posture
from wbmc.bringup.scaling import JLIM_MARGIN, RobotSize, scaled_params
from wbmc.bringup.supports import Support, find_supports
from wbmc.model import Robot, load_mujoco, load_robot
from wbmc.scene.writer import toml_float, toml_string, toml_value

HAND_MIN_JOINTS = 3  # a hand site sits at least this many joints from the root (not the trunk)
DURATION_S = 10.0  # [s] the written scene's duration
COMMENT_COLUMN = 24

__all__ = ["InitScene", "Support", "init_scene"]


@dataclass
class InitScene:
    """What :func:`init_scene` found and the scene it wrote.

    Attributes:
        text: the scene file (TOML); its ``model`` is the model's absolute path.
        model_path: the model (absolute).
        supports: the supports found (:class:`~wbmc.bringup.supports.Support`).
        posture: the start posture (:class:`~wbmc.bringup.posture.Posture`).
        hands: the hand sites (may be empty); push_body: the body a push acts on.
        size: what the scaling read (:class:`~wbmc.bringup.scaling.RobotSize`).
        params: the scaled parameters by attractor kind (:func:`~wbmc.bringup.scaling.
            scaled_params`).
        robot: the loaded robot (both engines), with the supports as its contacts.
    """

    text: str
    model_path: Path
    supports: list[Support]
    posture: Posture
    hands: tuple[str, ...]
    push_body: str
    size: RobotSize
    params: dict[str, dict[str, object]]
    robot: Robot = field(repr=False)

    @property
    def contacts(self) -> tuple[str, ...]:
        """The supports' contact names, as the scene lists them."""
        return tuple(s.name for s in self.supports)

    def write(self, path: Path | str) -> Path:
        """Write the scene file; returns its path."""
        path = Path(path)
        path.write_text(self.text, encoding="utf-8")
        return path


def _chain(mj: mujoco.MjModel, body: int) -> list[int]:
    """The bodies from ``body`` up to (not including) the world."""
    out = []
    while body > 0:
        out.append(body)
        body = int(mj.body_parentid[body])
    return out


def _joints_from_root(mj: mujoco.MjModel, body: int, root: int) -> int:
    """Joints (not the free one) between the root body and ``body``, both included."""
    count = 0
    for b in _chain(mj, body):
        count += sum(
            1
            for j in range(int(mj.body_jntadr[b]), int(mj.body_jntadr[b] + mj.body_jntnum[b]))
            if int(mj.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE)
        )
        if b == root:
            break
    return count


def find_hands(mj: mujoco.MjModel, root: int, support_bodies: list[int]) -> tuple[str, ...]:
    """The hand sites (see the module docstring), in model order."""
    legs = {b for s in support_bodies for b in _chain(mj, s)}
    candidates = []
    for s in range(mj.nsite):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_SITE, s)
        body = int(mj.site_bodyid[s])
        if not name or body == 0 or int(mj.body_rootid[body]) != root or body in legs:
            continue
        if _joints_from_root(mj, body, root) >= HAND_MIN_JOINTS:
            candidates.append((name, body))
    bodies = {b for _, b in candidates}
    out, seen = [], set()
    for name, body in candidates:
        deeper = any(other != body and body in _chain(mj, other) for other in bodies)
        if not deeper and body not in seen:
            out.append(name)
            seen.add(body)
    return tuple(out)


def _size(robot: Robot, posture: Posture, supports: list[Support]) -> RobotSize:
    mj = robot.mj
    data = mujoco.MjData(mj)
    data.qpos[:] = posture.qpos
    mujoco.mj_forward(mj, data)
    root = mj.body(robot.root_body).id
    floor_z = float(np.mean([s.point_m[2] for s in supports]))
    legs = set()
    for s in supports:
        for b in _chain(mj, mj.body(s.body).id):
            if b == root:
                break
            for j in range(int(mj.body_jntadr[b]), int(mj.body_jntadr[b] + mj.body_jntnum[b])):
                legs.add(mj.joint(j).name)
    leg_limits = [t for n, t in zip(robot.joint_names, robot.tau_limit, strict=True) if n in legs]
    return RobotSize(
        mass_kg=robot.total_mass,
        com_height_m=float(data.subtree_com[root][2]) - floor_z,
        leg_length_m=float(data.xpos[root][2]) - floor_z,
        leg_torque_nm=float(min(leg_limits) if leg_limits else np.median(robot.tau_limit)),
        com_xy_m=(float(data.subtree_com[root][0]), float(data.subtree_com[root][1])),
    )


def _line(key: str, value: str, comment: str = "") -> str:
    text = f"{key} = {value}"
    if not comment:
        return text
    return text + " " * max(2, COMMENT_COLUMN - len(text)) + f"# {comment}"


def _note(cls: type[Attractor], key: str) -> str:
    """A field's comment in the written scene: the class's note, else its unit."""
    if key in cls.init_notes:
        return cls.init_notes[key]
    unit = next((p.unit for p in cls.params() if p.name == key), "")
    return f"[{unit}]" if unit else ""


def _table(head: str, cls: type[Attractor], values: dict[str, object]) -> list[str]:
    comment = cls.init_comment or cls.label
    lines = ["", _line(head, "", comment).replace(" = ", "", 1) if comment else head]
    for key, value in values.items():
        shown = toml_float(value, key) if isinstance(value, float) else toml_value(value, key)
        lines.append(_line(key, shown, _note(cls, key)))
    return lines


def scene_text_for(
    model_path: Path,
    supports: list[Support],
    posture: Posture,
    hands: tuple[str, ...],
    params: dict[str, dict[str, object]],
    size: RobotSize,
    name: str,
) -> str:
    """The scene file's text (the loader's format, wbmc/scene/loader.py)."""
    contacts = [s.name for s in supports]
    kinds = ", ".join(sorted({s.kind for s in supports}))
    lines = [
        f"# Written by `wbmc init` (wbmc/bringup) from {model_path.name} alone: supports "
        f"({kinds}),",
        "# start posture, hands and every attractor's parameters scaled from COMAN's by the",
        f"# robot's mass {size.mass_kg:.2f} kg, CoM height {size.com_height_m:.3f} m, leg "
        f"length {size.leg_length_m:.3f} m,",
        f"# leg torque {size.leg_torque_nm:.1f} N m (wbmc/bringup/scaling.py). Stepping "
        "(swing_foot) off.",
        _line("name", toml_string(name)),
        _line("description", toml_string(f"{model_path.stem}: brought in by wbmc init")),
        _line("model", toml_string(str(model_path))),
        _line("contacts", toml_value(contacts, "contacts")),
    ]
    if posture.keyframe is not None:
        lines.append(_line("keyframe", toml_string(posture.keyframe)))
    if posture.initial_q:
        lines.append(_line("initial_q", toml_value(posture.initial_q, "initial_q"), "[rad]"))
    if posture.base_height is not None:
        lines.append(_line("base_height", toml_float(posture.base_height), "[m] set down"))
    lines += [
        _line("duration", toml_float(DURATION_S), "[s]"),
        _line("wbmc_start", "0.0", "[s]"),
        _line("wbmc_joints", toml_string("all")),
        _line("gc_method", toml_string("eq3")),
    ]
    soles = any(s.kind == "sole" for s in supports)
    points = all(s.kind == "point" for s in supports)
    written = [c for c in attractor_classes() if c.in_init_scene and c.kind in params]
    for cls in written:
        if cls.per_site or (cls.requires_soles and not soles):
            continue
        if points or not (cls.requires_points or cls.init_points_only):
            lines += _table(f"[attractors.{cls.kind}]", cls, {"weight": 1.0, **params[cls.kind]})
    for cls in written:
        if cls.per_site:
            for hand in hands:
                lines += _table(f"[end_effectors.{hand}]", cls, dict(params[cls.kind]))
    return "\n".join(lines) + "\n"


def init_scene(
    model_path: Path | str, name: str | None = None, servos_as_motors: bool = False
) -> InitScene:
    """The scene that brings the robot of ``model_path`` (an MJCF, e.g. a publisher's
    ``scene.xml``) in under the WBMC, from the model alone (see the module docstring).
    ``servos_as_motors``: the model's position and velocity actuators driven as torque motors
    (the scene says ``servos_as_motors = true``).

    Raises:
        ValueError: naming what is wrong (no such file, a model MuJoCo or the loader refuses,
            a fixed base, no floor, no support).
    """
    model_path = Path(model_path).expanduser().resolve()
    if not model_path.is_file():
        raise ValueError(f"{model_path}: no such model file")
    try:
        mj = load_mujoco(model_path)
    except ValueError as exc:  # MuJoCo's own message: the file's problem
        raise ValueError(f"{model_path}: MuJoCo cannot load it: {exc}") from None
    floating = bool(mj.njnt) and int(mj.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
    if not floating:
        raise ValueError(
            f"{model_path}: the robot has a fixed base (no free joint): nothing to stand on"
        )
    root = int(mj.jnt_bodyid[0])
    hinge = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    joints = tuple(mj.joint(j).name for j in range(mj.njnt) if int(mj.jnt_type[j]) in hinge)
    ids = [mj.joint(j).id for j in joints]
    limited = np.array([bool(mj.jnt_limited[i]) for i in ids])
    lower = np.where(limited, mj.jnt_range[ids, 0], 0.0)
    upper = np.where(limited, mj.jnt_range[ids, 1], 0.0)
    posture = start_posture(mj, joints, lower, upper, np.full(len(joints), JLIM_MARGIN), root, True)
    data = mujoco.MjData(mj)
    data.qpos[:] = posture.qpos
    mujoco.mj_forward(mj, data)
    supports = find_supports(mj, data, root)
    margin = np.full(len(joints), JLIM_MARGIN)
    centre_com(mj, posture, supports, root, joints, lower, upper, margin)
    data.qpos[:] = posture.qpos
    mujoco.mj_forward(mj, data)
    supports = find_supports(mj, data, root)
    robot = load_robot(
        model_path,
        effort_limit=None,
        contact_sites=tuple(s.name for s in supports),
        servos_as_motors=servos_as_motors,
    )
    size = _size(robot, posture, supports)
    params = scaled_params(size)
    root_sites = [mj.site(i).name for i in range(mj.nsite) if int(mj.site_bodyid[i]) == root]
    for cls in attractor_classes():  # a trunk attractor on a site of the root body, or none
        if cls.init_root_site and cls.kind in params:
            if root_sites:
                params[cls.kind] = {"site": root_sites[0], **params[cls.kind]}
            else:
                del params[cls.kind]
    hands = find_hands(mj, root, [mj.body(s.body).id for s in supports])
    name = name or f"{model_path.parent.name}_{model_path.stem}_wbmc"
    text = scene_text_for(model_path, supports, posture, hands, params, size, name)
    if servos_as_motors:  # the scene key, after the model it is about
        text = re.sub(
            r"^(model = .*)$",
            r"\1\nservos_as_motors = true  # servos driven as torque motors",
            text,
            count=1,
            flags=re.M,
        )
    return InitScene(
        text=text,
        model_path=model_path,
        supports=supports,
        posture=posture,
        hands=hands,
        push_body=robot.push_body,
        size=size,
        params=params,
        robot=robot,
    )
