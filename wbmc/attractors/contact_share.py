"""ContactShare: the feet's contact forces kept inside their friction cones, shared by load.

Eq. 3 (``tau_GC = P h``) and every projected attractor (``tau = P f``) pick the smallest torque;
the contact forces it implies are whatever that torque needs, with no friction cone. On point
feet they include an internal squeeze (Go2 on its keyframe: each foot 8 N sideways for 37 N
down, 57 % of its cone on friction 0.4) and, under a push, a tangential share unrelated to the
load (Go2 pushed backward: its unloaded front feet at their cone while the rear ones use 70 %,
the front feet slide).

After the sum of Eq. 1 (:meth:`limit_total`) this attractor takes the feet's forces under the
total torque, ``lambda`` (world axes, 3 per touching point foot), and moves them to

    lambda_W = argmin sum_i |t_i|^2 / (mu_i n_i) + normal_weight |n_i - n_i(lambda)|^2 / n_bar
               s.t.  Jb^T lambda_W = Jb^T lambda

(``t_i``, ``n_i``: foot i's tangential and normal force; ``mu_i`` its geom's friction from
MuJoCo's compiled model; ``n_bar`` the mean load; ``Jb`` the base columns of the feet's
world-aligned Jacobians): the same base wrench, each foot's tangential force in proportion to
its ``mu N``, the normal forces kept. With the feet held, ``delta = lambda_W - lambda`` is an
internal force (``Jb^T delta = 0``) and ``tau_c = -Jj^T delta`` gives ``S^T tau_c + Jc^T delta =
0``: it changes the contact forces and no acceleration. With ``cone_fraction`` > 0 each foot's
tangential force is then capped to ``cone_fraction mu_i (n_i - load_margin n_bar)``, which
changes the net force too; the torque is then the one that makes that change in the rigid
contact model, ``dtau = -G^+ delta`` (:func:`force_map`), on the standing legs' joints.

``lambda``: the rigid contact model's, ``M qdd + b = S^T tau + Jc^T lambda``, ``Jc qdd + Jcdot v
= 0`` (:func:`rigid_contact_forces`); with ``measured`` the last tick's forces from the legs'
joint rows and the measured acceleration (:func:`joint_row_forces`: a push on the trunk, which
the model does not know, is in them) plus the rigid model's change for this tick's torque.
Robots on soles (6D contacts) are left alone. Its C++ twin: cpp/attractors/contact_share.hpp
(the same operations; the least squares by the pseudo-inverse at the same ``rcond``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from wbmc.attractors.base import Attractor, param, runtime
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.robot_size import RobotSize

MIN_LOAD_FRACTION = 0.05  # a foot's load in the weights at least this x the mean [1]


def least_cost_forces(
    a: np.ndarray, wrench: np.ndarray, w_diag: np.ndarray, ref: np.ndarray
) -> np.ndarray:
    """``argmin (lambda - ref)^T W (lambda - ref)  s.t.  A lambda = wrench``, W diagonal
    (``w_diag``): ``lambda = ref + W^-1 A^T (A W^-1 A^T)^+ (wrench - A ref)`` (a
    pseudo-inverse: two point feet cannot hold a moment about the line through them, A then
    has rank 5)."""
    aw = a / w_diag
    return ref + aw.T @ np.linalg.lstsq(aw @ a.T, wrench - a @ ref, rcond=1e-10)[0]


def velocity_terms(state: RobotState) -> np.ndarray:
    """``b = C(q, v) v + h`` (nv): the controller's ``h`` (gravity plus known forces) with the
    velocity terms. Leaves ``data.a`` the acceleration at ``qdd = 0`` (the feet's drift):
    ``nonLinearEffects`` does not set it, and the attractors' derivatives before this one
    leave other values there (8.5 m/s^2 off on Go2 standing, when it was read as it was)."""
    model, data = state.robot.pin, state.ws.data
    gravity = pin.computeGeneralizedGravity(model, data, state.q).copy()
    b = state.h + pin.nonLinearEffects(model, data, state.q, state.v) - gravity
    pin.forwardKinematics(model, data, state.q, state.v, np.zeros(model.nv))
    return b


def rigid_contact_forces(
    state: RobotState, sites: tuple[str, ...], jc: np.ndarray, tau: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """The contact forces (3k) [N] of the world-aligned point rows ``jc`` (3k x nv) under joint
    torque ``tau`` [N m], contacts rigid: ``lambda = (Jc M^-1 Jc^T)^-1 (Jc M^-1 (b - S^T tau) -
    Jcdot v)``, ``b`` from :func:`velocity_terms` (called just before: its drift)."""
    model, data = state.robot.pin, state.ws.data
    drift = np.concatenate(
        [
            pin.getFrameClassicalAcceleration(
                model, data, state.ws.frame_id(s), pin.LOCAL_WORLD_ALIGNED
            ).linear
            for s in sites
        ]
    )
    rhs = b.copy()
    rhs[6:] -= tau
    m_inv_jt = np.linalg.solve(state.mass_matrix, jc.T)
    return np.linalg.solve(jc @ m_inv_jt, m_inv_jt.T @ rhs - drift)


def force_map(state: RobotState, jc: np.ndarray) -> np.ndarray:
    """``G`` (3k x n): a joint torque change ``dtau`` changes the rigid contact forces by
    ``-G dtau``, ``G = (Jc M^-1 Jc^T)^-1 Jc M^-1 S^T``."""
    m_inv_jt = np.linalg.solve(state.mass_matrix, jc.T)
    return np.linalg.solve(jc @ m_inv_jt, m_inv_jt[6:].T)


def joint_row_forces(
    state: RobotState, jc: np.ndarray, qdd: np.ndarray, b: np.ndarray, tau: np.ndarray
) -> np.ndarray:
    """The contact forces (3k) [N] the legs' joint rows of the dynamics give for a measured
    acceleration: ``Jj^T lambda = M_j qdd + b_j - tau`` (least squares; one 3-dof leg per point
    foot: square). A push on the trunk enters only the base rows: it is measured too."""
    rhs = state.mass_matrix[6:] @ qdd + b[6:] - tau
    return np.linalg.lstsq(jc[:, 6:].T, rhs, rcond=1e-10)[0]


def clip_to_cones(lam: np.ndarray, mu: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Each foot's tangential force (world x, y of ``lam``, 3k) scaled down to ``mu`` (k)
    times its normal force less ``margin`` [N] (none for a foot that pulls)."""
    out = lam.copy()
    t = np.hypot(lam[0::3], lam[1::3])
    cap = mu * np.maximum(lam[2::3] - margin, 0.0)
    scale = np.where(t > cap, cap / np.maximum(t, 1e-12), 1.0)
    out[0::3] *= scale
    out[1::3] *= scale
    return out


@dataclass
class ContactShare(Attractor):
    """Attributes:
    normal_weight: the cost of changing a normal force relative to a tangential one [1].
    cone_fraction: the part of each friction cone the feet may use; 0 = no cap, the
        tangential forces only shared (an internal force, no change of the net force).
    load_margin: the cap's load discount, x the mean load [1] (a nearly unloaded foot gets no
        tangential force).
    measured: the forces measured on the last tick (else the rigid model's alone).
    """

    kind: ClassVar[str] = "contact_share"
    label: ClassVar[str] = "ContactShare: the feet's forces by their friction cones"
    short: ClassVar[str] = "ContactShare"
    requires_feet: ClassVar[bool] = True
    requires_points: ClassVar[bool] = True
    in_init_scene: ClassVar[bool] = True  # on, for a robot on point feet
    init_comment: ClassVar[str] = "the feet's forces inside their friction cones"
    reads_compiled_state: ClassVar[bool] = True  # idle in torque(); limit_total asks for all
    equation: ClassVar[str] = (
        "lambda_W = argmin |t|^2/(mu n) s.t. Jb^T lambda_W = Jb^T lambda, capped to the cones;"
        "  tau_c = -G^+ (lambda_W - lambda)"
    )
    summary: ClassVar[str] = (
        "Shares the sideways force of the feet by their load, so none slides before the others."
    )
    color: ClassVar[str] = "#17becf"
    order: ClassVar[float] = 7.0
    enabled: bool = param(False, label="enabled")
    normal_weight: float = param(10.0, lo=0.0, lo_open=True, slider=(0.01, 100.0), log=True)
    cone_fraction: float = param(0.75, lo=0.0, hi=1.0, slider=(0.0, 1.0), step=0.05)
    load_margin: float = param(0.25, lo=0.0, hi=1.0, slider=(0.0, 1.0), step=0.05)
    measured: bool = param(True)
    # the last tick's velocity, applied torque, time and feet (the measured forces' inputs)
    memory: dict[str, Any] = runtime(dict)

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """On, at its defaults (every parameter is a ratio: nothing to scale)."""
        return {"enabled": True}

    compiled_reads_time: ClassVar[bool] = True  # (the measured forces' finite difference)

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/contact_share.hpp: [normal_weight, cone_fraction, load_margin,
        measured, k, the point feet's sites (k), their friction (k), the torque limits (n)]."""
        model = robot.robot
        points = model.contact_points
        feet = [s for s in model.contact_sites if s in model.point_contacts]
        mu = [float(model.mj.geom_friction[points[s].geoms[0], 0]) for s in feet]
        head = [self.normal_weight, self.cone_fraction, self.load_margin, float(self.measured)]
        sites = [robot.site_index(s) for s in feet]
        return np.array([*head, len(feet), *sites, *mu, *model.tau_limit], dtype=float)

    def generalized_force(self, state: RobotState) -> np.ndarray:
        return np.zeros(state.nv)  # it only redistributes the total's forces (limit_total)

    def torque(self, state: Any) -> np.ndarray:  # noqa: ANN401 - RobotState or compiled one
        return np.zeros(state.robot.n)

    def friction(self, state: RobotState, sites: tuple[str, ...]) -> np.ndarray:
        """Each foot's friction coefficient (k) [1], MuJoCo's compiled geom friction."""
        mj = state.robot.mj
        points = state.robot.contact_points
        return np.array([float(mj.geom_friction[points[s].geoms[0], 0]) for s in sites])

    def internal_forces(
        self, state: RobotState, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(``delta`` (3k) [N] world axes, ``lambda`` (3k) [N], ``Jc`` (3k x nv)) for total
        torque ``tau``; None unless every support is a point foot (two or more)."""
        points = state.robot.point_contacts
        if any(s not in points for s in state.contacts):
            return None
        sites = tuple(s for s in state.contacts if s in state.touching)
        if len(sites) < 2:
            return None
        jc = np.vstack([state.frame_jacobian(s)[:3] for s in sites])
        b = velocity_terms(state)
        lam = rigid_contact_forces(state, sites, jc, tau, b)
        if self.measured:
            lam = self.measured_forces(state, sites, jc, tau, b, lam)
        k = len(sites)
        normal = lam[2::3]
        n_bar = max(float(normal.mean()), 1e-6)
        load = np.maximum(normal, MIN_LOAD_FRACTION * n_bar)
        mu = self.friction(state, sites)
        w_diag = np.empty(3 * k)
        w_diag[0::3] = w_diag[1::3] = 1.0 / (mu * load)
        w_diag[2::3] = self.normal_weight / n_bar
        ref = np.zeros(3 * k)
        ref[2::3] = normal
        jb_t = jc[:, :6].T
        lam_w = least_cost_forces(jb_t, jb_t @ lam, w_diag, ref)
        if self.cone_fraction > 0:
            lam_w = clip_to_cones(lam_w, self.cone_fraction * mu, self.load_margin * n_bar)
        return lam_w - lam, lam, jc

    def measured_forces(
        self,
        state: RobotState,
        sites: tuple[str, ...],
        jc: np.ndarray,
        tau: np.ndarray,
        b: np.ndarray,
        lam_rigid: np.ndarray,
    ) -> np.ndarray:
        """The feet's forces (3k) [N] under ``tau``: the last tick's, measured
        (:func:`joint_row_forces`, ``qdd`` the velocity's finite difference, ``tau_prev`` the
        torque applied), plus the rigid model's change for the torque change, ``-G (tau -
        tau_prev)``; the rigid model's ``lam_rigid`` when the last tick is not known or stood
        on other feet."""
        mem = self.memory
        dt = state.time - float(mem.get("t", -np.inf))
        known = mem.get("sites") == sites and 0.0 < dt < 0.1 and "tau" in mem
        v_prev = mem.get("v")
        mem.update(sites=sites, t=state.time, v=state.v.copy())
        if not known or v_prev is None:
            return lam_rigid
        qdd = (state.v - v_prev) / dt
        lam_meas = joint_row_forces(state, jc, qdd, b, mem["tau"])
        return lam_meas - force_map(state, jc) @ (tau - mem["tau"])

    def limit_total(self, state: Any, tau_total: np.ndarray) -> np.ndarray:  # noqa: ANN401
        """The total plus the torque that moves the feet's forces to ``lambda_W`` (see the
        module docstring); the total itself unless every support is a point foot."""
        points = state.robot.point_contacts
        if len(state.contacts) < 2 or any(s not in points for s in state.contacts):
            self.memory.clear()
            return tau_total
        full = state.full() if getattr(type(state), "full", None) is not None else state
        found = self.internal_forces(full, tau_total)
        if found is None:
            self.memory.pop("tau", None)
            return tau_total
        delta, _, jc = found
        if self.cone_fraction > 0:  # the net force may change: the torque of the change,
            # on the standing legs' joints only (a lifted leg is FootLanding's)
            legs = np.flatnonzero(np.abs(jc[:, 6:]).max(axis=0) > 0.0)
            dtau = np.zeros(full.n)
            g_legs = force_map(full, jc)[:, legs]
            dtau[legs] = -np.linalg.lstsq(g_legs, delta, rcond=1e-10)[0]
        else:
            dtau = -jc[:, 6:].T @ delta
        out = tau_total + self.weight * dtau
        limit = full.robot.tau_limit
        self.memory["tau"] = np.clip(out, -limit, limit)  # what the motors get
        return out
