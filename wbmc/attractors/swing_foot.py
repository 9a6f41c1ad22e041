"""Stepping: when the capture point leaves what the feet in place recover, a swing foot is
carried to a footstep (issue 24; the paper's conclusion: "a stepping/walking strategy").

Each tick the attractor reads the instantaneous capture point ``xi = c + cd / omega`` (the LIP,
:mod:`wbmc.stepping`). While ``xi`` stays in the support polygon shrunk by ``region_margin``,
it does nothing (no torque, no step). When it leaves, a step is chosen
(:func:`wbmc.stepping.choose_step`: which foot, where, limited by reach, width and step time);
from the next tick the swing sole is released from the contact set
(:meth:`~wbmc.attractors.base.Attractor.released_sites`) and an end effector on it (Eq. 16,
position and orientation, as FootLanding's) follows a trajectory with clearance to the footstep:

    x_ref(s) = x_0 + (x_T - x_0) b(s) + 4 h s (1 - s) e_z,  b = 10 s^3 - 15 s^4 + 6 s^5,
    s = (t - t_0) / T,
    F = k_s (x_ref - x) + k_d (xd_ref - xd),  M = k_r log(R_ref R^T) - k_rd w,  tau = P J^T [F; M]

``R_ref``: the sole flat with its yaw at lift-off. The footstep is replanned from the capture
point until ``replan`` of the swing, then kept. The target's height is ``press`` below the
floor, so the sole presses down; the swing ends when the sole is on the floor (within
``land_height``, after half the swing) or ``land_timeout`` after T: the sole is a support again,
FootLanding holds it where it landed. Another step may follow after ``cooldown``.

Python only (no C++ twin): with it on, the compiled tick computes the Python state each tick.
The stepping state lives in one ``runtime`` dict, so the history rewinds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from wbmc.attractors.base import Attractor, param, runtime
from wbmc.state import RobotState
from wbmc.stepping import (
    StepLimits,
    capture_point,
    choose_step,
    in_recoverable_region,
    offset_polygon,
    omega_of,
    sole_sides,
)
from wbmc.support import convex_hull


def _full(state: Any) -> RobotState:  # noqa: ANN401
    """The complete Python state (the compiled tick's light one computes it once)."""
    full = getattr(type(state), "full", None)
    return state.full() if full is not None else state


def _idle_memory() -> dict[str, Any]:
    return {"phase": "idle", "steps": 0, "t_land": -math.inf}


@dataclass
class SwingFoot(Attractor):
    """Attributes (see the module docstring):
    region_margin: the feet-in-place region: the support polygon shrunk by this [m].
    step_margin, max_step, min_width, max_width [m], swing_s [s]: :class:`StepLimits`.
    clearance: the swing's apex height above the straight line [m]; press: the target's depth
        below the floor [m].
    k_spring [N/m], k_damper [N s/m], k_rot [N m/rad], k_rot_damper [N m s/rad]: the sole's
        end effector; max_force: bound on |F| [N] (the moment scaled alike).
    replan: the fraction of the swing the footstep is replanned for; land_height [m];
        land_timeout [s]; cooldown [s] between a touchdown and the next step.
    """

    kind: ClassVar[str] = "swing_foot"
    label: ClassVar[str] = "Stepping: a swing foot to the capture point"
    short: ClassVar[str] = "Step"
    requires_soles: ClassVar[bool] = True
    equation: ClassVar[str] = (
        "xi = c + cd/omega outside the region: release a sole, "
        "F = k_s (x_ref(t) - x) + k_d (xd_ref - xd);  tau = P J^T [F; M]"
    )
    summary: ClassVar[str] = (
        "Takes a step when a push carries the capture point past what the feet in place can "
        "recover: lifts a foot and sets it down beyond the capture point."
    )
    color: ClassVar[str] = "#17becf"
    order: ClassVar[float] = 7.0  # after FootLanding, before the end effectors
    reads_compiled_state: ClassVar[bool] = True  # idle: the CoM, its velocity, two soles
    enabled: bool = param(False, label="enabled")
    region_margin: float = param(0.03, lo=0.0, hi=0.1, unit="m", step=0.005)
    step_margin: float = param(0.03, lo=0.0, hi=0.2, unit="m", step=0.005)
    max_step: float = param(0.25, lo=0.0, hi=0.5, lo_open=True, unit="m", step=0.01)
    min_width: float = param(0.12, lo=0.0, hi=0.4, unit="m", step=0.005)
    max_width: float = param(0.35, lo=0.0, hi=0.6, unit="m", step=0.01)
    swing_s: float = param(0.3, lo=0.05, hi=1.5, unit="s", step=0.01)
    clearance: float = param(0.04, lo=0.0, hi=0.2, unit="m", step=0.005)
    apex: float = param(0.5, lo=0.1, hi=0.9, step=0.05)
    press: float = param(0.005, lo=0.0, hi=0.05, unit="m", step=0.001)
    k_spring: float = param(4000.0, lo=0.0, unit="N/m", slider=(0.0, 10000.0), step=50.0)
    k_damper: float = param(120.0, lo=0.0, unit="N s/m", slider=(0.0, 400.0), step=1.0)
    k_rot: float = param(150.0, lo=0.0, unit="N m/rad", slider=(0.0, 400.0), step=1.0)
    k_rot_damper: float = param(3.0, lo=0.0, unit="N m s/rad", slider=(0.0, 10.0), step=0.1)
    max_force: float = param(300.0, lo=0.0, unit="N", slider=(0.0, 600.0), step=5.0)
    replan: float = param(0.5, lo=0.0, hi=1.0, step=0.05)
    land_height: float = param(0.01, lo=0.0, hi=0.05, unit="m", step=0.001)
    land_after: float = param(0.5, lo=0.0, hi=1.0, step=0.05)
    land_tilt: float = param(10.0, lo=0.0, hi=45.0, unit="deg", step=0.5)
    land_timeout: float = param(0.3, lo=0.0, hi=2.0, unit="s", step=0.01)
    cooldown: float = param(0.2, lo=0.0, hi=2.0, unit="s", step=0.01)
    k_joint: float = param(0.0, lo=0.0, unit="N m/rad", slider=(0.0, 600.0), step=5.0)
    k_joint_damper: float = param(6.0, lo=0.0, unit="N m s/rad", slider=(0.0, 30.0), step=0.5)
    ik_iters: int = param(3, lo=1, hi=20)
    lookahead: float = param(0.0, lo=0.0, hi=0.3, unit="s", step=0.01)
    k_flat: float = param(0.0, lo=0.0, unit="N m/rad", slider=(0.0, 500.0), step=5.0)
    k_flat_damper: float = param(0.0, lo=0.0, unit="N m s/rad", slider=(0.0, 20.0), step=0.5)
    k_upright: float = param(0.0, lo=0.0, unit="N m/rad", slider=(0.0, 600.0), step=5.0)
    k_upright_damper: float = param(0.0, lo=0.0, unit="N m s/rad", slider=(0.0, 60.0), step=1.0)
    upright_s: float = param(1.0, lo=0.01, hi=5.0, unit="s", step=0.05)
    cop_margin: float = param(0.8, lo=0.0, hi=1.0, step=0.05)
    cop_double: bool = param(False, label="CoP limit in double support")
    # the stepping state (phase, swing foot, trajectory, steps taken), mutated in place
    memory: dict[str, Any] = runtime(_idle_memory)
    # each sole's rectangle in its site's frame (4 x 2) [m], from the MuJoCo model
    _rects: dict[str, np.ndarray] = runtime(dict, cache=True)
    _ankles: dict[str, tuple[int, ...]] = runtime(dict, cache=True)
    _kin: dict[str, Any] = runtime(dict, cache=True)
    _legs: dict[str, tuple[np.ndarray, np.ndarray]] = runtime(dict, cache=True)  # a pinocchio Data for the soles' poses

    # --- what others read -----------------------------------------------------------------
    @property
    def steps_taken(self) -> int:
        """Steps completed since the last reset."""
        return int(self.memory.get("steps", 0))

    @property
    def stepping(self) -> bool:
        return self.memory.get("phase") == "swing"

    def overlay(self) -> dict[str, Any]:
        """What a page draws on the floor (world x-y [m], copies): ``capture_point`` (2,) or
        None before the first tick, ``region`` (k x 2) the feet-in-place region (the support
        polygon shrunk by ``region_margin``; empty when it vanishes), ``footstep`` (2,) the
        planned sole centre while a step is chosen, else None, ``swing`` the swing sole's site
        or None, ``steps`` the steps taken."""
        mem = self.memory
        xi = mem.get("xi")
        hull = mem.get("hull")
        region = offset_polygon(hull, self.region_margin) if hull is not None else np.zeros((0, 2))
        swinging = mem.get("phase") == "swing"
        footstep = mem.get("footstep") if swinging else None
        return {
            "capture_point": None if xi is None else np.array(xi[:2], dtype=float),
            "region": np.array(region, dtype=float),
            "footstep": None if footstep is None else np.array(footstep, dtype=float),
            "swing": str(mem["swing"]) if swinging else None,
            "steps": int(mem.get("steps", 0)),
        }

    def limits(self) -> StepLimits:
        return StepLimits(self.step_margin, self.max_step, self.min_width, self.max_width,
                          self.swing_s)  # fmt: skip

    def released_sites(self) -> tuple[str, ...]:
        if self.memory.get("phase") == "swing":
            return (str(self.memory["swing"]),)
        return ()

    def limit_total(self, state: RobotState, tau_total: np.ndarray) -> np.ndarray:
        """While a foot swings, the stance sole's ankle torques clipped to ``cop_margin`` of
        what the sole can push with the robot's weight on it (:mod:`wbmc.sole_cop`). (Clipped
        in double support too, by the lever rule's shares, the ankles go limp under a push
        and the robot falls sooner: measured, 180 deg at 1.25x the limit.)"""
        from wbmc.sole_cop import ankle_joints, clip_to_sole, weight_shares

        if self.memory.get("phase") != "swing" and not self.cop_double:
            return tau_total  # in double support: Eqs. 2-3 as printed
        supports = [s for s in state.coman.soles if s in state.contacts]
        if not supports:
            return tau_total
        state = _full(state)
        shares = weight_shares(state, supports)
        out = tau_total
        for site in supports:
            joints = self._ankles.get(site)
            if joints is None:
                joints = self._ankles[site] = ankle_joints(state.coman, site)
            if self.k_flat > 0.0 or self.k_flat_damper > 0.0:
                out = self._flatten(state, out, site, joints)
            out = clip_to_sole(state, out, site, self._rect(state, site), joints,
                               self.cop_margin, shares[site])  # fmt: skip
        return out

    def _flatten(
        self, state: RobotState, tau: np.ndarray, site: str, joints: tuple[int, ...]
    ) -> np.ndarray:
        """A stance sole rolled onto an edge brought back flat by its ankle joints alone:
        ``tau_j += a_j . (k_flat log(R_flat R^T) - k_flat_damper w)``, ``a_j`` the joint's
        axis (its column of the sole's angular Jacobian), ``R_flat`` the sole's yaw alone."""
        placement = state.ws.data.oMf[state.ws.frame_id(site)]
        rot = placement.rotation
        yaw = math.atan2(rot[1, 0], rot[0, 0])
        c, sn = math.cos(yaw), math.sin(yaw)
        r_flat = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
        jac = state.frame_jacobian(site)
        cols = [6 + j for j in joints]
        omega = jac[3:] @ state.v
        moment = self.k_flat * pin.log3(r_flat @ rot.T) - self.k_flat_damper * omega
        out = np.array(tau, dtype=float, copy=True)
        out[list(joints)] += jac[3:, cols].T @ moment
        return out

    # --- geometry -------------------------------------------------------------------------
    def _rect(self, state: RobotState, site: str) -> np.ndarray:
        """The sole's box bottom (4 corners, x-y) in the site's frame [m]."""
        found = self._rects.get(site)
        if found is None:
            from wbmc.contacts import foot_geom

            mj = state.coman.mj
            g = mj.geom(foot_geom(mj, site))
            s = mj.site(site)
            if int(g.bodyid[0]) != int(s.bodyid[0]):
                raise ValueError(f"swing_foot: sole {site!r}: its geom is on another body")
            r_site = np.zeros(9)
            r_geom = np.zeros(9)
            import mujoco

            mujoco.mju_quat2Mat(r_site, s.quat)
            mujoco.mju_quat2Mat(r_geom, g.quat)
            r_site, r_geom = r_site.reshape(3, 3), r_geom.reshape(3, 3)
            hx, hy, _ = g.size
            local = np.array([[hx, hy, 0.0], [-hx, hy, 0.0], [-hx, -hy, 0.0], [hx, -hy, 0.0]])
            in_body = g.pos + local @ r_geom.T
            found = ((in_body - s.pos) @ r_site)[:, :2]
            self._rects[site] = found
        return found

    def soles(self, state: RobotState) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each sole's (centre, 4 corners) on the floor (x-y, world) [m]."""
        out = {}
        model = state.coman.pin
        data = self._kin.get("data")
        if data is None:
            data = self._kin["data"] = model.createData()
        pin.framesForwardKinematics(model, data, np.asarray(state.q))
        for site in state.coman.soles:
            placement = data.oMf[model.getFrameId(site)]
            rect = self._rect(state, site)
            rot = placement.rotation[:2, :2]
            corners = placement.translation[:2] + rect @ rot.T
            out[site] = (corners.mean(axis=0), corners)
        return out

    @staticmethod
    def sides(soles: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict[str, float]:
        """Each sole's side (+1 left, -1 right): left of the other along the soles' mean
        forward axis."""
        return sole_sides(soles)

    # --- the tick -------------------------------------------------------------------------
    def generalized_force(self, state: RobotState) -> np.ndarray:
        return np.zeros(state.nv)  # (torque() is the attractor's law)

    def torque(self, state: RobotState) -> np.ndarray:
        """The step's torques (n) [N m]: zero while the capture point is recoverable."""
        mem = self.memory
        if len(state.coman.soles) != 2:
            return np.zeros(state.n)
        t = float(state.time)
        mass = float(state.coman.total_mass)
        com = np.asarray(state.com_world, dtype=float)
        xi = capture_point(com, np.asarray(state.hg[:3]) / mass)
        xi_last, t_last = mem.get("xi"), float(mem.get("t_xi", -math.inf))
        rate = (xi - xi_last) / (t - t_last) if xi_last is not None and t > t_last else 0.0 * xi
        mem["xi"], mem["t_xi"] = xi, t
        # the capture point ``lookahead`` ahead on its present velocity: a push still acting
        # moves it faster than the LIP does (and rolls the feet before it leaves the region)
        xi_ahead = xi + self.lookahead * rate if t - t_last < 0.01 else xi
        soles = self.soles(state)
        on_floor = [c for s, (_, c) in soles.items() if s in state.contacts]
        hull = convex_hull(np.vstack(on_floor)) if on_floor else np.zeros((0, 2))
        mem["hull"] = hull
        if mem["phase"] == "idle":
            if t - float(mem["t_land"]) < self.upright_s and self.k_upright > 0.0:
                return self._upright(_full(state), t - float(mem["t_land"]))  # after a step
            if len(hull) < 3 or in_recoverable_region(xi_ahead, hull, self.region_margin):
                return np.zeros(state.n)
            if t - float(mem["t_land"]) < self.cooldown:
                return np.zeros(state.n)
            self._start_step(state, xi, soles, t)
            return np.zeros(state.n)  # released from the next tick
        return self._swing(state, xi, soles, t)

    def _start_step(self, state: RobotState, xi: np.ndarray, soles: dict, t: float) -> None:
        state = _full(state)
        choice = choose_step(xi, omega_of(float(state.com_world[2])), soles, self.sides(soles),
                             tuple(state.touching), self.limits())  # fmt: skip
        placement = state.ws.data.oMf[state.ws.frame_id(choice.swing)]
        yaw = math.atan2(placement.rotation[1, 0], placement.rotation[0, 0])
        mem = self.memory
        mem.update(
            phase="swing", swing=choice.swing, stance=choice.stance, t0=t,
            x0=placement.translation.copy(), yaw=yaw, xi_td=choice.xi_at_touchdown.copy(),
            start_xy=soles[choice.swing][0].copy(),
            base_rot=state.ws.data.oMi[1].rotation.copy(),
        )  # fmt: skip
        mem["target"] = self._site_target(state, choice.swing, choice.target_xy, yaw)
        mem["footstep"] = choice.target_xy.copy()

    def _site_target(self, state: RobotState, site: str, centre_xy: np.ndarray, yaw: float):
        """Where the site goes for the sole's centre to land on ``centre_xy`` (z: -press)."""
        rect = self._rect(state, site)
        c, s = math.cos(yaw), math.sin(yaw)
        offset = np.array([[c, -s], [s, c]]) @ rect.mean(axis=0)
        xy = np.asarray(centre_xy, dtype=float) - offset
        return np.array([xy[0], xy[1], -self.press])

    def _swing(self, state: RobotState, xi: np.ndarray, soles: dict, t: float) -> np.ndarray:
        state = _full(state)
        mem = self.memory
        site = str(mem["swing"])
        elapsed = t - float(mem["t0"])
        s = elapsed / self.swing_s
        if s < self.replan:  # the footstep follows the capture point for a while
            choice = choose_step(xi, omega_of(float(state.com_world[2])), soles,
                                 self.sides(soles), tuple(state.touching), self.limits(),
                                 remaining_s=self.swing_s - elapsed, swing=site,
                                 start_xy=mem.get("start_xy"))  # fmt: skip
            mem["target"] = self._site_target(state, site, choice.target_xy, float(mem["yaw"]))
            mem["footstep"] = choice.target_xy.copy()
            mem["xi_td"] = choice.xi_at_touchdown.copy()
        placement = state.ws.data.oMf[state.ws.frame_id(site)]
        height = float(placement.translation[2])
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(placement.rotation[2, 2])))))
        landed = s >= self.land_after and height <= self.land_height and tilt <= self.land_tilt
        if landed or elapsed >= self.swing_s + self.land_timeout:
            mem.update(phase="idle", t_land=t, steps=int(mem["steps"]) + 1)
            return np.zeros(state.n)
        if site in state.contacts:
            return np.zeros(state.n)  # still a support this tick: the sole is held
        x_ref, xd_ref = self._reference(np.asarray(mem["x0"]), np.asarray(mem["target"]), s)
        yaw = float(mem["yaw"])
        c, sn = math.cos(yaw), math.sin(yaw)
        r_ref = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
        upright = self._upright(state, None) if self.k_upright > 0.0 else 0.0
        if self.k_joint > 0.0:
            return upright + self._joint_swing(state, site, pin.SE3(r_ref, x_ref), xd_ref, t)
        jac = state.frame_jacobian(site)
        vel = jac @ state.v
        force = self.k_spring * (x_ref - placement.translation) + self.k_damper * (xd_ref - vel[:3])
        moment = self.k_rot * pin.log3(r_ref @ placement.rotation.T) - self.k_rot_damper * vel[3:]
        norm = float(np.linalg.norm(force))
        if self.max_force > 0 and norm > self.max_force:
            scale = self.max_force / norm
            force = force * scale
            moment = moment * scale
        return upright + state.project(jac.T @ np.concatenate([force, moment]))

    def _upright(self, state: RobotState, since_land: float | None) -> np.ndarray:
        """The base held at its orientation when the step began, a moment on it (Eq. 16's
        form with no force, ``tau = P f``): ``M = k_upright log(R_0 R^T) - k_upright_damper w``;
        after touchdown faded to zero over ``upright_s``."""
        r0 = self.memory.get("base_rot")
        if r0 is None:
            return np.zeros(state.n)
        rot = state.ws.data.oMi[1].rotation
        omega_world = rot @ np.asarray(state.v[3:6])
        moment = self.k_upright * pin.log3(np.asarray(r0) @ rot.T)
        moment -= self.k_upright_damper * omega_world
        if since_land is not None:
            moment *= max(0.0, 1.0 - since_land / self.upright_s)
        f = np.zeros(state.nv)
        f[3:6] = rot.T @ moment  # a pure moment on the free flyer (its angular velocity: local)
        return state.project(f)

    def link_zone(self, jlim: Any) -> None:  # noqa: ANN401 - a JointLimits or None
        """The JLim whose zone the swing posture respects (:func:`link_joint_limits`)."""
        self._kin["jlim"] = jlim

    def _zone(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """The joint range the swing posture keeps to [rad]: inside the linked JLim's
        thresholds while it is on (the posture does not push into its zone), else the limits."""
        coman = state.coman
        jlim = self._kin.get("jlim")
        if jlim is not None and jlim.enabled and jlim.weight != 0.0:
            lo, hi = jlim.zone_bounds(coman)
            return np.maximum(lo, coman.q_lower), np.minimum(hi, coman.q_upper)
        return coman.q_lower, coman.q_upper

    def _leg(self, state: RobotState, site: str) -> tuple[np.ndarray, np.ndarray]:
        """The swing leg's joints: (indices into the actuated joints, pinocchio q indices)."""
        found = self._legs.get(site)
        if found is None:
            model = state.coman.pin
            joint = model.frames[model.getFrameId(site)].parentJoint
            idx, idx_q = [], []
            while joint > 0 and model.joints[joint].idx_v >= 6:
                idx.append(model.joints[joint].idx_v - 6)
                idx_q.append(model.joints[joint].idx_q)
                joint = model.parents[joint]
            found = self._legs[site] = (np.array(idx[::-1]), np.array(idx_q[::-1]))
        return found

    def _joint_swing(
        self, state: RobotState, site: str, pose_ref: pin.SE3, xd_ref: np.ndarray, t: float
    ) -> np.ndarray:
        """The swing leg's joints attracted to the posture that puts the sole on the reference
        pose (a few damped least-squares steps of IK with the rest of the robot where it is):
        ``tau_leg = k_joint (q_ik - q) + k_joint_damper (qd_ik - qd)``, ``qd_ik`` from the
        reference's velocity through the leg's Jacobian."""
        model = state.coman.pin
        data = self._kin.get("ik")
        if data is None:
            data = self._kin["ik"] = model.createData()
        idx, idx_q = self._leg(state, site)
        cols = idx + 6
        fid = model.getFrameId(site)
        q = np.array(state.q, dtype=float, copy=True)
        for _ in range(self.ik_iters):  # the sole's position (its orientation: below)
            pin.framesForwardKinematics(model, data, q)
            err = pose_ref.translation - data.oMf[fid].translation
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            jl = jac[:3, cols]
            dq = jl.T @ np.linalg.solve(jl @ jl.T + 1e-4 * np.eye(3), err)  # least norm
            q[idx_q] += dq
        lower, upper = self._zone(state)
        q_ik = np.clip(q[idx_q], lower[idx], upper[idx])
        jac_w = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3, cols]
        qd_ik = np.linalg.lstsq(jac_w, xd_ref, rcond=1e-3)[0]
        tau = np.zeros(state.n)
        q_now = np.asarray(state.q_joints)[idx]
        v_now = np.asarray(state.v_joints)[idx]
        tau[idx] = self.k_joint * (q_ik - q_now) + self.k_joint_damper * (qd_ik - v_now)
        self.memory["q_ik"] = q_ik
        # the sole kept flat (its yaw at lift-off) as the task-space swing does
        placement = state.ws.data.oMf[state.ws.frame_id(site)]
        jac_s = state.frame_jacobian(site)
        omega = jac_s[3:] @ state.v
        moment = self.k_rot * pin.log3(pose_ref.rotation @ placement.rotation.T)
        moment -= self.k_rot_damper * omega
        return tau + state.project(jac_s[3:].T @ moment)

    def _reference(self, x0: np.ndarray, x1: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
        """The swing trajectory at phase s: position [m] and velocity [m/s]."""
        T = self.swing_s  # noqa: N806
        if s >= 1.0:
            return x1.copy(), np.zeros(3)
        s = max(0.0, s)
        b = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
        bd = 30.0 * s * s * (1.0 - s) ** 2 / T
        x = x0 + (x1 - x0) * b
        xd = (x1 - x0) * bd
        # the clearance: a parabola up to the apex (at ``apex`` of the swing), one down after
        a = self.apex
        w = a if s < a else 1.0 - a
        r = (s - a) / w
        x[2] = x0[2] + (x1[2] - x0[2]) * s + self.clearance * (1.0 - r * r)
        xd[2] = ((x1[2] - x0[2]) - 2.0 * self.clearance * r / w) / T
        return x, xd
