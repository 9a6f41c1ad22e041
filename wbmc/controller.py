"""The WBMC controller (Eq. 1): gravity compensation plus the weighted attractor torques.

:func:`compute_torques` is Eq. 1 for one tick's :class:`~wbmc.state.RobotState`.
:class:`WbmcController` is the whole controller behind one call, ``(q, v, contacts, t) ->
ControlOutput``: it owns the attractors, which joints the WBMC drives and which a joint PD
holds (before the WBMC starts, joints outside ``wbmc_joints``, timed holds), and the check that
its torques are finite. It needs no simulator: MuJoCo (:mod:`wbmc.sim`) or a real robot calls it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from wbmc.attractors.attractor_set import AttractorSet, as_set
from wbmc.attractors.base import Attractor
from wbmc.compiled import (
    CompiledState,
    CompiledTick,
    tick_choice,
    uncompiled_joints,
)
from wbmc.gravity import GcMethod
from wbmc.model import Robot
from wbmc.state import RobotState, Workspace
from wbmc.torque_rows import TorqueRows


@dataclass
class ControlOutput:
    """One tick's torques [N m], each (n,), in the model's joint order.

    Attributes:
        tau_gc: gravity compensation P h (Eqs. 2-3).
        tau_attractors: each attractor's weighted torque ``w_k tau_k``, by attractor name (a
            read-only mapping);
            disabled attractors appear with zeros so plots keep their channels.
        tau_total: ``tau_gc + sum_k w_k tau_k`` (Eq. 1), before actuator limits (with the
            hold PD on held joints).
        tau_cmd: tau_total clipped to the actuator limits: what the motors get.
        saturated: which joints hit their limit this tick.
        state: the tick's kinematics and dynamics (None when not computed).
        fault: why the torques must not be applied (non-finite output), else None.
    """

    tau_gc: np.ndarray
    tau_attractors: Mapping[str, np.ndarray]
    tau_total: np.ndarray
    tau_cmd: np.ndarray
    saturated: np.ndarray
    state: RobotState | CompiledState | None = None
    fault: str | None = None

    @property
    def n_saturated(self) -> int:
        return int(np.count_nonzero(self.saturated))

    def override(self, tau_total: np.ndarray, limit: np.ndarray) -> None:
        """Replace the total torque (e.g. by a joint hold) and re-apply the actuator limits."""
        self.tau_total = tau_total
        self.tau_cmd, self.saturated = apply_limits(tau_total, limit)


def apply_limits(tau: np.ndarray, limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Torques clipped to +-limit [N m], and which joints were clipped."""
    return np.clip(tau, -limit, limit), np.abs(tau) > limit


def compute_torques(
    state: RobotState, attractors: Iterable[Attractor], active: bool = True
) -> ControlOutput:
    """Eq. 1: ``tau = tau_GC + sum_k w_k tau_k``, clipped to the actuator limits (reported).

    With ``active=False`` (WBMC not started yet) every attractor reports zeros: gravity
    compensation alone, with the same channels.
    """
    attractors = as_set(attractors)  # (bound: MinEff's push respects JLim's zone)
    tau_total = state.tau_gc.copy()
    per: dict[str, np.ndarray] = {}
    for attractor in attractors:
        if active and attractor.enabled and attractor.weight != 0.0:
            tau_k = attractor.weight * attractor.torque(state)
            tau_total += tau_k
        else:
            tau_k = np.zeros(state.n)
        per[attractor.name] = tau_k
    tau_cmd, saturated = apply_limits(tau_total, state.robot.tau_limit)
    return ControlOutput(
        tau_gc=state.tau_gc,
        tau_attractors=per,
        tau_total=tau_total,
        tau_cmd=tau_cmd,
        saturated=saturated,
        state=state,
    )


@dataclass(frozen=True)
class HoldGains:
    """The joint PD that holds joints not (yet) under the WBMC (plus gravity compensation).

    Attributes:
        kp: stiffness [N m/rad]; kd: damping [N m s/rad].
    """

    kp: float = 400.0  # [N m/rad]
    kd: float = 4.0  # [N m s/rad]


@dataclass
class Hold:
    """Joints held by the PD at fixed angles [rad] until ``until`` [s] (inf: for ever)."""

    angles: dict[str, float]
    until: float = float("inf")


