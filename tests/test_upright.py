"""Upright (the trunk's tilt attractor): its rotation vector against pinocchio's exponential,
its spring against the finite differences of its energy, its damper's power, and what it is
for: a push in front that bows the trunk past the fall rule without it is survived with it."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import random_posture, state_at

from wbmc.attractors.upright import Upright, tilt_vector
from wbmc.push import capture_limit, set_stepping, settle, survives_push
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.state import Workspace

E_Z = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def ws(robot):
    return Workspace(robot)


def test_tilt_vector_is_the_shortest_rotation_to_the_vertical(rng) -> None:
    """exp(r) takes z to e_z, r is horizontal (no yaw) and |r| is the angle between them, for
    axes all round (tilted past 90 deg too); upright gives zero."""
    for _ in range(50):
        z = rng.normal(size=3)
        z /= np.linalg.norm(z)
        r = tilt_vector(z)
        assert np.allclose(pin.exp3(r) @ z, E_Z, atol=1e-12)
        assert r[2] == 0.0
        assert math.isclose(np.linalg.norm(r), math.acos(np.clip(z @ E_Z, -1, 1)), abs_tol=1e-9)
    assert np.array_equal(tilt_vector(E_Z), np.zeros(3))


def _tilt_energy(ws, q: np.ndarray, site: str, k_rot: float) -> float:
    """V = k_rot theta^2 / 2, theta the angle of the site's z axis from the vertical."""
    s = state_at(ws, q)
    z = s.ws.data.oMf[s.ws.frame_id(site)].rotation[:, 2]
    return 0.5 * k_rot * math.acos(np.clip(z @ E_Z, -1.0, 1.0)) ** 2


@pytest.mark.parametrize("site", ["torso", "l_wrist"])
def test_the_spring_is_minus_the_gradient_of_its_energy(ws, rng, site) -> None:
    """f = J_w^T k_rot r is -dV/dq for V = k_rot theta^2 / 2 (central differences along
    pin.integrate, every coordinate), the generalized force before the projection."""
    a = Upright(enabled=True, site=site, k_rot=300.0, k_rot_damper=0.0)
    for _ in range(3):
        q = random_posture(ws.robot, rng)
        f = a.generalized_force(state_at(ws, q))
        numeric = np.zeros(ws.robot.nv)
        for k in range(ws.robot.nv):
            dq = np.zeros(ws.robot.nv)
            dq[k] = 1e-6
            plus = _tilt_energy(ws, pin.integrate(ws.robot.pin, q, dq), site, a.k_rot)
            minus = _tilt_energy(ws, pin.integrate(ws.robot.pin, q, -dq), site, a.k_rot)
            numeric[k] = -(plus - minus) / 2e-6
        assert np.abs(numeric).max() > 1.0  # tilted: a real force
        assert np.abs(f - numeric).max() < 1e-5 * np.abs(numeric).max()


def test_the_damper_brakes_the_tilt_and_leaves_the_yaw(ws, rng) -> None:
    """Upright (r = 0): f . v = -k_d |w_tilt|^2 (it only dissipates), and a yaw rate alone
    gives no force."""
    q = random_posture(ws.robot, rng)
    s0 = state_at(ws, q)
    jac_w = s0.frame_jacobian("torso")[3:]
    a = Upright(enabled=True, k_rot=0.0, k_rot_damper=7.0)
    v = rng.normal(size=ws.robot.nv)
    f = a.generalized_force(state_at(ws, q, v))
    w = jac_w @ v
    assert math.isclose(float(f @ v), -7.0 * (w[0] ** 2 + w[1] ** 2), rel_tol=1e-9)
    yaw_only = np.linalg.lstsq(jac_w, E_Z, rcond=None)[0]  # a velocity turning the site about z
    assert np.allclose(jac_w @ yaw_only, E_Z, atol=1e-9)
    assert np.abs(a.generalized_force(state_at(ws, q, yaw_only))).max() < 1e-9


def _front_push_survives(upright_on: bool) -> bool:
    """stand, the feet in place, a 0.1 s torso push in front of 0.85 of the feet-in-place
    capture limit (the bench's figure for this direction: 15.5 N s)."""
    sim = simulation_from_scene(resolve_scene("stand"))
    set_stepping(sim, False)
    sim.attractor("upright").enabled = upright_on
    sim = settle(sim)
    impulse = 0.85 * capture_limit(sim, 0.0)["limit_Ns"]
    return survives_push(sim, 0.0, impulse, 0.1)


def test_a_push_in_front_bows_the_trunk_over_without_it_and_not_with_it() -> None:
    assert not _front_push_survives(upright_on=False)
    assert _front_push_survives(upright_on=True)
