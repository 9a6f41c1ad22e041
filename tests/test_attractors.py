"""The attractors' defining properties, and the controller's sum (Eq. 1)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import CONTACT_SETS, keyframe_q, nullspace, random_posture, state_at

from wbmc.attractors import (
    AngularMomentum,
    EndEffector,
    JointLimits,
    JointMomentum,
    LinearMomentum,
    MinEffort,
)
from wbmc.attractors.joint_limits import joint_limit_torque
from wbmc.controller import compute_torques
from wbmc.effort import effort
from wbmc.state import Workspace


@pytest.fixture(scope="module")
def ws(robot):
    return Workspace(robot)


def contact_consistent_velocity(s, rng, scale=0.5):
    vc = nullspace(s.jc)
    return vc @ rng.normal(scale=scale, size=vc.shape[1])


def constrained_acceleration(s, tau):
    """Acceleration response to joint torques with the contacts held rigid (independent KKT)."""
    nv, k = s.nv, s.jc.shape[0]
    kkt = np.zeros((nv + k, nv + k))
    kkt[:nv, :nv] = s.mass_matrix
    kkt[:nv, nv:] = s.jc.T
    kkt[nv:, :nv] = s.jc
    rhs = np.concatenate([np.concatenate([np.zeros(6), tau]), np.zeros(k)])
    return np.linalg.solve(kkt, rhs)[:nv]


@pytest.mark.parametrize("contacts", ["double", "single_left"])
def test_mom_j_dissipates_on_contact_consistent_motion(ws, rng, contacts) -> None:
    for _ in range(10):
        s0 = state_at(ws, random_posture(ws.robot, rng), contacts=CONTACT_SETS[contacts])
        v = contact_consistent_velocity(s0, rng)
        s = state_at(ws, s0.q, v, contacts=s0.contacts)
        tau = JointMomentum(gain=10.0).torque(s)
        power = float(v[6:] @ tau)  # joint power of the projected torques
        assert power <= 1e-9
        assert power == pytest.approx(-10.0 * v @ s.mass_matrix @ v, rel=1e-8)


def test_jlim_zero_inside_pushes_away_outside_never_attracts(robot, rng) -> None:
    lo, hi = robot.q_lower, robot.q_upper
    delta = 0.174
    span = hi - lo
    th_lo, th_hi = lo + delta * span, hi - delta * span
    for _ in range(200):
        q = rng.uniform(lo - 0.05, hi + 0.05)
        qd = rng.normal(scale=3.0, size=q.size)
        tau = joint_limit_torque(q, qd, lo, hi, delta, 3000.0, 2.0)
        inside = (q >= th_lo) & (q <= th_hi)
        assert np.all(tau[inside] == 0.0)  # exactly zero (Eq. 14)
        assert np.all(tau[q < th_lo] >= 0.0)  # pushes up from the lower limit (Eq. 13)
        assert np.all(tau[q > th_hi] <= 0.0)  # pushes down from the upper limit (Eq. 15)
    # at rest past a threshold the spring really pushes, growing quadratically
    q = (th_lo + th_hi) / 2
    q[14] = th_lo[14] - 0.1  # RKneeSag below its lower threshold
    t1 = joint_limit_torque(q, np.zeros(23), lo, hi, delta, 3000.0, 2.0)[14]
    q[14] = th_lo[14] - 0.2
    t2 = joint_limit_torque(q, np.zeros(23), lo, hi, delta, 3000.0, 2.0)[14]
    assert t1 > 0 and t2 == pytest.approx(4 * t1)
    # the damper never pulls toward the limit: moving away fast past the threshold gives 0
    q[14] = th_lo[14] - 0.01
    qd = np.zeros(23)
    qd[14] = 5.0
    assert joint_limit_torque(q, qd, lo, hi, delta, 3000.0, 2.0)[14] == 0.0


def test_jlim_per_joint_margins(ws) -> None:
    s = state_at(ws, keyframe_q(ws.robot, "stand"))
    jl = JointLimits(margins={"RKneeSag": 0.05})
    lo, _ = jl.thresholds(s)
    k = ws.robot.joint_names.index("RKneeSag")
    assert lo[k] == pytest.approx(ws.robot.q_lower[k] + 0.05 * (1.9199 + 0.1745), abs=1e-6)


@pytest.mark.parametrize(
    "attractor, rows",
    [
        (LinearMomentum(gain=1.0), slice(0, 3)),
        (AngularMomentum(gain=1.0), slice(3, 6)),
        (LinearMomentum(gain=1.0, form="squared"), slice(0, 3)),
        (AngularMomentum(gain=1.0, form="squared"), slice(3, 6)),
    ],
)
def test_com_momentum_attractors_reduce_their_momentum(ws, rng, attractor, rows) -> None:
    """With the contacts rigid, the attractor's torque makes d|h|^2/dt negative."""
    for _ in range(10):
        s0 = state_at(ws, random_posture(ws.robot, rng, scale=0.15))
        v = contact_consistent_velocity(s0, rng)
        s = state_at(ws, s0.q, v)
        h = s.hg[rows]
        assert np.linalg.norm(h) > 1e-3
        dv = constrained_acceleration(s, attractor.torque(s))
        assert h @ (s.ag[rows] @ dv) < 0.0


