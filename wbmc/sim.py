"""MuJoCo under the WBMC controller, one 1 ms step at a time.

:class:`Simulation` owns one ``MjData`` and is meant to be driven by exactly one thread (the
loop in :mod:`wbmc.runner`). Each :meth:`Simulation.step`: reads which soles touch the floor,
builds the tick's :class:`~wbmc.state.RobotState`, computes the controller's torques (Eq. 1)
for the joints under WBMC and a gravity-compensated joint PD for the held ones, applies the
active pushes as ``xfrc_applied``, steps MuJoCo, then checks for a fall or a divergence.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from wbmc.attractors.base import Attractor
from wbmc.attractors.end_effector import EndEffector
from wbmc.contacts import SoleContacts
from wbmc.controller import ControlOutput, compute_torques
from wbmc.gravity import GcMethod
from wbmc.model import Coman
from wbmc.state import RobotState, Workspace

FALL_HEIGHT_M = 0.30  # Waist below this height [m] is a fall (stand: 0.51, bent knees: 0.46)
FALL_TILT_DEG = 50.0  # Waist tilted further than this from upright is a fall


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


@dataclass
class ScheduledEvent:
    """Something that happens to the simulation at sim time ``t`` [s] (a scene's event)."""

    t: float
    apply: Callable[[Simulation], None]
    label: str = ""


@dataclass
class Hold:
    """Joints held by the PD at fixed angles [rad] until ``until`` [s] (inf: for ever)."""

    angles: dict[str, float]
    until: float = float("inf")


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


@dataclass(frozen=True)
class HoldGains:
    """The joint PD that holds joints not (yet) under the WBMC (plus gravity compensation).

    Attributes:
        kp: stiffness [N m/rad]; kd: damping [N m s/rad].
    """

    kp: float = 400.0  # [N m/rad]
    kd: float = 4.0  # [N m s/rad]


class Simulation:
    """COMAN in MuJoCo under WBMC (see module docstring).

    Args:
        coman: both engines' models.
        attractors: the attractor objects; mutated in place by callers between steps
            (weights, targets, switches) and read by the next step.
        keyframe: the start posture.
        wbmc_joints: joints driven by WBMC (``None``: all); the others are held.
        wbmc_start: sim time [s] WBMC takes over; before it, every joint is held.
        hold: PD gains of the hold.
        gc_method: ``"eq3"`` (default), ``"eq2"`` or ``"kkt"``.
    """

    def __init__(
        self,
        coman: Coman,
        attractors: Sequence[Attractor],
        *,
        keyframe: str = "stand",
        wbmc_joints: Sequence[str] | None = None,
        wbmc_start: float = 0.0,
        hold: HoldGains | None = None,
        gc_method: GcMethod = "eq3",
        attractor_factory: Callable[[], list[Attractor]] | None = None,
        events: Sequence[ScheduledEvent] = (),
    ) -> None:
        self.coman = coman
        self.model = coman.mj
        self.data = mujoco.MjData(self.model)
        self.ws = Workspace(coman)
        self.contacts = SoleContacts(self.model)
        self.attractor_factory = attractor_factory
        self.attractors = list(attractors)
        self.events = sorted(events, key=lambda e: e.t)
        self.pending: list[ScheduledEvent] = []
        self.last_tick_ns = 0
        self.keyframe = keyframe
        self.wbmc_start = float(wbmc_start)
        self.hold_gains = hold or HoldGains()
        self.gc_method: GcMethod = gc_method
        self.set_wbmc_joints(wbmc_joints)
        self.pushes: list[Push] = []
        self.holds: list[Hold] = []
        self.status = SimStatus()
        self.wbmc_on = False
        self.reset()

    # --- configuration --------------------------------------------------------------
    def set_wbmc_joints(self, names: Sequence[str] | None) -> None:
        joint_names = self.coman.joint_names
        if names is None:
            self.driven = np.ones(self.coman.n, dtype=bool)
            self.all_driven = True
            return
        unknown = [n for n in names if n not in joint_names]
        if unknown:
            raise ValueError(f"wbmc_joints: unknown joints {unknown}; allowed: {joint_names}")
        self.driven = np.array([n in names for n in joint_names])
        self.all_driven = bool(self.driven.all())

    def attractor(self, name: str) -> Attractor:
        for a in self.attractors:
            if a.name == name:
                return a
        raise KeyError(f"no attractor {name!r}; have {[a.name for a in self.attractors]}")

    # --- lifecycle ------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the keyframe, at rest, t = 0; pushes and holds cleared, status cleared."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(self.keyframe).id)
        mujoco.mj_forward(self.model, self.data)
        self.q_hold = self.data.qpos[self.coman.mj_qpos_idx].copy()
        self.pushes.clear()
        self.holds.clear()
        self.data.xfrc_applied[:] = 0.0
        self._pushed_last_tick = False
        self.status = SimStatus()
        self.wbmc_on = self.wbmc_start <= 0.0
        if self.attractor_factory is not None:
            self.attractors = self.attractor_factory()
        self.pending = list(self.events)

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
        push = Push(body, force, self.time, float(duration))
        push.body_id = self.model.body(body).id
        self.pushes.append(push)
        return push

    def hold_joints(self, names: Sequence[str], duration: float) -> None:
        """PD-hold ``names`` at their current angles for ``duration`` [s]."""
        idx = {n: i for i, n in enumerate(self.coman.joint_names)}
        q = self.data.qpos[self.coman.mj_qpos_idx]
        angles = {n: float(q[idx[n]]) for n in names}
        self.holds.append(Hold(angles, self.time + float(duration)))

    # --- the step -------------------------------------------------------------------
    def read_state(self, locked: np.ndarray | None = None) -> RobotState:
        c = self.coman
        q = c.q_from_mj(self.data.qpos)
        v = c.v_from_mj(self.data.qpos, self.data.qvel)
        return RobotState.compute(
            self.ws,
            q,
            v,
            self.contacts(self.data),
            gc_method=self.gc_method,
            time=self.time,
            locked=locked,
            touching=self.contacts.touching(self.data),
        )

    def held_mask_and_targets(self) -> tuple[np.ndarray | None, np.ndarray]:
        """Which joints the PD holds this tick (None: none), and at which angles [rad]."""
        if self.holds:
            self.holds = [h for h in self.holds if h.until > self.time]
        if self.wbmc_on and self.all_driven and not self.holds:
            return None, self.q_hold
        held = ~self.driven if self.wbmc_on else np.ones(self.coman.n, dtype=bool)
        target = self.q_hold.copy()
        names = self.coman.joint_names
        for h in self.holds:
            for name, angle in h.angles.items():
                i = names.index(name)
                held[i] = True
                target[i] = angle
        return held, target

    def step(self) -> StepResult | None:
        """Advance one timestep. Returns None (and does nothing) once fallen or diverged."""
        if not self.status.ok:
            return None
        self.check_health()  # the state may have been edited from outside since the last step
        if not self.status.ok:
            return None
        while self.pending and self.pending[0].t <= self.time + 1e-9:
            self.pending.pop(0).apply(self)
        if not self.wbmc_on and self.time >= self.wbmc_start:
            self.wbmc_on = True
        t0 = time.perf_counter_ns()
        held, target = self.held_mask_and_targets()
        partial = held is not None and self.wbmc_on and not held.all()
        state = self.read_state(locked=held if partial else None)
        out = compute_torques(state, self.attractors, active=self.wbmc_on)
        if held is not None:
            q = state.q_joints
            qd = state.v_joints
            pd = self.hold_gains.kp * (target - q) - self.hold_gains.kd * qd
            out.override(np.where(held, state.tau_gc + pd, out.tau_total), self.coman.tau_limit)
        if not math.isfinite(float(out.tau_total.sum())):
            bad = [k for k, v in out.tau_attractors.items() if not np.isfinite(v).all()]
            culprit = ", ".join(bad) if bad else "gravity compensation"
            self.status = SimStatus(
                diverged=True,
                message=(
                    f"controller output not finite at t = {self.time:.3f} s (from {culprit}); "
                    "the torques were not applied"
                ),
            )
            return None
        self.data.ctrl[self.coman.mj_act_idx] = out.tau_cmd
        self.last_tick_ns = time.perf_counter_ns() - t0
        applied = self.apply_pushes()
        mujoco.mj_step(self.model, self.data)
        self.check_health()
        return StepResult(state=state, out=out, pushes=applied)

    def apply_pushes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        if not self.pushes and not self._pushed_last_tick:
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
        return applied

    def check_health(self) -> None:
        d = self.data
        if not math.isfinite(float(d.qpos.sum()) + float(d.qvel.sum())):
            self.status = SimStatus(
                diverged=True, message=f"simulation diverged at t = {d.time:.3f} s (non-finite)"
            )
            return
        if float(np.abs(d.qvel).max()) > 1e3:
            self.status = SimStatus(
                diverged=True, message=f"simulation diverged at t = {d.time:.3f} s (|qvel| > 1e3)"
            )
            return
        z = float(d.qpos[2])
        w, x, y, zq = (float(c) for c in d.qpos[3:7])  # Waist z axis, world z: 1 - 2(x^2+y^2)
        up = 1.0 - 2.0 * (x * x + y * y) / (w * w + x * x + y * y + zq * zq)
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, up))))
        if z < FALL_HEIGHT_M or tilt > FALL_TILT_DEG:
            self.status = SimStatus(
                fell=True,
                fell_at=float(d.time),
                message=(
                    f"robot fell at t = {d.time:.3f} s (Waist z {z:.2f} m, tilt {tilt:.0f} deg)"
                ),
            )


