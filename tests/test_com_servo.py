"""LMomCOM's CoM term (``com_gain``, ``com_ref``): its reference velocity brings the CoM back
over ``com_ref`` on the floor, checked against pinocchio's CoM and centroidal map computed
here; off (the paper's) it ignores ``com_ref``; the scaling ``wbmc init`` uses."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import random_posture, state_at

from wbmc.attractors import LinearMomentum
from wbmc.attractors.centroidal_momentum import COM_GAIN
from wbmc.robot_size import RobotSize
from wbmc.state import Workspace


@pytest.fixture(scope="module")
def ws(robot):  # noqa: ANN001, ANN201
    return Workspace(robot)


def _hand(robot, q: np.ndarray, v: np.ndarray, a: LinearMomentum) -> np.ndarray:  # noqa: ANN001
    """The generalized force from pinocchio, not the attractor's state: ``-k A^T e /
    sqrt(|e|^2 + eps^2)``, ``e = h_lin - m (v_ref - k_c S (c - c_ref))``."""
    data = robot.pin.createData()
    ag = pin.computeCentroidalMap(robot.pin, data, q)[:3]
    com = pin.centerOfMass(robot.pin, robot.pin.createData(), q)
    mass = pin.computeTotalMass(robot.pin)
    off = com - a.com_ref
    off[2] = 0.0
    error = ag @ v - mass * (a.v_ref - a.com_gain * off)
    return -a.gain * (ag.T @ error) / np.sqrt(error @ error + a.eps**2)


def test_the_com_term_matches_a_hand_computation(ws, rng) -> None:  # noqa: ANN001
    for _ in range(5):
        q = random_posture(ws.robot, rng, scale=0.15)
        v = rng.normal(scale=0.3, size=ws.robot.nv)
        s = state_at(ws, q, v)
        a = LinearMomentum(
            com_gain=2.0, com_ref=np.array([0.03, -0.02, 5.0]), v_ref=np.array([0.1, 0, 0])
        )
        np.testing.assert_allclose(a.generalized_force(s), _hand(ws.robot, q, v, a), atol=1e-9)


def test_it_pulls_the_com_back_over_com_ref(ws) -> None:  # noqa: ANN001
    """At rest with the CoM 5 cm +y of com_ref, the reference momentum points -y; com_ref's
    height does not matter."""
    q = pin.neutral(ws.robot.pin)
    s = state_at(ws, q)
    com = np.asarray(s.com_world, dtype=float)
    a = LinearMomentum(com_gain=2.0, com_ref=com - np.array([0.0, 0.05, 0.0]))
    ref = a.reference(s)
    mass = ws.robot.total_mass
    np.testing.assert_allclose(ref, [0.0, -mass * 2.0 * 0.05, 0.0], atol=1e-9)
    a.com_ref = com - np.array([0.0, 0.05, 1.0])
    np.testing.assert_allclose(a.reference(s), ref, atol=1e-12)


def test_off_it_ignores_com_ref(ws, rng) -> None:  # noqa: ANN001
    """The refusal: com_gain 0 (the paper's, the default) leaves Eq. 11 as it was."""
    q = random_posture(ws.robot, rng, scale=0.15)
    v = rng.normal(scale=0.3, size=ws.robot.nv)
    s = state_at(ws, q, v)
    plain = LinearMomentum().generalized_force(s)
    moved = LinearMomentum(com_ref=np.array([1.0, -2.0, 0.5])).generalized_force(s)
    np.testing.assert_array_equal(plain, moved)
    np.testing.assert_allclose(plain, _hand(ws.robot, q, v, LinearMomentum()), atol=1e-9)


def test_the_scaling_puts_com_ref_at_the_start_com() -> None:
    size = RobotSize(30.0, 0.6, 0.7, 40.0, com_xy_m=(0.02, -0.01))
    p = LinearMomentum.scaled(size)
    assert p["com_ref"] == [0.02, -0.01, 0.0]
    assert p["com_gain"] == pytest.approx(COM_GAIN * np.sqrt(9.81 / 0.6))
