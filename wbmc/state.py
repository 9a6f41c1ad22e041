"""One tick's kinematics and dynamics of a robot, computed once and shared by every attractor."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from wbmc.gravity import (
    ContactProjection,
    GcMethod,
    gravity_compensation,
    projector,
    projector_eq3,
    projector_eq3_basis,
)
from wbmc.model import Robot


class Workspace:
    """A pinocchio Data and frame ids for one thread's ticks (not thread-safe: one per loop)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.data = robot.pin.createData()
        self.frame_ids = {
            f.name: i for i, f in enumerate(robot.pin.frames) if f.type == pin.FrameType.OP_FRAME
        }
        self.lower_idx = np.tril_indices(robot.nv, -1)
        for name in robot.contact_sites:
            if name not in self.frame_ids:
                raise ValueError(f"model has no frame {name!r}")

    def frame_id(self, name: str) -> int:
        try:
            return self.frame_ids[name]
        except KeyError:
            raise ValueError(
                f"unknown site {name!r}; the model's sites are {sorted(self.frame_ids)}"
            ) from None


def _gravity_jacobian(robot: Robot, contacts: Sequence[str], jc: np.ndarray) -> np.ndarray | None:
    """The contact rows the gravity compensation loads when two or more supports are line
    soles (:mod:`wbmc.line_soles`): their free force rows (H1's: sideways) replaced by their
    sum, so the soles may push sideways together (holding the base) but not squeeze the floor
    against each other; None otherwise (all of ``jc``)."""
    if len(robot.line_soles) < 2:
        return None
    free, start = [], 0
    for c in contacts:
        rows = robot.contact_row_index(c)
        line = robot.line_soles.get(c)
        if line is not None:
            free.append(start + rows.index(line[1]))
        start += len(rows)
    if len(free) < 2:
        return None
    kept = np.delete(jc, free, axis=0)
    return np.vstack([kept, jc[free].sum(axis=0, keepdims=True) / np.sqrt(len(free))])


