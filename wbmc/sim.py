"""MuJoCo, the plant: one 1 ms step at a time under a :class:`~wbmc.controller.WbmcController`.

:class:`Simulation` owns one ``MjData`` and is meant to be driven by exactly one thread (the
loop in :mod:`wbmc.loop`). It keeps the plant only: the MuJoCo state, which soles touch the
floor, pushes, scheduled events and fall/divergence detection. Each :meth:`Simulation.step`
runs the due events, reads the contacts, calls the controller once with the state in
pinocchio's coordinates, applies its torques and the active pushes, steps MuJoCo, then checks
for a fall or a divergence.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import mujoco
import numpy as np

from wbmc import fast_step
from wbmc.attractors.base import Attractor
from wbmc.compiled import health_check
from wbmc.contacts import contact_estimator
from wbmc.controller import ControlOutput, Hold, HoldGains, WbmcController
from wbmc.gravity import GcMethod
from wbmc.model import Robot
from wbmc.realism import Realism, RealismSettings, controller_robot, plant_model
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.scene import Scene

PUSH_MAX_FORCE_N = 500.0  # a push the simulation meets (17 g on COMAN): scenes and GUI bounds
PUSH_MAX_DURATION_S = 5.0
MAX_DURATION_S = 3600.0  # the longest scene or headless run [s]
_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)  # all that mj_step depends on
# MuJoCo resets the state itself on these (and counts them in data.warning): a divergence
_RESET_WARNINGS = tuple(
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADQVEL,
    )
)


@dataclass
class KnownForce:
    """A constant force at a site (world frame) from ``start`` for ``duration`` that the
    controller knows (:meth:`Simulation.add_known_force`)."""

    site: str
    force_world: np.ndarray
    start: float
    duration: float
    site_id: int = -1

    def active(self, t: float) -> bool:
        return self.start - 1e-9 <= t < self.start + self.duration


@dataclass
class Push:
    """An external force on a body for a duration: ``xfrc_applied`` at the body's CoM.

    Attributes:
        body: MuJoCo body name.
        force_world: [N], world frame.
        start: sim time it starts [s]; duration: how long it acts [s].
    """

    body: str
    force_world: np.ndarray
    start: float
    duration: float
    body_id: int = -1

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


class TimedEvent(Protocol):
    """Something that happens to the simulation at sim time ``t`` [s] (a scene's events)."""

    t: float

    def apply(self, sim: Simulation) -> None: ...


@dataclass
class StepResult:
    state: RobotState
    out: ControlOutput
    pushes: list[tuple[np.ndarray, np.ndarray]]  # (application point, force) [m], [N]


@dataclass
class SimStatus:
    fell: bool = False
    diverged: bool = False
    message: str = ""
    fell_at: float | None = None

    @property
    def ok(self) -> bool:
        return not (self.fell or self.diverged)


class Simulation:
    """A robot in MuJoCo under WBMC (see module docstring).

    Args:
        coman: both engines' models (a :class:`~wbmc.model.Robot`; its ``fall_rule`` says
            when it has fallen).
        attractors: the attractor objects (or pass ``controller``); mutated in place by the
            loop thread between steps (weights, targets, switches), read by the next step.
        keyframe, initial_q, base_height: the start posture (:func:`reset_posture`): the
            keyframe (None: the model's ``qpos0``), then ``initial_q``'s joints ``{joint:
            value}`` [rad], then a floating base's root height [m].
        wbmc_joints, wbmc_start, hold, gc_method: the controller's (see
            :class:`~wbmc.controller.WbmcController`).
        attractor_factory: fresh attractors for every :meth:`reset` (a scene's start values).
        events: timed events, applied when sim time reaches their ``t``.
        controller: a ready controller (then the four controller arguments are unused).
        scene: the scene this simulation was built from, if any.
    """

    def __init__(
        self,
        robot: Robot,
        attractors: Sequence[Attractor] = (),
        *,
        keyframe: str | None = "stand",
        initial_q: Mapping[str, float] | None = None,
        base_height: float | None = None,
        wbmc_joints: Sequence[str] | None = None,
        wbmc_start: float = 0.0,
        hold: HoldGains | None = None,
        gc_method: GcMethod = "eq3",
        attractor_factory: Callable[[], list[Attractor]] | None = None,
        events: Sequence[TimedEvent] = (),
        controller: WbmcController | None = None,
        scene: Scene | None = None,
        realism: RealismSettings | None = None,
    ) -> None:
        self.robot = robot
        knobs = realism or RealismSettings()
        self.model = plant_model(robot, knobs)  # coman.mj, or a copy with a payload
        per_ctrl = np.asarray(robot.torque_per_ctrl, dtype=float)  # [N m per ctrl]: the gears
        self._ctrl_per_nm = 1.0 / per_ctrl if per_ctrl.size else np.ones(robot.n)
        self.data = mujoco.MjData(self.model)
        self._health_views: tuple = ()
        self.controller = controller or WbmcController(
            controller_robot(robot, knobs),  # coman, or its model with the model error
            list(attractors),
            wbmc_joints=wbmc_joints,
            wbmc_start=float(wbmc_start),
            hold=hold or HoldGains(),
            gc_method=gc_method,
        )
        self.contacts = contact_estimator(robot, self.model)
        self.fall_rule = robot.fall_rule
        self.fall_height = 0.0  # [m] the root body below this is a fall (set at reset)
        self.attractor_factory = attractor_factory
        self.events = sorted(events, key=lambda e: e.t)
        self.pending: list[TimedEvent] = []
        self.last_tick_ns = 0
        self.keyframe = keyframe
        self.initial_q = dict(initial_q or {})
        self.base_height = base_height
        self.scene = scene
        self.pushes: list[Push] = []
        self.known_forces: list[KnownForce] = []
        self.status = SimStatus()
        self.last_contacts: tuple[str, ...] = ()
        # MuJoCo's integration state before the last step (wbmc.history restores a tick with it)
        self._pre_buf = np.empty(mujoco.mj_stateSize(self.model, _INTEGRATION))
        self.pre_step_state: np.ndarray | None = None
        self.realism = Realism(knobs, robot.n, self.model.opt.timestep, robot.floating,
                               robot.mj_qpos_idx, robot.mj_dof_idx)  # fmt: skip
        self._model_knobs = knobs.model_knobs  # what the plant and controller models carry
        # the loop step in C++ (wbmc.fast_step) for the ticks it can run: advance()
        self.loop_step = fast_step.enabled()  # (False: WBMC_LOOP_STEP=python, or not built)
        self._attractors_reason: tuple | None = None
        self.loop_step_reason = ""  # why the last advance() left its tick to step() ("": none)
        self.loop_step_ticks = 0  # ticks the loop step ran
        self._fast_step = None
        self._result_of = None
        self.reset()

    # --- the controller's settings, for callers that hold the simulation --------------------
    @property
    def attractors(self) -> list[Attractor]:
        return self.controller.attractors

    @property
    def wbmc_on(self) -> bool:
        return self.controller.wbmc_on

    @property
    def wbmc_start(self) -> float:
        return self.controller.wbmc_start

    @property
    def holds(self) -> list[Hold]:
        return self.controller.holds

    @property
    def ws(self):  # noqa: ANN201 - the controller's pinocchio workspace
        return self.controller.ws

    def attractor(self, name: str) -> Attractor:
        return self.controller.attractor(name)

    # --- lifecycle ------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the start posture, at rest, t = 0; pushes and holds cleared, status cleared,
        the attractors back to the scene's (or their memory cleared); realism's model errors
        changed since are built now."""
        if self.realism.settings.model_knobs != self._model_knobs:
            self._build_models(self.realism.settings)
        reset_posture(self.model, self.data, self.keyframe, self.initial_q, self.base_height)
        self.pushes.clear()
        self.known_forces.clear()
        self.data.xfrc_applied[:] = 0.0
        self._pushed_last_tick = False
        self.status = SimStatus()
        self.last_contacts = ()
        self._last_time = float(self.data.time)
        if self.robot.floating:  # absolute, or relative to the start height (its model's)
            self.fall_height = self.fall_rule.height_threshold(float(self.data.qpos[2]))
        fresh = self.attractor_factory() if self.attractor_factory is not None else None
        self.controller.reset(self.data.qpos[self.robot.mj_qpos_idx], fresh)
        self.pending = list(self.events)
        self.pre_step_state = None
        self.realism.reset()

    def set_realism(self, settings: RealismSettings) -> None:
        """New realism knobs: the actuator and sensor ones from the next tick, the
        model errors (mass, CoM, payload) at the next :meth:`reset`."""
        self.realism.update(settings)

    def _build_models(self, knobs: RealismSettings) -> None:
        """The plant's and the controller's models for these model errors."""
        old = self.controller
        self.model = plant_model(self.robot, knobs)
        self.controller = WbmcController(
            controller_robot(self.robot, knobs), old.attractors, wbmc_joints=old.wbmc_joints,
            wbmc_start=old.wbmc_start, hold=old.hold, gc_method=old.gc_method, tick=old.tick,
        )  # fmt: skip
        self.controller.driven, self.controller.all_driven = old.driven, old.all_driven
        self._health_views = ()  # bound to the new controller at the next step
        self._model_knobs = knobs.model_knobs

    @property
    def time(self) -> float:
        return float(self.data.time)

    def add_push(self, body: str, force_world: np.ndarray, duration: float) -> Push:
        """Push ``body`` with ``force_world`` [N] for ``duration`` [s] from now."""
        if mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, body) < 0:
            raise ValueError(f"push.body: unknown body {body!r}")
        force = np.asarray(force_world, dtype=float).reshape(3)
        if not np.all(np.isfinite(force)) or not (np.isfinite(duration) and duration > 0):
            raise ValueError("push: force must be finite and duration finite and > 0 s")
        if np.linalg.norm(force) > PUSH_MAX_FORCE_N or duration > PUSH_MAX_DURATION_S:
            raise ValueError(
                f"push: |force| must be <= {PUSH_MAX_FORCE_N:g} N and duration <= "
                f"{PUSH_MAX_DURATION_S:g} s, got {np.linalg.norm(force):.4g} N, {duration:g} s"
            )
        push = Push(body, force, self.time, float(duration))
        push.body_id = self.model.body(body).id
        self.pushes.append(push)
        return push

    def add_known_force(self, site: str, force_world: np.ndarray, duration: float) -> KnownForce:
        """A constant force [N] at a site for ``duration`` [s] that the controller knows (its
        gravity compensation and MinEff count it; Eq. 4)."""
        force = np.asarray(force_world, dtype=float).reshape(3)
        if not (np.all(np.isfinite(force)) and np.linalg.norm(force) <= PUSH_MAX_FORCE_N):
            raise ValueError(f"a known force must be finite and at most {PUSH_MAX_FORCE_N:g} N")
        if not (0.0 < float(duration) <= MAX_DURATION_S):
            raise ValueError(f"a known force's duration must be in (0, {MAX_DURATION_S:g}] s")
        known = KnownForce(site, force, self.time, float(duration))
        known.site_id = self.model.site(site).id
        self.known_forces.append(known)
        return known

    def hold_joints(self, names: Sequence[str], duration: float) -> None:
        """PD-hold ``names`` at their current angles for ``duration`` [s]."""
        idx = {n: i for i, n in enumerate(self.robot.joint_names)}
        q = self.data.qpos[self.robot.mj_qpos_idx]
        self.controller.hold_joints(
            {n: float(q[idx[n]]) for n in names}, self.time + float(duration)
        )

    # --- the step -------------------------------------------------------------------
    def read_state(self, locked: np.ndarray | None = None) -> RobotState:
        """The current state's kinematics and dynamics (a fresh pinocchio pass, for analysis;
        the controller computes its own each tick). Reads the contacts without updating the
        contact estimator."""
        c = self.robot
        q = c.q_from_mj(self.data.qpos)
        v = c.v_from_mj(self.data.qpos, self.data.qvel)
        touching = self.contacts.touching(self.data)
        return RobotState.compute(
            self.ws,
            q,
            v,
            self.last_contacts or touching,
            gc_method=self.controller.gc_method,
            time=self.time,
            locked=locked,
            touching=touching,
        )

    def step(self) -> StepResult | None:
        """Advance one timestep. Returns None (and does nothing) once fallen or diverged."""
        if not self.status.ok:
            return None
        if self.data.time != self._last_time:  # time moved outside step(): look again
            self.check_health()
            if not self.status.ok:
                return None
        while self.pending and self.pending[0].t <= self.time + 1e-9:
            self.pending.pop(0).apply(self)
        t0 = time.perf_counter_ns()
        c = self.robot
        d, _, qpos, qvel = self._views()
        contacts, touching = self.contacts.update(d)
        self.last_contacts = contacts
        external = self._known_forces_now()
        tick = self._ctrl_tick
        if tick is not None:
            tick.wrote_ctrl = False
        realism = self.realism
        if realism.senses:  # what the controller reads; the plant is untouched
            qpos, qvel = realism.sense(qpos, qvel)
        out = self.controller.from_mujoco(
            qpos, qvel, contacts, d.time, touching=touching, external=external
        )
        if out.fault is not None:
            self.check_health()  # a state made non-finite from outside says so first
            if self.status.ok:
                self.status = SimStatus(diverged=True, message=f"simulation diverged: {out.fault}")
            return None
        if realism.acts:  # what the motors apply for the command
            d.ctrl[c.mj_act_idx] = realism.actuate(out.tau_cmd) * self._ctrl_per_nm
        elif tick is None or not tick.wrote_ctrl:  # (else the compiled tick set it, the same)
            d.ctrl[c.mj_act_idx] = out.tau_cmd * self._ctrl_per_nm  # ctrl = tau / gear
        self.last_tick_ns = time.perf_counter_ns() - t0
        applied = self.apply_pushes()
        mujoco.mj_getState(self.model, d, self._pre_buf, _INTEGRATION)  # for the history
        self.pre_step_state = self._pre_buf
        mujoco.mj_step(self.model, d)
        self.check_health()
        assert out.state is not None
        return StepResult(state=out.state, out=out, pushes=applied)

    def advance(
        self, max_ticks: int, idle: tuple[float, float] | None = None, timed: bool = True
    ) -> tuple[int, bool]:
        """Up to ``max_ticks`` ticks in one C++ call with the GIL released, the same as as many
        :meth:`step` calls, when no tick needs Python (:mod:`wbmc.fast_step`): (ticks done,
        whether the last is one a logger idle in ``idle`` = [lo, hi) of sim time [s] acts on).
        0 ticks: :meth:`step` runs the next tick (or this one failed: see :attr:`status`).
        :meth:`last_result` is the last tick's result; ``timed``: its controller time goes to
        :attr:`last_tick_ns`."""
        return fast_step.advance(self, max_ticks, idle, timed)

    def last_result(self) -> StepResult | None:
        """The result of the last tick :meth:`advance` ran (what :meth:`step` would have
        returned), built when asked for."""
        return fast_step.last_result(self)

    def _known_forces_now(self) -> list[tuple[str, np.ndarray]]:
        if not self.known_forces:
            return []
        t = self.time
        self.known_forces = [k for k in self.known_forces if t < k.start + k.duration]
        return [(k.site, k.force_world) for k in self.known_forces if k.active(t)]

    def apply_pushes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        if not self.pushes and not self._pushed_last_tick and not self.known_forces:
            return []
        self.data.xfrc_applied[:] = 0.0
        self._pushed_last_tick = bool(self.pushes)
        applied = []
        t = self.time
        for p in self.pushes:
            if p.active(t):
                bid = p.body_id
                self.data.xfrc_applied[bid, :3] += p.force_world
                applied.append((self.data.xipos[bid].copy(), p.force_world.copy()))
        self.pushes = [p for p in self.pushes if t < p.start + p.duration]
        for k in self.known_forces:  # at the site: the force and its moment about the CoM
            if k.active(t):
                bid = int(self.model.site_bodyid[k.site_id])
                arm = self.data.site_xpos[k.site_id] - self.data.xipos[bid]
                self.data.xfrc_applied[bid, :3] += k.force_world
                self.data.xfrc_applied[bid, 3:] += np.cross(arm, k.force_world)
                self._pushed_last_tick = True
        return applied

    def _views(self) -> tuple[mujoco.MjData, np.ndarray, np.ndarray, np.ndarray]:
        """(data, warning counts, qpos, qvel): numpy views of the data's arrays, made once per
        MjData (each attribute read builds a new view, ~1 us)."""
        views = self._health_views
        if not views or views[0] is not self.data:
            d = self.data
            views = self._health_views = (d, d.warning.number, d.qpos, d.qvel)
            # the health check's common case in C++ on these arrays (None: not installed)
            self._fast_health = health_check(
                d.qpos, d.qvel, views[1], _RESET_WARNINGS, self.robot.floating
            )
            # the compiled tick sets this data's ctrl itself (tau_cmd / gear) when it can
            tick = self.controller.compiled
            bound = tick is not None and tick.bind_ctrl(views[2], d.ctrl, self._ctrl_per_nm)
            self._ctrl_tick = tick if bound else None
        return views

    def check_health(self) -> None:
        """Fall and divergence detection, however a divergence shows: a non-finite or huge
        state, MuJoCo resetting the state itself (its bad-acceleration/position/velocity
        warnings; a non-finite qpos is one), or time going backwards."""
        d, counts, qpos, qvel = self._views()
        fast = self._fast_health  # clearly healthy: what the checks below would find, at once
        if fast is not None and fast.clearly_ok(
            d.time, self._last_time, self.fall_height, self.fall_rule.tilt_deg
        ):
            self._last_time = d.time
            return
        _check_health_slowly(self, d, counts, qpos, qvel)


def _check_health_slowly(
    sim: Simulation, d: mujoco.MjData, counts: np.ndarray, qpos: np.ndarray, qvel: np.ndarray
) -> None:
    """:meth:`Simulation.check_health` beyond its fast path (the messages)."""
    for w in _RESET_WARNINGS:
        if counts[w] > 0:
            sim.status = SimStatus(
                diverged=True,
                message=(
                    f"simulation diverged at t = {sim._last_time:.3f} s (MuJoCo reset the "
                    f"state: {mujoco.mjtWarning(w).name})"
                ),
            )
            return
    t = d.time
    if t < sim._last_time - 1e-12:
        sim.status = SimStatus(
            diverged=True,
            message=(
                f"simulation diverged at t = {sim._last_time:.3f} s (time went back to {t:.3f} s)"
            ),
        )
        return
    sim._last_time = t
    vv = float(qvel @ qvel)  # nan if any is; <= 1e6 means every |qvel| <= 1e3
    if not sim.robot.floating:  # a fixed base: no fall, only a divergence
        _check_fixed_base(sim, t, vv, qpos, qvel)
        return
    z, w, x, y, zq = qpos[2:7].tolist()
    if not (vv <= 1e6 and math.isfinite(z + w + x + y + zq)):
        qvel_max = float(np.abs(qvel).max())
        if not (math.isfinite(qvel_max) and math.isfinite(z + w + x + y + zq)):
            sim.status = SimStatus(
                diverged=True, message=f"simulation diverged at t = {t:.3f} s (non-finite)"
            )
            return
        if qvel_max > 1e3:
            sim.status = SimStatus(
                diverged=True, message=f"simulation diverged at t = {t:.3f} s (|qvel| > 1e3)"
            )
            return
    up = 1.0 - 2.0 * (x * x + y * y) / (w * w + x * x + y * y + zq * zq)  # root z . world z
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, up))))
    if z < sim.fall_height or tilt > sim.fall_rule.tilt_deg:
        root = sim.robot.root_body
        sim.status = SimStatus(
            fell=True,
            fell_at=t,
            message=f"robot fell at t = {t:.3f} s ({root} z {z:.2f} m, tilt {tilt:.0f} deg)",
        )


def _check_fixed_base(
    sim: Simulation, t: float, vv: float, qpos: np.ndarray, qvel: np.ndarray
) -> None:
    if vv <= 1e6 and _finite(qpos):
        return
    if not (_finite(qvel) and _finite(qpos)):
        why = "non-finite"
    else:
        why = "|qvel| > 1e3"
    message = f"simulation diverged at t = {t:.3f} s ({why})"
    sim.status = SimStatus(diverged=True, message=message)


def reset_posture(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    keyframe: str | None = None,
    initial_q: Mapping[str, float] | None = None,
    base_height: float | None = None,
) -> None:
    """``data`` reset to a start posture, at rest, t = 0, kinematics computed: the keyframe
    (None: the model's ``qpos0``), then each ``initial_q`` joint's value [rad] (a hinge or
    slide joint), then the free root's height ``base_height`` [m] (a floating base).

    Raises:
        ValueError: an unknown keyframe or joint, a joint that is not a hinge or slide, a
            non-finite value, a base height for a model without a free root.
    """
    if keyframe is None:
        mujoco.mj_resetData(model, data)
    else:
        kid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
        if kid < 0:
            raise ValueError(f"keyframe: unknown keyframe {keyframe!r}")
        mujoco.mj_resetDataKeyframe(model, data, kid)
    scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    for name, value in (initial_q or {}).items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0 or int(model.jnt_type[jid]) not in scalar or not math.isfinite(value):
            raise ValueError(f"initial_q.{name}: must be a hinge or slide joint of the model "
                             f"and a finite value, got {value!r}")  # fmt: skip
        data.qpos[model.jnt_qposadr[jid]] = float(value)
    if base_height is not None:
        free = bool(model.njnt) and int(model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
        if not (free and math.isfinite(base_height)):
            raise ValueError(f"base_height: needs a free root joint and a finite height, got "
                             f"{base_height!r}")  # fmt: skip
        data.qpos[model.jnt_qposadr[0] + 2] = float(base_height)
    mujoco.mj_forward(model, data)


def _finite(x: np.ndarray) -> bool:
    return bool(np.isfinite(x).all())


def default_attractors(robot: Robot | None = None) -> list[Attractor]:
    """Every registered attractor with its defaults, one end effector per hand (off): Eq. 17's
    attractors (Sec. III gains) and foot landing, in registry order. With ``robot``, only the
    attractors its model has the sites for (no foot landing without soles), an end effector
    per hand it has (``wbmc:hands``); without, the default model's (COMAN's) hands."""
    from wbmc.attractors import attractor_classes
    from wbmc.model import default_model_data

    sites = default_model_data().hands if robot is None else robot.hand_sites
    out: list[Attractor] = []
    for cls in attractor_classes():
        if robot is not None and cls.requires_soles and not robot.soles:
            continue
        if robot is not None and cls.requires_feet and not (robot.floating and robot.contact_sites):
            continue
        points = robot is not None and robot.floating and bool(robot.point_contacts)
        if cls.requires_points and not (points and not robot.soles):  # (COMAN: soles)
            continue
        if cls.per_site:
            out += [cls(site=site) for site in sites]  # type: ignore[call-arg]
        else:
            out.append(cls())
    return out


__all__ = [
    "Hold",
    "HoldGains",
    "Push",
    "SimStatus",
    "Simulation",
    "StepResult",
    "TimedEvent",
    "default_attractors",
    "reset_posture",
]
