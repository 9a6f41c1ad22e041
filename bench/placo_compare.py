"""Time the WBMC tick next to the tick of placo's ``DynamicsSolver``, each against one ``mj_step``.

The comparison with placo, on COMAN in bench/controller.py's state (double support at `stand`
after 300 steps, joints moving, every attractor on, both hand targets 0.1 m off): our tick
(:class:`wbmc.controller.WbmcController`'s one call; the Python reference beside it) against
one tick of Rhoban's PlaCo whole-body dynamics QP, ``robot.update_kinematics()`` then
``solver.solve(True)`` (joint accelerations, torques and both feet's contact wrenches from
one QP, then integrated): two planar sole contacts on hard sole frame tasks, soft CoM, trunk
orientation, hand position and posture tasks, joint and torque limits. Goal: our tick <= 1/3
of placo's.

placo 0.10.2 needs ``pin==3.8.0`` (ours is 4.1.0), so it runs in its own venv,
``bench/.placo-venv`` (created with placo, our mujoco version and numpy when missing: a few
minutes), as a subprocess of this script (``--placo-worker``). placo loads URDF only: the
worker builds the MJCF into pinocchio 3.8 and writes it as a URDF to a temporary directory (the
Waist link as placo's floating base, one link per joint with that joint's inertia, the sites
as fixed child links; the armature as placo's rotor inertia), then checks it against the MJCF
model and against MuJoCo at a random configuration (mass matrix, gravity, nonlinear effects,
site placements) and in the shared state; it fails above 1e-6.

Each process times ``mj_step`` of the MJCF from the same MuJoCo state, interleaved with its
tick in blocks of 100 calls (the machine is shared and has slow spells), and each tick is a
ratio to its own process's ``mj_step``: ``tick_over_placo`` = (tick / mj_step) / (placo tick /
its mj_step), the median of ``--rounds`` rounds (ours, then placo's). placo is timed after 500
ticks of its own loop (hands on target); ``placo_settling_tick_us`` is the median of those 500.
Prints the rounds and a table of medians; ``--json`` prints one JSON object as the last line.

    python bench/placo_compare.py [--repeat 2000] [--rounds 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree as ET

import mujoco
import numpy as np
from timing import interleaved_us, mj_stepper  # bench/timing.py (both processes)

if TYPE_CHECKING:
    import pinocchio as pin
    import placo

ROOT = Path(__file__).resolve().parent.parent
COMAN_XML = ROOT / "assets" / "coman" / "coman.xml"
PLACO_VENV = ROOT / "bench" / ".placo-venv"
PLACO_PYTHON = PLACO_VENV / "bin" / "python"
PLACO_VERSION = "0.10.2"
PLACO_PIN = "3.8"  # the pinocchio placo's wheel requires
GOAL = 1.0 / 3.0  # our tick over placo's, each over its own mj_step
URDF_EFFORT = 50.0  # [N m] the project's effort limit (wbmc.model.DEFAULT_EFFORT_LIMIT)
URDF_VELOCITY = 10.0  # [rad/s] (placo's velocity limits stay off: our tick has none)
EXPORT_TOL = 1e-6
PLACO_SETTLE = 500  # placo ticks before timing (the QP's own closed loop settles)
CHECK_PREFIXES = ("export_", "placo_state_")  # the worker's model checks (max differences)
PIN_MJCF_WARNING = "Warning - Only texture with files"  # pinocchio's MJCF parser, harmless


def mj_data_from(model: mujoco.MjModel, state: dict[str, Any]) -> mujoco.MjData:
    """MuJoCo data in the shared state (positions, velocities, controls, solver warm start)."""
    data = mujoco.MjData(model)
    for key in ("qpos", "qvel", "ctrl", "qacc_warmstart"):
        getattr(data, key)[:] = state[key]
    mujoco.mj_forward(model, data)
    return data


# --- our tick (main venv) -------------------------------------------------------------------
def our_tick() -> tuple[Callable[[int], dict[str, float]], dict[str, Any]]:
    """bench/controller.py's state; a function timing our tick, the Python reference and
    ``mj_step`` there, and that state (MuJoCo's, and the hand targets) for the placo worker."""
    from controller import moving_stand  # bench/controller.py (main venv only)

    from wbmc.attractors import EndEffector
    from wbmc.controller import WbmcController

    robot, atts, sim = moving_stand()
    targets = {ee.site: [float(x) for x in ee.target] for ee in atts if isinstance(ee, EndEffector)}
    d = sim.data
    assert len(sim.read_state().contacts) == 2
    q, v = robot.q_from_mj(d.qpos), robot.v_from_mj(d.qpos, d.qvel)
    contacts, touching = sim.contacts.touching(d), sim.contacts.touching(d)
    python_tick = WbmcController(robot, atts, tick="python")

    def measure(repeat: int) -> dict[str, float]:
        """The tick interleaved with ``mj_step``, then the Python tick with another."""
        step = mj_stepper(robot.mj, d)
        fig = interleaved_us(
            {
                "mj_step_us": step,
                "tick_us": lambda: sim.controller(q, v, contacts, sim.time, touching=touching),
            },
            repeat,
        )
        python = interleaved_us(
            {
                "python_mj_step_us": step,
                "python_tick_us": lambda: python_tick(q, v, contacts, sim.time, touching=touching),
            },
            repeat,
        )
        return fig | python

    state = {k: getattr(d, k).tolist() for k in ("qpos", "qvel", "ctrl", "qacc_warmstart")}
    state["hand_targets"] = targets
    state["tick_name"] = sim.controller.tick_name
    return measure, state


# --- placo's venv -----------------------------------------------------------------------------
def placo_env() -> dict[str, str]:
    """The environment without our venv's paths (the worker must import pin 3.8, not 4.1)."""
    drop = ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")
    return {k: v for k, v in os.environ.items() if k not in drop}


def ensure_placo_venv() -> None:
    """Create ``bench/.placo-venv`` with placo, our mujoco version and numpy, unless there."""
    probe = (
        "import importlib.metadata as m, mujoco; "
        f"assert m.version('placo') == {PLACO_VERSION!r}, m.version('placo'); "
        f"assert mujoco.__version__ == {mujoco.__version__!r}, mujoco.__version__"
    )
    if PLACO_PYTHON.exists():
        run = subprocess.run([str(PLACO_PYTHON), "-c", probe], env=placo_env(), capture_output=True)
        if run.returncode == 0:
            return
    print(f"setting up {PLACO_VENV} (placo=={PLACO_VERSION}) ...", flush=True)
    subprocess.run([sys.executable, "-m", "venv", str(PLACO_VENV)], check=True)
    pkgs = [f"placo=={PLACO_VERSION}", f"mujoco=={mujoco.__version__}", "numpy"]
    pip = [str(PLACO_PYTHON), "-m", "pip", "install", "--quiet", *pkgs]
    subprocess.run(pip, env=placo_env(), check=True)
    subprocess.run([str(PLACO_PYTHON), "-c", probe], env=placo_env(), check=True)


def run_placo_worker(state: dict[str, Any], repeat: int) -> tuple[dict[str, float], list[str]]:
    """Run the worker in placo's venv on ``state``: its figures and its printed lines."""
    with tempfile.TemporaryDirectory(prefix="wbmc-placo-") as tmp:
        path = Path(tmp) / "state.json"
        path.write_text(json.dumps(state))
        cmd = [str(PLACO_PYTHON), str(Path(__file__).resolve()), "--placo-worker", str(path)]
        cmd += ["--repeat", str(repeat)]
        run = subprocess.run(cmd, env=placo_env(), capture_output=True, text=True, cwd=ROOT)
    lines = [ln for ln in run.stdout.splitlines() if ln.strip()]
    if run.returncode != 0 or not lines:
        sys.stderr.write(run.stdout + run.stderr)
        raise SystemExit(f"placo worker failed (exit {run.returncode})")
    return json.loads(lines[-1]), lines[:-1]


# --- URDF export (placo venv: pinocchio 3.8) ----------------------------------------------------
def _fmt(values: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(values).ravel())


def _origin(parent: ET.Element, placement: pin.SE3) -> None:
    import pinocchio as pin

    rpy = pin.rpy.matrixToRpy(placement.rotation)
    ET.SubElement(parent, "origin", xyz=_fmt(placement.translation), rpy=_fmt(rpy))


def export_urdf(model: pin.Model) -> str:
    """A URDF of ``model`` (built from the MJCF, free-flyer root): the root joint's link as the
    URDF root (placo adds its own floating base), one link per revolute joint carrying that
    joint's inertia (pinocchio's MJCF parser has merged fixed bodies into it), in the joint's
    frame, and each site (``OP_FRAME``) as a massless link on a fixed joint."""
    import pinocchio as pin

    if model.joints[1].shortname() != "JointModelFreeFlyer":
        raise ValueError(f"root joint must be free, got {model.joints[1].shortname()}")
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    link: dict[int, str] = {}  # joint id -> the body right after it
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint not in link:
            link[f.parentJoint] = f.name

    robot = ET.Element("robot", name="coman")
    for j in range(1, model.njoints):
        el = ET.SubElement(robot, "link", name=link[j])
        inertia = model.inertias[j]
        inertial = ET.SubElement(el, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt(inertia.lever), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(float(inertia.mass)))
        i = inertia.inertia
        ET.SubElement(
            inertial,
            "inertia",
            **{
                name: repr(float(i[r, c]))
                for name, (r, c) in {
                    "ixx": (0, 0),
                    "ixy": (0, 1),
                    "ixz": (0, 2),
                    "iyy": (1, 1),
                    "iyz": (1, 2),
                    "izz": (2, 2),
                }.items()
            },  # fmt: skip
        )
    for j in range(2, model.njoints):
        jm = model.joints[j]
        if jm.nq != 1 or jm.nv != 1 or not jm.shortname().startswith("JointModelR"):
            raise ValueError(f"{model.names[j]}: only revolute joints, got {jm.shortname()}")
        axis = np.asarray(data.joints[j].S).ravel()[3:6]  # the motion subspace, angular part
        el = ET.SubElement(robot, "joint", name=model.names[j], type="revolute")
        _origin(el, model.jointPlacements[j])
        ET.SubElement(el, "parent", link=link[model.parents[j]])
        ET.SubElement(el, "child", link=link[j])
        ET.SubElement(el, "axis", xyz=_fmt(axis))
        ET.SubElement(
            el,
            "limit",
            lower=repr(float(model.lowerPositionLimit[jm.idx_q])),
            upper=repr(float(model.upperPositionLimit[jm.idx_q])),
            effort=repr(URDF_EFFORT),
            velocity=repr(URDF_VELOCITY),
        )
    for f in model.frames:
        if f.type == pin.FrameType.OP_FRAME:
            ET.SubElement(robot, "link", name=f.name)
            el = ET.SubElement(robot, "joint", name=f"{f.name}_fixed", type="fixed")
            _origin(el, f.placement)  # relative to the parent joint (pinocchio 3)
            ET.SubElement(el, "parent", link=link[f.parentJoint])
            ET.SubElement(el, "child", link=f.name)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def check_export(
    mjcf: pin.Model, urdf_path: Path, mj: mujoco.MjModel, rng: np.random.Generator
) -> dict[str, float]:
    """Max differences between the URDF model (free flyer, the MJCF's armature added) and the
    MJCF model, and MuJoCo, at a random configuration: mass matrix, gravity, nonlinear effects
    at a random velocity, and every site's placement. Raises above ``EXPORT_TOL``."""
    import pinocchio as pin

    mjcf = pin.Model(mjcf)
    mjcf.jointPlacements[1] = pin.SE3.Identity()  # pin 3.8 puts the body's pos there; 4.x not
    urdf = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
    names = list(mjcf.names[2:])
    if sorted(urdf.names[2:]) != sorted(names):
        raise RuntimeError(f"joints differ: {list(urdf.names[2:])} vs {names}")
    # v index of each MJCF joint in the URDF model (urdfdom may order siblings differently)
    perm = np.r_[0:6, [urdf.joints[urdf.getJointId(n)].idx_v for n in names]]
    qperm = np.r_[0:7, [urdf.joints[urdf.getJointId(n)].idx_q for n in names]]
    urdf.armature[perm] = mjcf.armature  # URDF has no armature; placo gets it as rotor inertia

    q = pin.neutral(mjcf)
    q[0:3] = rng.uniform(-1.0, 1.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    lo, hi = mjcf.lowerPositionLimit[7:], mjcf.upperPositionLimit[7:]
    q[7:] = rng.uniform(lo, hi)
    v = rng.normal(size=mjcf.nv)
    qu, vu = np.empty_like(q), np.empty_like(v)
    qu[qperm], vu[perm] = q, v

    dm, du = mjcf.createData(), urdf.createData()
    m_a = pin.crba(mjcf, dm, q)
    m_b = pin.crba(urdf, du, qu)
    m_a, m_b = np.triu(m_a) + np.triu(m_a, 1).T, np.triu(m_b) + np.triu(m_b, 1).T
    out = {
        "mass": abs(sum(i.mass for i in mjcf.inertias) - sum(i.mass for i in urdf.inertias)),
        "M": float(np.abs(m_a - m_b[np.ix_(perm, perm)]).max()),
        "g": float(
            np.abs(
                pin.computeGeneralizedGravity(mjcf, dm, q)
                - pin.computeGeneralizedGravity(urdf, du, qu)[perm]
            ).max()
        ),
        "nle": float(
            np.abs(
                pin.nonLinearEffects(mjcf, dm, q, v) - pin.nonLinearEffects(urdf, du, qu, vu)[perm]
            ).max()
        ),
    }
    pin.framesForwardKinematics(mjcf, dm, q)
    pin.framesForwardKinematics(urdf, du, qu)
    sites = [f.name for f in mjcf.frames if f.type == pin.FrameType.OP_FRAME]
    out["sites"] = max(
        float(
            np.abs(
                dm.oMf[mjcf.getFrameId(s)].homogeneous - du.oMf[urdf.getFrameId(s)].homogeneous
            ).max()
        )
        for s in sites
    )

    # against the plant: MuJoCo at the same configuration (v_mj = T v_pin, M_pin = T^T M_mj T)
    d = mujoco.MjData(mj)
    d.qpos[0:3], d.qpos[3], d.qpos[4:7] = q[0:3], q[6], q[3:6]
    adr = [mj.jnt_qposadr[mj.joint(n).id] for n in names]
    dof = [mj.jnt_dofadr[mj.joint(n).id] for n in names]
    d.qpos[adr] = q[7:]
    mujoco.mj_forward(mj, d)
    t = np.zeros((mj.nv, mjcf.nv))
    t[0:3, 0:3] = dm.oMi[1].rotation
    t[3:6, 3:6] = np.eye(3)
    t[dof, np.arange(6, mjcf.nv)] = 1.0
    m_mj = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, m_mj)
    out["M_mujoco"] = float(np.abs(t.T @ m_mj @ t - m_b[np.ix_(perm, perm)]).max())
    out["g_mujoco"] = float(
        np.abs(t.T @ d.qfrc_bias - pin.computeGeneralizedGravity(urdf, du, qu)[perm]).max()
    )
    pin.framesForwardKinematics(urdf, du, qu)
    out["sites_mujoco"] = max(
        max(
            float(np.abs(d.site(s).xpos - du.oMf[urdf.getFrameId(s)].translation).max()),
            float(np.abs(d.site(s).xmat.reshape(3, 3) - du.oMf[urdf.getFrameId(s)].rotation).max()),
        )
        for s in sites
    )
    print(
        "URDF export check (max |difference|, random q): "
        + ", ".join(f"{k} {v:.1e}" for k, v in out.items())
    )
    bad = {k: v for k, v in out.items() if not v <= EXPORT_TOL}
    if bad:
        raise RuntimeError(
            f"URDF export differs from the MJCF model by more than {EXPORT_TOL}: {bad}"
        )
    return out


# --- placo's tick (placo venv) -----------------------------------------------------------------
def placo_vs_mujoco(
    robot: placo.RobotWrapper, mj: mujoco.MjModel, data: mujoco.MjData, joints: list[str]
) -> dict[str, float]:
    """placo's model in the shared state against MuJoCo's: site placements, mass matrix (the
    armature as rotor inertia) and nonlinear effects (the velocities carried over). With
    ``v_mj = T v`` (T: the base rotation on the linear part), ``M = T^T M_mj T`` and
    ``h = T^T (h_mj + M_mj dT/dt v)``. Raises above ``EXPORT_TOL``."""
    rot = data.xmat[mj.body("Waist").id].reshape(3, 3)
    t = np.zeros((mj.nv, mj.nv))
    t[0:3, 0:3], t[3:6, 3:6] = rot, np.eye(3)
    for name in joints:
        t[mj.jnt_dofadr[mj.joint(name).id], robot.get_joint_v_offset(name)] = 1.0
    m_mj = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, data, m_mj)
    qd = np.asarray(robot.state.qd)
    t_dot_v = np.zeros(mj.nv)
    t_dot_v[0:3] = rot @ np.cross(qd[3:6], qd[0:3])
    out = {
        "sites": max(
            float(np.abs(robot.get_T_world_frame(s) - _pose(data, s)).max())
            for s in ("l_sole", "r_sole", "l_wrist", "r_wrist", "torso")
        ),
        "M": float(np.abs(robot.mass_matrix() - t.T @ m_mj @ t).max()),
        "h": float(
            np.abs(robot.non_linear_effects() - t.T @ (data.qfrc_bias + m_mj @ t_dot_v)).max()
        ),
    }
    print(
        "placo in the shared state vs MuJoCo (max |difference|): "
        + ", ".join(f"{k} {v:.1e}" for k, v in out.items())
    )
    bad = {k: v for k, v in out.items() if not v <= EXPORT_TOL}
    if bad:
        raise RuntimeError(f"placo's model differs from MuJoCo's by more than {EXPORT_TOL}: {bad}")
    return out