@dataclass
class RobotState:
    """Robot state and the dynamics terms of one control tick (pinocchio coordinates).

    Attributes:
        q, v: configuration (nq) and velocity (nv); v's base part in the root body's frame.
        contacts: the sites the controller treats as supports (a robot's feet, e.g. its soles).
        touching: the sites pressing on the floor this tick (a subset of, or equal to, contacts).
        mass_matrix: M(q) (nv x nv).
        h: the generalized force gravity compensation cancels: g(q) + h_ext (nv).
        jc: stacked 6D contact Jacobians, LOCAL sole frames (6k x nv).
        p: contact-consistent projection P (n x nv), Eq. 2/3.
        p_attractors: the projection applied to attractors: P, or with locked joints the
            projection that also keeps them still.
        tau_gc: gravity compensation torques P h (n) [N m].
        ag: centroidal momentum matrix A_g (6 x nv): rows 0-2 linear, 3-5 angular about the CoM,
            world axes.
        hg: centroidal momentum A_g v (6): [kg m/s], [kg m^2/s].
        com_world: centre of mass [m].
        time: simulation time [s].
    """

    robot: Robot
    ws: Workspace
    q: np.ndarray
    v: np.ndarray
    contacts: tuple[str, ...]
    mass_matrix: np.ndarray
    h: np.ndarray
    jc: np.ndarray
    p: np.ndarray
    p_attractors: np.ndarray
    tau_gc: np.ndarray
    ag: np.ndarray
    hg: np.ndarray
    com_world: np.ndarray
    gc_method: str = "eq3"
    time: float = 0.0
    touching: tuple[str, ...] = ()
    _solver: ContactProjection | None = field(default=None, repr=False)
    _no_solver: bool = field(default=False, repr=False)  # (the contacts do not hold the base)
    _frame_cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def compute(
        cls,
        ws: Workspace,
        q: np.ndarray,
        v: np.ndarray,
        contacts: Sequence[str] | None = None,
        h_ext: np.ndarray | None = None,
        gc_method: GcMethod = "eq3",
        time: float = 0.0,
        locked: np.ndarray | None = None,
        touching: Sequence[str] | None = None,
        external: Sequence[tuple[str, np.ndarray]] = (),
    ) -> RobotState:
        """Run pinocchio once for (q, v) and derive every term the attractors need.

        ``external``: known external forces, (site, force [N] in world axes): the disturbance
        ``h`` then includes ``-J_site^T F`` (Eq. 4's "gravity plus external forces"), so the
        gravity compensation compensates them and MinEff's effort counts them.

        ``locked`` (bool, n) marks joints held rigid by another controller (a position loop):
        the attractors are then projected onto the motions that keep the contacts AND the
        locked joints (their rows of S are appended to Jc), so the joints under WBMC get the
        torque that acts on their own motions as the attractor's generalized force would.
        Gravity compensation always uses the contacts alone.

        ``contacts``: None is the robot's ``contact_sites``. ``touching``: the feet pressing on
        the floor right now (default: ``contacts``); the controller's ``contacts`` may keep a
        briefly lifted sole (see :class:`wbmc.contacts.SoleContacts`).
        """
        model, data = ws.robot.pin, ws.data
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        pin.computeAllTerms(model, data, q, v)  # M, J, com, Ag, hg, kinematics
        pin.updateFramePlacements(model, data)
        mass_matrix = data.M.copy()  # pinocchio fills the upper triangle
        mass_matrix[ws.lower_idx] = mass_matrix.T[ws.lower_idx]
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        h = g if h_ext is None else g + h_ext
        for site, force in external:  # M vdot + h = S^T tau + Jc^T lambda + J^T F
            j = pin.getFrameJacobian(model, data, ws.frame_id(site), pin.LOCAL_WORLD_ALIGNED)
            h = h - j[:3].T @ np.asarray(force, dtype=float)
        contacts = ws.robot.contact_sites if contacts is None else tuple(contacts)
        shared = len(contacts) > 1  # a line sole alone is a full sole (wbmc.line_soles)
        rows = [ws.robot.contact_rows(c, shared) for c in contacts]  # 6 a sole, 3 a point
        jc = np.empty((sum(rows), model.nv))
        start = 0
        for c, k in zip(contacts, rows, strict=True):
            j6 = pin.getFrameJacobian(model, data, ws.frame_id(c), pin.LOCAL)
            if k == 6:
                jc[start : start + k] = j6
            else:  # a point's velocity: the linear rows; a line sole: all but its free row
                jc[start : start + k] = j6[list(ws.robot.contact_row_index(c, shared))]
            start += k
        solver = None
        if gc_method == "eq3" and contacts:
            try:  # Eq. 3, also the gradient's solver
                solver = ContactProjection(jc, ws.robot.n)
            except np.linalg.LinAlgError:  # a lone point foot cannot hold the base
                solver = None
        if solver is not None:
            p = solver.p
        else:
            p = projector(jc, ws.robot.n, gc_method)
        p_attractors = p
        tau_gc = gravity_compensation(p, h)
        jc_gc = _gravity_jacobian(ws.robot, contacts, jc)
        if jc_gc is not None:  # line soles: no sideways squeeze asked of them
            tau_gc = gravity_compensation(projector_eq3(jc_gc, ws.robot.n), h)
        if locked is not None and np.any(locked):
            # motions that keep the contacts with the locked joints still: the locked columns
            # drop out of Jc, leaving the base and the free joints
            free = np.flatnonzero(~np.asarray(locked, dtype=bool))
            keep = np.concatenate([np.arange(6), 6 + free])
            p_free = projector_eq3_basis(jc[:, keep], free.size)
            p_attractors = np.zeros((ws.robot.n, model.nv))
            p_attractors[np.ix_(free, keep)] = p_free
        return cls(
            robot=ws.robot,
            ws=ws,
            q=q,
            v=v,
            contacts=contacts,
            mass_matrix=mass_matrix,
            h=h,
            jc=jc,
            p=p,
            p_attractors=p_attractors,
            tau_gc=tau_gc,
            ag=data.Ag.copy(),
            hg=np.concatenate([data.hg.linear, data.hg.angular]),
            com_world=data.com[0].copy(),
            gc_method=gc_method,
            time=time,
            _solver=solver,
            _no_solver=gc_method == "eq3" and bool(contacts) and solver is None,
            touching=contacts if touching is None else tuple(touching),
        )

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def nv(self) -> int:
        return self.robot.nv

    @property
    def q_joints(self) -> np.ndarray:
        return self.q[7:]

    @property
    def v_joints(self) -> np.ndarray:
        return self.v[6:]

    @property
    def solver(self) -> ContactProjection | None:
        """The contact KKT solver of Eq. 3 (None in flight, or on contacts that do not hold the
        base: a lone point foot, whose P is the basis form's), built at most once per tick."""
        if self._solver is None and self.contacts and not self._no_solver:
            try:
                self._solver = ContactProjection(self.jc, self.n)
            except np.linalg.LinAlgError:
                self._no_solver = True
        return self._solver

    def project(self, f: np.ndarray) -> np.ndarray:
        """Joint torques ``P f`` acting on contact-consistent motions as generalized force f."""
        return self.p_attractors @ f

    def frame_position(self, site: str) -> np.ndarray:
        """World position [m] of a site's frame."""
        return self.ws.data.oMf[self.ws.frame_id(site)].translation.copy()

    def frame_jacobian(self, site: str) -> np.ndarray:
        """6 x nv Jacobian of a site, LOCAL_WORLD_ALIGNED (linear rows: d x_world / dt)."""
        key = ("J", site)
        if key not in self._frame_cache:
            self._frame_cache[key] = pin.getFrameJacobian(
                self.robot.pin, self.ws.data, self.ws.frame_id(site), pin.LOCAL_WORLD_ALIGNED
            )
        return self._frame_cache[key]

    def frame_velocity(self, site: str) -> np.ndarray:
        """6D velocity of a site (linear [m/s] then angular [rad/s]), world-aligned axes."""
        return self.frame_jacobian(site) @ self.v
