"""The robot effort E = tau_GC^T W tau_GC (Eq. 4) and its exact gradient (Eq. 5).

E depends on q through h(q) and through the projection P(q) (via Jc(q)). The gradient is the
adjoint of the contact KKT system (solved by :class:`wbmc.gravity.ContactProjection`): with
``K x = r``, ``x = [mu; lambda]``, ``r = [h; 0]`` and ``y = K^-1 [2 S^T W tau; 0]``:

    dE/dq_k = y_mu . dh/dq_k - lambda . (dJc/dq_k) y_mu - y_lambda . (dJc/dq_k) mu

``a . (dJc/dq_k) b`` is the derivative of the sole velocity ``Jc(q) b`` contracted with a,
from pinocchio's kinematic derivatives. All derivatives are in the tangent space of q (the
same as finite differences along ``pin.integrate(q, eps e_k)``), size nv. The part of h that
comes from known external forces is treated as constant in q.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from wbmc.state import RobotState


def effort(state: RobotState, w_diag: np.ndarray | None = None) -> float:
    """``E = tau_GC^T W tau_GC`` (Eq. 4) [N^2 m^2], W diagonal (default identity)."""
    tau = state.tau_gc
    return float(tau @ tau) if w_diag is None else float(tau @ (w_diag * tau))


def _contact_velocity_derivative(state: RobotState, b: np.ndarray) -> np.ndarray:
    """d(Jc(q) b)/dq (rows of Jc x nv): derivative of the stacked LOCAL contact velocities for
    velocity b (a sole's 6D twist, a point foot's linear velocity)."""
    model, data = state.robot.pin, state.ws.data
    pin.computeForwardKinematicsDerivatives(model, data, state.q, b, np.zeros(model.nv))
    ids = state.ws.frame_ids
    out = np.empty((state.jc.shape[0], model.nv))
    start = 0
    for c in state.contacts:
        rows = state.robot.contact_row_index(c, len(state.contacts) > 1)
        k = len(rows)
        dv_dq = pin.getFrameVelocityDerivatives(model, data, ids[c], pin.LOCAL)[0]
        out[start : start + k] = dv_dq[list(rows)]
        start += k
    return out


def effort_gradient(state: RobotState, w_diag: np.ndarray | None = None) -> np.ndarray:
    """``grad E`` (nv, tangent space) of Eq. 5, along every direction including the base."""
    model, data = state.robot.pin, state.ws.data
    n = state.n
    w = np.ones(n) if w_diag is None else np.asarray(w_diag, dtype=float)
    dh_dq = pin.computeGeneralizedGravityDerivatives(model, data, state.q)
    solver = state.solver
    if solver is None:  # flight: tau = S h, E = |h_j|_W^2
        return 2.0 * dh_dq[6:].T @ (w * state.h[6:])
    mu, lam = solver.solve(state.h)
    tau = mu[6:]
    y_mu, y_lam = solver.solve(np.concatenate([np.zeros(6), 2.0 * w * tau]))
    grad = dh_dq.T @ y_mu
    grad -= _contact_velocity_derivative(state, y_mu).T @ lam
    grad -= _contact_velocity_derivative(state, mu).T @ y_lam
    return grad
