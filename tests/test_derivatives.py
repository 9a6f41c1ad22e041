"""Every derivative the controller uses, against central finite differences.

Configuration derivatives are taken in the tangent space along ``pin.integrate(q, eps e_k)``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import CONTACT_SETS, random_posture, state_at

from wbmc.attractors import AngularMomentum, JointMomentum, LinearMomentum
from wbmc.effort import effort, effort_gradient
from wbmc.state import RobotState, Workspace

EPS_Q = 1e-6


@pytest.fixture(scope="module")
def ws(robot):
    return Workspace(robot)


def fd_gradient_q(ws, q, fun, eps=EPS_Q) -> np.ndarray:
    grad = np.zeros(ws.robot.nv)
    for k in range(ws.robot.nv):
        dq = np.zeros(ws.robot.nv)
        dq[k] = eps
        grad[k] = fun(pin.integrate(ws.robot.pin, q, dq)) - fun(pin.integrate(ws.robot.pin, q, -dq))
        grad[k] /= 2 * eps
    return grad


def fd_gradient_v(fun, v, eps=1e-6) -> np.ndarray:
    grad = np.zeros_like(v)
    for k in range(v.size):
        dv = np.zeros_like(v)
        dv[k] = eps
        grad[k] = (fun(v + dv) - fun(v - dv)) / (2 * eps)
    return grad


def rel(a, b) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-12))


@pytest.mark.parametrize("contacts", list(CONTACT_SETS))
@pytest.mark.parametrize("weighted", [False, True])
def test_effort_gradient_matches_finite_differences(ws, rng, contacts, weighted) -> None:
    w = rng.uniform(0.2, 3.0, 23) if weighted else None
    cset = CONTACT_SETS[contacts]
    for _ in range(3):
        q = random_posture(ws.robot, rng)
        analytic = effort_gradient(state_at(ws, q, contacts=cset), w)
        numeric = fd_gradient_q(ws, q, lambda qq: effort(state_at(ws, qq, contacts=cset), w))
        assert np.abs(numeric).max() > 1.0  # a real gradient
        assert rel(analytic, numeric) < 1e-4, (contacts, rel(analytic, numeric))


def test_effort_gradient_is_consistent_at_bent_knees(ws) -> None:
    """At the paper's start posture: the base pitch dominates, as the design note reports."""
    from helpers import keyframe_q

    q = keyframe_q(ws.robot, "bent_knees")
    analytic = effort_gradient(state_at(ws, q))
    numeric = fd_gradient_q(ws, q, lambda qq: effort(state_at(ws, qq)))
    assert rel(analytic, numeric) < 1e-4
    assert np.argmax(np.abs(analytic)) == 4  # base pitch (angular y of the Waist)


def test_site_jacobian_matches_finite_differences(ws, rng) -> None:
    q = random_posture(ws.robot, rng)
    s = state_at(ws, q)
    for site in ("r_wrist", "l_wrist", "l_sole", "torso"):
        jac = s.frame_jacobian(site)[:3]
        numeric = np.column_stack(
            [
                fd_gradient_q(
                    ws, q, lambda qq, i=i, site=site: state_at(ws, qq).frame_position(site)[i]
                )
                for i in range(3)
            ]
        ).T
        assert rel(jac, numeric) < 1e-6, site


def test_momentum_attractor_forces_are_velocity_gradients(ws, rng) -> None:
    """MomJ = -k d(v^T M v / 2)/dv; LMomCOM/AMomCOM = -k d(sqrt(|A v - h_ref|^2 + eps^2))/dv."""
    q = random_posture(ws.robot, rng)
    v = rng.normal(scale=0.5, size=29)
    s = state_at(ws, q, v)
    momj = JointMomentum(gain=3.0)
    numeric = fd_gradient_v(lambda vv: 0.5 * vv @ s.mass_matrix @ vv, v)
    assert rel(momj.generalized_force(s), -3.0 * numeric) < 1e-6

    lin = LinearMomentum(gain=2.0, v_ref=np.array([0.1, 0.0, 0.0]), eps=0.05)
    h_ref = ws.robot.total_mass * lin.v_ref

    def lin_norm(vv):
        e = (pin.computeCentroidalMomentum(ws.robot.pin, ws.robot.pin.createData(), q, vv)).linear
        e = e - h_ref
        return np.sqrt(e @ e + lin.eps**2)

    assert rel(lin.generalized_force(s), -2.0 * fd_gradient_v(lin_norm, v)) < 1e-6

    ang = AngularMomentum(gain=1.5, eps=0.05, form="squared")

    def ang_sq(vv):
        e = pin.computeCentroidalMomentum(ws.robot.pin, ws.robot.pin.createData(), q, vv).angular
        return 0.5 * e @ e

    assert rel(ang.generalized_force(s), -1.5 * fd_gradient_v(ang_sq, v)) < 1e-6


def test_contact_jacobian_null_space_keeps_the_soles(ws, rng) -> None:
    """Moving along null(Jc) leaves both sole frames in place (to second order)."""
    from helpers import nullspace

    q = random_posture(ws.robot, rng)
    s = state_at(ws, q)
    vc = nullspace(s.jc)
    dq = vc @ rng.normal(size=vc.shape[1])
    dq *= 1e-4 / np.linalg.norm(dq)
    s2: RobotState = state_at(ws, pin.integrate(ws.robot.pin, q, dq))
    for site in ("l_sole", "r_sole"):
        assert np.linalg.norm(s2.frame_position(site) - s.frame_position(site)) < 1e-7