def _pose(data: mujoco.MjData, site: str) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = data.site(site).xmat.reshape(3, 3)
    pose[:3, 3] = data.site(site).xpos
    return pose


def placo_worker(state_path: Path, repeat: int) -> None:
    import pinocchio as pin
    import placo

    if not pin.__version__.startswith(PLACO_PIN):
        raise SystemExit(f"the worker needs pinocchio {PLACO_PIN}, got {pin.__version__}")
    state = json.loads(state_path.read_text())
    mj = mujoco.MjModel.from_xml_path(str(COMAN_XML))
    mj_data = mj_data_from(mj, state)
    mjcf = pin.buildModelFromMJCF(str(COMAN_XML))
    joints = list(mjcf.names[2:])

    with tempfile.TemporaryDirectory(prefix="wbmc-urdf-") as tmp:
        urdf_path = Path(tmp) / "robot.urdf"
        urdf_path.write_text(export_urdf(mjcf))
        check = check_export(mjcf, urdf_path, mj, np.random.default_rng(11))
        robot = placo.RobotWrapper(str(urdf_path), placo.Flags.ignore_collisions)
    for name in joints:  # the MJCF's armature (placo adds gear ratio^2 x rotor inertia to M)
        robot.set_rotor_inertia(
            name, float(mjcf.armature[mjcf.joints[mjcf.getJointId(name)].idx_v])
        )
        robot.set_gear_ratio(name, 1.0)

    # the shared state: base pose and velocity (linear in the base frame), joints by name
    qpos, qvel = mj_data.qpos, mj_data.qvel
    q = np.array(robot.state.q)
    q[0:3], q[3:6], q[6] = qpos[0:3], qpos[4:7], qpos[3]
    qd = np.zeros(len(robot.state.qd))
    qd[0:3] = mj_data.xmat[mj.body("Waist").id].reshape(3, 3).T @ qvel[0:3]
    qd[3:6] = qvel[3:6]
    robot.state.q, robot.state.qd = q, qd
    for name in joints:
        jid = mj.joint(name).id
        robot.set_joint(name, float(qpos[mj.jnt_qposadr[jid]]))
        robot.set_joint_velocity(name, float(qvel[mj.jnt_dofadr[jid]]))
    robot.update_kinematics()
    at_state = placo_vs_mujoco(robot, mj, mj_data, joints)

    solver = placo.DynamicsSolver(robot)
    solver.dt = float(mj.opt.timestep)
    feet = []
    for sole in ("l_sole", "r_sole"):  # flat feet on the floor where they stand
        task = solver.add_frame_task(sole, robot.get_T_world_frame(sole))
        task.configure(sole, "hard", 1.0, 1.0)
        contact = solver.add_planar_contact(task)
        contact.length, contact.width = 0.2, 0.1  # the sole box (assets/coman/coman.xml)
        contact.mu = 1.0  # the MJCF's friction
        feet.append(task)
    com = solver.add_com_task(robot.com_world())
    com.configure("com", "soft", 1.0)
    trunk = solver.add_orientation_task("torso", robot.get_T_world_frame("torso")[:3, :3])
    trunk.configure("trunk", "soft", 1.0)
    hands = {}
    for site, target in state["hand_targets"].items():
        hands[site] = solver.add_position_task(site, np.array(target))
        hands[site].configure(site, "soft", 1.0)
    posture = solver.add_joints_task()
    stand = mj.key("stand").qpos
    posture.set_joints({n: float(stand[mj.jnt_qposadr[mj.joint(n).id]]) for n in joints})
    posture.configure("posture", "soft", 1e-3)
    solver.enable_joint_limits(True)
    solver.enable_torque_limits(True)  # the URDF's 50 N m, as our tick's clipping
    solver.enable_velocity_limits(False)

    failures = [0]

    def tick() -> None:
        robot.update_kinematics()
        if not solver.solve(True).success:
            failures[0] += 1

    settling = np.empty(PLACO_SETTLE)  # from the shared state, hands 0.1 m off their targets
    for i in range(PLACO_SETTLE):
        t0 = time.perf_counter_ns()
        tick()
        settling[i] = time.perf_counter_ns() - t0
    settle_failures, failures[0] = failures[0], 0
    fig = interleaved_us(
        {"placo_mj_step_us": mj_stepper(mj, mj_data), "placo_tick_us": tick}, repeat
    )
    fig |= interleaved_us({"placo_update_kinematics_us": robot.update_kinematics}, repeat)
    fig["placo_settling_tick_us"] = float(np.median(settling) / 1e3)
    robot.update_kinematics()
    hand_err = max(float(np.linalg.norm(t.error)) for t in hands.values())
    problem = solver.problem
    print(
        f"placo: QP of {problem.n_variables} variables, {problem.n_equalities} equalities, "
        f"{problem.n_inequalities} inequalities ({problem.slack_variables} slacks); "
        f"{solver.count_contacts()} contacts, {solver.tasks_count()} tasks, "
        f"failed solves {settle_failures}/{PLACO_SETTLE} settling, {failures[0]}/{repeat + 50} "
        f"timed; after {(PLACO_SETTLE + repeat + 50) * solver.dt:.2f} s: CoM error "
        f"{np.linalg.norm(com.error) * 1e3:.1f} mm, hand error {hand_err * 1e3:.0f} mm, sole "
        f"drift {max(np.linalg.norm(f.position().error) for f in feet) * 1e3:.2f} mm"
    )
    fig["placo_failed_solves"] = float(failures[0])
    fig.update({f"export_{k}": v for k, v in check.items()})
    fig.update({f"placo_state_{k}": v for k, v in at_state.items()})
    print(json.dumps(fig))