def test_min_eff_descends_the_effort(ws) -> None:
    """A small step along the MinEff torque's constrained motion lowers E (bent knees)."""
    q = keyframe_q(ws.robot, "bent_knees")
    s = state_at(ws, q)
    import pinocchio as pin

    for reading in ("gradient", "effort_direction"):
        me = MinEffort(reading=reading, tau_max=0.0)
        dv = constrained_acceleration(s, me.torque(s))
        step = 1e-3 * dv / np.linalg.norm(dv)
        assert effort(state_at(ws, pin.integrate(ws.robot.pin, q, step))) < effort(s)


def test_min_eff_bound_and_readings(ws) -> None:
    s = state_at(ws, keyframe_q(ws.robot, "bent_knees"))
    bounded = MinEffort(gain=1.0, tau_max=10.0).torque(s)
    free = MinEffort(gain=1.0, tau_max=0.0).torque(s)
    assert np.abs(bounded).max() == pytest.approx(10.0)
    np.testing.assert_allclose(bounded / 10.0, free / np.abs(free).max(), atol=1e-12)
    sign = MinEffort(reading="sign_effort", tau_max=0.0).generalized_force(s)
    assert np.allclose(np.abs(sign[np.abs(sign) > 0]), 0.1 * effort(s))
    with pytest.raises(ValueError, match="reading"):
        MinEffort(reading="nope").generalized_force(s)  # type: ignore[arg-type]


def test_end_effector_force_and_position_modes(ws) -> None:
    s = state_at(ws, keyframe_q(ws.robot, "stand"))
    x = s.frame_position("r_wrist")
    ee = EndEffector(site="r_wrist", enabled=True, target=x + [0.05, 0, 0], k_spring=200.0)
    np.testing.assert_allclose(ee.task_force(s), [10.0, 0, 0], atol=1e-9)
    far = EndEffector(site="r_wrist", target=x + [5.0, 0, 0], max_force=40.0)
    assert np.linalg.norm(far.task_force(s)) == pytest.approx(40.0)
    force = EndEffector(site="r_wrist", mode="force", force=np.array([0, 0, 5.0]))
    np.testing.assert_allclose(
        force.generalized_force(s), s.frame_jacobian("r_wrist")[:3].T @ [0, 0, 5.0]
    )
    with pytest.raises(ValueError, match="unknown site"):
        EndEffector(site="nose").generalized_force(s)


def test_controller_sums_weighted_torques_and_reports_saturation(ws, rng) -> None:
    s = state_at(ws, random_posture(ws.robot, rng), rng.normal(size=29))
    atts = [
        MinEffort(weight=0.5),
        JointMomentum(weight=2.0),
        JointLimits(),
        EndEffector(site="r_wrist"),
    ]
    out = compute_torques(s, atts)
    expected = s.tau_gc + 0.5 * atts[0].torque(s) + 2.0 * atts[1].torque(s) + atts[2].torque(s)
    np.testing.assert_allclose(out.tau_total, expected, atol=1e-10)
    assert set(out.tau_attractors) == {"min_eff", "mom_j", "jlim", "ee_r_wrist"}
    assert not out.tau_attractors["ee_r_wrist"].any()  # disabled: zeros, channel kept
    big = compute_torques(s, [JointMomentum(gain=1e4)])
    lim = ws.robot.tau_limit
    assert big.n_saturated > 0
    assert np.all(np.abs(big.tau_cmd) <= lim + 1e-12)
    np.testing.assert_array_equal(big.saturated, np.abs(big.tau_total) > lim)


def test_torques_finite_and_limited_at_random_valid_states(ws, rng) -> None:
    atts = [
        MinEffort(),
        JointMomentum(),
        LinearMomentum(),
        AngularMomentum(),
        JointLimits(),
        EndEffector(site="r_wrist", enabled=True, target=np.array([0.4, -0.2, 0.8])),
        EndEffector(site="l_wrist", enabled=True, target=np.array([0.3, 0.2, 0.6])),
    ]
    for contacts in CONTACT_SETS.values():
        for _ in range(10):
            q = random_posture(ws.robot, rng, scale=0.4)
            s = state_at(ws, q, rng.normal(scale=2.0, size=29), contacts=contacts)
            out = compute_torques(s, atts)
            assert np.all(np.isfinite(out.tau_total))
            assert np.all(np.abs(out.tau_cmd) <= ws.robot.tau_limit)
