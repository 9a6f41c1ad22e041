"""Gravity compensation through the contact null space (Eqs. 2-3)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import CONTACT_SETS, nullspace, random_posture, state_at

from wbmc.gravity import (
    ContactKKT,
    ContactProjection,
    projector_eq2,
    projector_eq3,
    projector_eq3_basis,
)
from wbmc.state import Workspace

SUPPORTED = ["double", "single_left", "single_right"]


@pytest.fixture(scope="module")
def ws(robot):
    return Workspace(robot)


@pytest.mark.parametrize("contacts", SUPPORTED)
def test_eq2_eq3_and_kkt_agree(ws, rng, contacts) -> None:
    worst = 0.0
    for _ in range(8):
        s = state_at(ws, random_posture(ws.robot, rng), contacts=CONTACT_SETS[contacts])
        p2 = projector_eq2(s.jc, 23)
        p3 = projector_eq3(s.jc, 23)
        pk = ContactKKT(s.jc).projector()
        pb = projector_eq3_basis(s.jc, 23)  # Eq. 3 with an explicit QR basis Vc
        tau3 = p3 @ s.h
        for other in (p2, pk, pb):
            worst = max(worst, np.abs(other @ s.h - tau3).max())
        assert np.abs(tau3).max() > 0.5  # a real load, not a vacuous comparison
    assert worst < 1e-9


def test_default_pinv_tolerance_is_the_rank_trap(ws, rng) -> None:
    """numpy's default pinv cut-off keeps the ~1e-15 singular values of Nc S^T (Eq. 2's trap)."""
    s = state_at(ws, random_posture(ws.robot, rng), contacts=CONTACT_SETS["double"])
    nc = np.eye(29) - np.linalg.pinv(s.jc, rcond=1e-10) @ s.jc
    sv = np.linalg.svd(nc[:, 6:], compute_uv=False)
    assert np.sum(sv > 1e-10 * sv[0]) == 17  # rank 17 of 23: six directions are exactly zero
    assert sv[-1] < 1e-12


@pytest.mark.parametrize("contacts", [*SUPPORTED, "flight"])
def test_projected_torques_act_like_the_generalized_force(ws, rng, contacts) -> None:
    """Vc^T (S^T P f - f) = 0: P f does on every contact-consistent motion what f does."""
    for _ in range(5):
        s = state_at(ws, random_posture(ws.robot, rng), contacts=CONTACT_SETS[contacts])
        vc = nullspace(s.jc)
        f = rng.normal(scale=10.0, size=29)
        st_pf = np.concatenate([np.zeros(6), s.p @ f])
        if contacts == "flight":
            # no contact: the base cannot be actuated; P = S, exact on the joint directions
            np.testing.assert_allclose(s.p @ f, f[6:], atol=1e-12)
        else:
            np.testing.assert_allclose(vc.T @ (st_pf - f), 0.0, atol=1e-9)


def test_double_support_projector_structure(ws, rng) -> None:
    """In double support P S^T is a projector of rank 17, not the identity (internal forces)."""
    s = state_at(ws, random_posture(ws.robot, rng))
    pst = s.p[:, 6:]
    np.testing.assert_allclose(pst @ pst, pst, atol=1e-10)
    assert np.linalg.matrix_rank(pst, tol=1e-8) == 17
    assert np.abs(pst - np.eye(23)).max() > 0.1


def test_single_support_projector_is_exact_on_joint_torques(ws, rng) -> None:
    """In single support S V_c is square and invertible: P S^T = I."""
    s = state_at(ws, random_posture(ws.robot, rng), contacts=CONTACT_SETS["single_left"])
    np.testing.assert_allclose(s.p[:, 6:], np.eye(23), atol=1e-9)


def test_gravity_compensation_balances_statically(ws, rng) -> None:
    """S^T tau_GC + Jc^T lambda = h has a solution: the residual lies in range(Jc^T)."""
    for _ in range(5):
        s = state_at(ws, random_posture(ws.robot, rng))
        residual = s.h - np.concatenate([np.zeros(6), s.tau_gc])
        lam, *_ = np.linalg.lstsq(s.jc.T, residual, rcond=None)
        np.testing.assert_allclose(s.jc.T @ lam, residual, atol=1e-8)


@pytest.mark.parametrize("method", ["eq2", "eq3", "kkt"])
def test_methods_selectable_in_state(ws, rng, method) -> None:
    q = random_posture(ws.robot, rng)
    ref = state_at(ws, q, gc_method="eq3").tau_gc
    np.testing.assert_allclose(state_at(ws, q, gc_method=method).tau_gc, ref, atol=1e-9)


def test_known_external_force_is_compensated(ws, rng) -> None:
    """A known hand load J^T F added to h: tau_GC changes by P J^T F (paper, after Eq. 2)."""
    q = random_posture(ws.robot, rng)
    s0 = state_at(ws, q)
    jac = s0.frame_jacobian("r_wrist")[:3]
    h_ext = jac.T @ np.array([0.0, 0.0, 9.81 * 0.5])  # a 0.5 kg object's weight, reversed sign
    s1 = type(s0).compute(ws, q, np.zeros(29), s0.contacts, h_ext=h_ext)
    np.testing.assert_allclose(s1.tau_gc - s0.tau_gc, s0.p @ h_ext, atol=1e-10)


@pytest.mark.parametrize("contacts", SUPPORTED)
def test_contact_projection_solves_the_kkt_system(ws, rng, contacts) -> None:
    """mu, lambda of ContactProjection.solve satisfy the KKT rows exactly (independent check)."""
    s = state_at(ws, random_posture(ws.robot, rng), contacts=CONTACT_SETS[contacts])
    f = rng.normal(scale=5.0, size=29)
    mu, lam = ContactProjection(s.jc, 23).solve(f)
    np.testing.assert_allclose(s.jc @ mu, 0.0, atol=1e-10)  # Jc mu = 0
    st_tau = np.concatenate([np.zeros(6), mu[6:]])
    np.testing.assert_allclose(st_tau + s.jc.T @ lam, f, atol=1e-9)  # S^T tau + Jc^T lam = f
    ref_mu, ref_lam = ContactKKT(s.jc).solve(f[:6], f[6:])
    np.testing.assert_allclose(mu, ref_mu, atol=1e-9)
    np.testing.assert_allclose(lam, ref_lam, atol=1e-8)


def test_locked_joints_projection(ws, rng) -> None:
    """With joints locked (rows of S appended to Jc) the attractor projection only moves the
    free joints: for a force on the free joints it passes through unchanged."""
    q = random_posture(ws.robot, rng)
    locked = np.ones(23, dtype=bool)
    free = [ws.robot.joint_names.index(n) for n in ("WaistSag", "WaistLat")]
    locked[free] = False
    s = type(state_at(ws, q)).compute(ws, q, np.zeros(29), CONTACT_SETS["double"], locked=locked)
    f = np.zeros(29)
    f[6 + np.array(free)] = [1.5, -0.7]
    np.testing.assert_allclose(s.project(f)[free], [1.5, -0.7], atol=1e-9)