# --- main -------------------------------------------------------------------------------------
def print_figures(title: str, fig: dict[str, float]) -> None:
    """Times [us], then ratios (``_over_``), then counts."""
    print(title)
    width = max(len(k) for k in fig)
    for k, v in fig.items():
        unit = " us" if k.endswith("_us") else ""
        print(f"  {k:<{width}}  {v:9.3f}{unit}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=3, help="ours then placo's, this often")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--placo-worker", type=Path, metavar="STATE", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.placo_worker is not None:
        placo_worker(args.placo_worker, args.repeat)
        return

    ensure_placo_venv()
    measure, state = our_tick()
    rounds: list[dict[str, float]] = []
    for r in range(args.rounds):
        fig = measure(args.repeat)
        placo_fig, notes = run_placo_worker(state, args.repeat)
        if r == 0:
            print("\n".join(ln for ln in notes if not ln.startswith(PIN_MJCF_WARNING)))
        fig.update(placo_fig)
        fig["tick_over_mj_step"] = fig["tick_us"] / fig["mj_step_us"]
        fig["python_tick_over_mj_step"] = fig["python_tick_us"] / fig["python_mj_step_us"]
        fig["placo_tick_over_mj_step"] = fig["placo_tick_us"] / fig["placo_mj_step_us"]
        fig["placo_settling_tick_over_mj_step"] = (
            fig["placo_settling_tick_us"] / fig["placo_mj_step_us"]
        )
        fig["tick_over_placo"] = fig["tick_over_mj_step"] / fig["placo_tick_over_mj_step"]
        fig["python_tick_over_placo"] = (
            fig["python_tick_over_mj_step"] / fig["placo_tick_over_mj_step"]
        )
        fig["raw_tick_over_placo"] = fig["tick_us"] / fig["placo_tick_us"]
        print(
            f"round {r + 1}: mj_step {fig['mj_step_us']:.1f} / {fig['placo_mj_step_us']:.1f} us, "
            f"tick {fig['tick_over_mj_step']:.2f} x, placo {fig['placo_tick_over_mj_step']:.2f} x"
            f" its mj_step: tick_over_placo {fig['tick_over_placo']:.3f}"
        )
        rounds.append(fig)

    keys = [k for k in rounds[0] if not k.startswith(CHECK_PREFIXES)]
    fig = {k: float(np.median([f[k] for f in rounds])) for k in keys}
    met = "met" if fig["tick_over_placo"] <= GOAL else "NOT met"
    title = (
        f"COMAN, double support, {args.repeat} repeats (median), median of {args.rounds} "
        f"rounds; tick: {state['tick_name']}; placo {PLACO_VERSION} DynamicsSolver; "
        f"goal tick <= 1/3 placo's: {met}"
    )
    print_figures(title, fig)
    if args.json:
        out: dict[str, Any] = {k: round(v, 4) for k, v in fig.items()}
        out["tick_over_placo_rounds"] = [round(f["tick_over_placo"], 4) for f in rounds]
        out.update({k: v for k, v in rounds[0].items() if k.startswith(CHECK_PREFIXES)})
        print(json.dumps(out))


if __name__ == "__main__":
    main()