@dataclass
class OverlayData:
    """What the viewer draws over the robot [m], world frame (copies)."""

    com_world: np.ndarray
    support_polygon: np.ndarray  # (k, 2), CCW, from the feet in contact
    cop: np.ndarray | None  # centre of pressure on the floor
    contact_points: np.ndarray  # (m, 3)
    hands: dict[str, np.ndarray]
    targets: dict[str, tuple[bool, np.ndarray]]  # hand site -> (EEff enabled, target)


def overlay_data(sim: Simulation) -> OverlayData:
    """CoM, support polygon, centre of pressure and contacts of the current MjData."""
    from wbmc.support import FOOT_GEOMS, box_sole_corners, centre_of_pressure, convex_hull

    m, d = sim.model, sim.data
    touching = sim.contacts(d)
    feet = [g for g, s in zip(FOOT_GEOMS, ("l_sole", "r_sole"), strict=True) if s in touching]
    corners = [box_sole_corners(m, d, g) for g in feet]
    hull = convex_hull(np.vstack(corners)) if corners else np.zeros((0, 2))
    pf = sim.contacts.forces(m, d)
    return OverlayData(
        com_world=d.subtree_com[m.body("Waist").id].copy(),
        support_polygon=hull,
        cop=centre_of_pressure(pf),
        contact_points=np.array([p for p, _ in pf]) if pf else np.zeros((0, 3)),
        hands={s: d.site(s).xpos.copy() for s in ("l_wrist", "r_wrist")},
        targets={
            a.site: (bool(a.enabled), np.array(a.target, dtype=float))
            for a in sim.attractors
            if isinstance(a, EndEffector)
        },
    )


def default_attractors() -> list[Attractor]:
    """Eq. 17's attractors (Sec. III gains), foot landing, and both hands (off)."""
    from wbmc.attractors import (
        AngularMomentum,
        EndEffector,
        FootLanding,
        JointLimits,
        JointMomentum,
        LinearMomentum,
        MinEffort,
    )

    return [
        MinEffort(),
        JointMomentum(),
        LinearMomentum(),
        AngularMomentum(),
        JointLimits(),
        FootLanding(),
        EndEffector(site="l_wrist"),
        EndEffector(site="r_wrist"),
    ]


__all__ = [
    "Hold",
    "HoldGains",
    "Push",
    "SimStatus",
    "Simulation",
    "StepResult",
    "default_attractors",
]