@dataclass
class WbmcController:
    """The WBMC of the paper behind one call (see the module docstring).

    Args:
        robot: the model (pinocchio side used; MuJoCo's only for names and limits).
        attractors: the attractor objects, read at every tick (weights, targets, switches
            may change between ticks; the caller owns the thread that changes them).
        wbmc_joints: joints driven by WBMC (None: all); the others are held by the PD.
        wbmc_start: time [s] the WBMC takes over; before it, every joint is held.
        hold: PD gains of the hold.
        gc_method: ``"eq3"`` (default), ``"eq2"`` or ``"kkt"``.
        tick: ``"auto"`` (the compiled tick when installed and ``gc_method`` is eq3, else the
            Python one), ``"compiled"`` (an error if it cannot run) or ``"python"`` (the
            reference). :attr:`tick_name` says which runs.
    """

    robot: Robot
    attractors: list[Attractor] = field(default_factory=list)
    wbmc_joints: Sequence[str] | None = None
    wbmc_start: float = 0.0
    hold: HoldGains = field(default_factory=HoldGains)
    gc_method: GcMethod = "eq3"
    tick: str = "auto"

    def __post_init__(self) -> None:
        self.attractors = list(self.attractors)
        self._set = AttractorSet()
        self._set_of: list[Attractor] | None = None  # the list the set was made of
        self.ws = Workspace(self.robot)
        use_compiled, self.tick_reason = tick_choice(
            self.tick, self.gc_method, uncompiled_joints(self.robot)
        )
        self.compiled = CompiledTick(self.robot) if use_compiled else None
        # the Python state of a compiled tick, when analysis code asks for it (loop thread)
        self._analysis_ws = Workspace(self.robot) if use_compiled else None
        self.set_wbmc_joints(self.wbmc_joints)
        self.holds: list[Hold] = []
        self.q_hold = np.zeros(self.robot.n)
        self.wbmc_on = self.wbmc_start <= 0.0

    @property
    def tick_name(self) -> str:
        """Which tick runs: ``"compiled"`` or ``"python (<why>)"``."""
        return "compiled" if self.compiled is not None else f"python ({self.tick_reason})"

    # --- configuration ------------------------------------------------------------------
    def set_wbmc_joints(self, names: Sequence[str] | None) -> None:
        joint_names = self.robot.joint_names
        if names is None:
            self.driven = np.ones(self.robot.n, dtype=bool)
        else:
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

    def reset(self, q_hold: np.ndarray, attractors: Sequence[Attractor] | None = None) -> None:
        """Start over: hold at ``q_hold`` [rad] (n) until the WBMC starts, timed holds dropped,
        every attractor's memory cleared (or the attractors replaced)."""
        if attractors is not None:
            self.attractors = list(attractors)
        for a in self.attractors:
            a.reset()
        if self.compiled is not None:
            self.compiled.reset()
        self.q_hold = np.array(q_hold, dtype=float).reshape(self.robot.n)
        self.holds.clear()
        self.wbmc_on = self.wbmc_start <= 0.0

    @property
    def attractor_set(self) -> AttractorSet:
        """The attractors as a set (:class:`~wbmc.attractors.attractor_set.AttractorSet`: what
        the tick asks of them), made again when the list is replaced (or grows or shrinks)."""
        listed = self.attractors
        if listed is not self._set_of or len(listed) != len(self._set):
            self._set = AttractorSet(listed)
            self._set_of = listed
        return self._set

    def released_sites(self) -> tuple[str, ...]:
        """The contact sites the attractors that are on release for their swing."""
        return self.attractor_set.released_sites()

    def hold_joints(self, angles: Mapping[str, float], until: float) -> None:
        """PD-hold joints at ``angles`` [rad] until time ``until`` [s]."""
        unknown = [n for n in angles if n not in self.robot.joint_names]
        if unknown:
            raise ValueError(f"hold: unknown joints {unknown}")
        self.holds.append(Hold(dict(angles), float(until)))

    def held_mask_and_targets(self, t: float) -> tuple[np.ndarray | None, np.ndarray]:
        """Which joints the PD holds at time ``t`` (None: none), and at which angles [rad]."""
        if self.holds:
            self.holds = [h for h in self.holds if h.until > t]
        if self.wbmc_on and self.all_driven and not self.holds:
            return None, self.q_hold
        held = ~self.driven if self.wbmc_on else np.ones(self.robot.n, dtype=bool)
        target = self.q_hold.copy()
        names = self.robot.joint_names
        for h in self.holds:
            for name, angle in h.angles.items():
                i = names.index(name)
                held[i] = True
                target[i] = angle
        return held, target

    # --- the tick -----------------------------------------------------------------------
    def __call__(
        self,
        q: np.ndarray,
        v: np.ndarray,
        contacts: Sequence[str] | None = None,
        t: float = 0.0,
        *,
        touching: Sequence[str] | None = None,
    ) -> ControlOutput:
        """One control tick: Eq. 1 on the joints under WBMC, the PD plus gravity compensation
        on the held ones, actuator limits applied; ``out.fault`` says when not to apply it.

        Args:
            q, v: pinocchio configuration (nq) and velocity (nv, base part in the base frame).
            contacts: the contact sites the controller treats as supports (None: the robot's
                ``contact_sites``).
            t: time [s] (the WBMC start and timed holds are in this time).
            touching: the sites pressing on the floor right now (default ``contacts``).
        """
        return self._tick(q, v, False, contacts, t, touching)

    def from_mujoco(
        self,
        qpos: np.ndarray,
        qvel: np.ndarray,
        contacts: Sequence[str] | None = None,
        t: float = 0.0,
        *,
        touching: Sequence[str] | None = None,
        external: Sequence[tuple[str, np.ndarray]] = (),
    ) -> ControlOutput:
        """The tick from MuJoCo's ``qpos``, ``qvel`` (converted in C++ by the compiled tick,
        by :meth:`Robot.q_from_mj` / :meth:`Robot.v_from_mj` by the Python one). ``external``:
        known external forces (site, world force [N]); a tick with one runs the Python
        reference (the compiled tick has no external forces)."""
        if self.compiled is None or not self.robot.floating or external:
            q, v = self.robot.q_from_mj(qpos), self.robot.v_from_mj(qpos, qvel)
            return self._tick(q, v, False, contacts, t, touching, external)
        return self._tick(qpos, qvel, True, contacts, t, touching)

    def _tick(
        self,
        x: np.ndarray,
        xd: np.ndarray,
        mujoco: bool,
        contacts: Sequence[str] | None,
        t: float,
        touching: Sequence[str] | None,
        external: Sequence[tuple[str, np.ndarray]] = (),
    ) -> ControlOutput:
        if contacts is None:
            contacts = self.robot.contact_sites
        if not self.wbmc_on and t >= self.wbmc_start:
            self.wbmc_on = True
        released = self.released_sites() if self.wbmc_on else ()
        if released:  # a swing foot: no support; FootLanding leaves it to its owner
            touching = tuple(contacts if touching is None else touching)
            touching += tuple(s for s in released if s not in touching)
            contacts = tuple(c for c in contacts if c not in released)
        held, target = self.held_mask_and_targets(t)
        partial = held is not None and self.wbmc_on and not held.all()
        locked = held if partial else None
        if self.compiled is not None and not external:
            out, finite = self._compiled_tick(
                x, xd, mujoco, contacts, t, touching, locked, held is None
            )
        else:
            state = RobotState.compute(
                self.ws,
                x,
                xd,
                contacts,
                gc_method=self.gc_method,
                time=t,
                locked=locked,
                touching=touching,
                external=external,
            )
            out = compute_torques(state, self.attractor_set, active=self.wbmc_on)
            finite = None
        if self.wbmc_on and self._limit_total(out, contacts, t, locked, touching):
            finite = None
            if self.compiled is not None:
                self.compiled.wrote_ctrl = False  # the total changed after the C++ wrote ctrl
        if held is not None:
            st = out.state
            assert st is not None
            pd = self.hold.kp * (target - st.q_joints) - self.hold.kd * st.v_joints
            out.override(np.where(held, st.tau_gc + pd, out.tau_total), self.robot.tau_limit)
            finite = None
        if finite is None:
            finite = bool(np.isfinite(out.tau_total).all())
        if not finite:
            bad = [k for k, tau in out.tau_attractors.items() if not np.isfinite(tau).all()]
            culprit = ", ".join(bad) if bad else "gravity compensation"
            out.fault = (
                f"controller output not finite at t = {t:.3f} s (from {culprit}); "
                "the torques were not applied"
            )
        return out

    def _limit_total(
        self,
        out: ControlOutput,
        contacts: Sequence[str],
        t: float,
        locked: np.ndarray | None,
        touching: Sequence[str] | None,
    ) -> bool:
        """The attractors' limits on the total (:meth:`Attractor.limit_total`, a swing foot's
        stance sole), each change booked on its attractor's row. Whether the total changed."""
        state = out.state
        changed = False
        attractors = self.attractor_set
        # a compiled attractor limited the total in C++ already (Controller::run)
        compiled = self.compiled
        in_cpp = () if compiled is None or isinstance(state, RobotState) else compiled.compiled_ids
        for a in attractors.active(attractors.limiting):
            if id(a) in in_cpp:
                continue
            if not isinstance(state, RobotState) and not a.reads_compiled_state:
                state = RobotState.compute(
                    self.ws, state.q, state.v, contacts, time=t, locked=locked, touching=touching
                )
            limited = a.limit_total(state, out.tau_total)
            if limited is out.tau_total:
                continue
            per = dict(out.tau_attractors)
            per[a.name] = per[a.name] + (limited - out.tau_total)
            out.tau_attractors = per
            out.override(limited, self.robot.tau_limit)
            changed = True
        return changed

    def _compiled_tick(
        self,
        x: np.ndarray,
        xd: np.ndarray,
        mujoco: bool,
        contacts: Sequence[str],
        t: float,
        touching: Sequence[str] | None,
        locked: np.ndarray | None,
        plain: bool = False,
    ) -> tuple[ControlOutput, bool | None]:
        """Eq. 1 by the compiled tick; attractors with no C++ twin computed here and added.
        ``plain``: no joint held (the compiled tau_cmd is final, so a ctrl bound by
        :meth:`CompiledTick.bind_ctrl` may be written in C++).
        Returns the output and the finiteness of its total (None: to be checked)."""
        compiled = self.compiled
        assert compiled is not None
        compiled.sync(self.attractor_set)
        contacts = tuple(contacts)
        touching = contacts if touching is None else tuple(touching)
        if compiled.timed:  # (the swing foot's timing)
            compiled.cpp.set_time(t)
        if locked is None:  # the same arrays tick after tick (a simulation's): read in place
            write = plain  # the ctrl may be set; a Python attractor that adds torque unsets it
            rows, saturated, st, finite = compiled.run_bound(
                x, xd, mujoco, contacts, touching, self.wbmc_on, write
            )
        else:
            compiled.wrote_ctrl = False
            rows, saturated, st, finite = compiled.run(
                x, xd, contacts, touching, locked, self.wbmc_on, mujoco
            )
        tau_gc, tau_total, tau_cmd = rows[0], rows[1], rows[2]
        state: RobotState | CompiledState = CompiledState(
            self.robot, st, contacts, touching, tau_gc, t, locked, self._analysis_ws
        )
        extra = False
        per: Mapping[str, np.ndarray]
        if not compiled.python_only:  # the common case: every attractor compiled
            per = TorqueRows(compiled.row_index, rows)
        else:
            per = {}
            for a, (is_compiled, index) in zip(self.attractors, compiled.order, strict=True):
                if is_compiled:
                    per[a.name] = rows[3 + index]
                    continue
                if self.wbmc_on and a.enabled and a.weight != 0.0:
                    if not isinstance(state, RobotState) and not a.reads_compiled_state:
                        state = RobotState.compute(
                            self.ws,
                            state.q,
                            state.v,
                            contacts,
                            time=t,
                            locked=locked,
                            touching=touching,
                        )
                    tau_k = a.weight * a.torque(state)
                    if tau_k.any():  # (an idle one, zeros: the compiled total stands, bit for bit)
                        tau_total = tau_total + tau_k
                        extra = True
                else:
                    tau_k = np.zeros(self.robot.n)
                per[a.name] = tau_k
        if extra:
            tau_cmd, saturated = apply_limits(tau_total, self.robot.tau_limit)
            compiled.wrote_ctrl = False  # the ctrl written in C++ is not this total's
        out = ControlOutput(tau_gc, per, tau_total, tau_cmd, saturated, state)  # (positional)
        return out, (None if extra else finite)
