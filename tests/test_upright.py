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
    axes all round (tilted past 90 deg too); upright gives zero. With a free tilt: the same
    axis, the angle less the free tilt, zero within it."""
    for _ in range(50):
        z = rng.normal(size=3)
        z /= np.linalg.norm(z)
        r = tilt_vector(z)
        angle = math.acos(np.clip(z @ E_Z, -1, 1))
        assert np.allclose(pin.exp3(r) @ z, E_Z, atol=1e-12)
        assert r[2] == 0.0
        assert math.isclose(np.linalg.norm(r), angle, abs_tol=1e-9)
        free = tilt_vector(z, 0.3)
        if angle > 0.3:
            assert np.allclose(free, r * (angle - 0.3) / angle, atol=1e-12)
        else:
            assert np.array_equal(free, np.zeros(3))
    assert np.array_equal(tilt_vector(E_Z), np.zeros(3))


def _tilt(ws, q: np.ndarray, site: str) -> float:
    """The angle [rad] of the site's z axis from the vertical."""
    s = state_at(ws, q)
    z = s.ws.data.oMf[s.ws.frame_id(site)].rotation[:, 2]
    return math.acos(np.clip(z @ E_Z, -1.0, 1.0))


@pytest.mark.parametrize(("site", "free_tilt"), [("torso", 0.0), ("torso", 0.1), ("l_wrist", 0.0)])
def test_the_spring_is_minus_the_gradient_of_its_energy(ws, rng, site, free_tilt) -> None:
    """f = J_w^T k_rot r is -dV/dq for V = k_rot max(0, theta - free_tilt)^2 / 2 (central
    differences along pin.integrate, every coordinate), the generalized force before the
    projection, at postures tilted past the free tilt."""
    a = Upright(enabled=True, site=site, k_rot=300.0, k_rot_damper=0.0, free_tilt=free_tilt)

    def energy(q: np.ndarray) -> float:
        return 0.5 * a.k_rot * max(0.0, _tilt(ws, q, site) - free_tilt) ** 2

    done = 0
    while done < 3:
        q = random_posture(ws.robot, rng)
        if _tilt(ws, q, site) < free_tilt + 0.05:
            continue
        f = a.generalized_force(state_at(ws, q))
        numeric = np.zeros(ws.robot.nv)
        for k in range(ws.robot.nv):
            dq = np.zeros(ws.robot.nv)
            dq[k] = 1e-6
            plus = energy(pin.integrate(ws.robot.pin, q, dq))
            minus = energy(pin.integrate(ws.robot.pin, q, -dq))
            numeric[k] = -(plus - minus) / 2e-6
        assert np.abs(numeric).max() > 1.0  # tilted: a real force
        assert np.abs(f - numeric).max() < 1e-5 * np.abs(numeric).max()
        done += 1


def test_the_damper_brakes_the_tilt_and_leaves_the_yaw(ws, rng) -> None:
    """Upright (r = 0): f . v = -k_d |w_tilt|^2 (it only dissipates), and a yaw rate alone
    gives no force."""
    q = random_posture(ws.robot, rng)
    s0 = state_at(ws, q)
    jac_w = s0.frame_jacobian("torso")[3:]
    a = Upright(enabled=True, site="torso", k_rot=0.0, k_rot_damper=7.0)
    v = rng.normal(size=ws.robot.nv)
    f = a.generalized_force(state_at(ws, q, v))
    w = jac_w @ v
    assert math.isclose(float(f @ v), -7.0 * (w[0] ** 2 + w[1] ** 2), rel_tol=1e-9)
    yaw_only = np.linalg.lstsq(jac_w, E_Z, rcond=None)[0]  # a velocity turning the site about z
    assert np.allclose(jac_w @ yaw_only, E_Z, atol=1e-9)
    assert np.abs(a.generalized_force(state_at(ws, q, yaw_only))).max() < 1e-9


def _held_at_rest(free_tilt: float) -> float:
    """stand with Upright on, 8 s: the largest torque [N m] by which two attractors push one
    joint opposite ways over the last second (the quiet rest's measure)."""
    sim = simulation_from_scene(resolve_scene("stand"))
    upright = sim.attractor("upright")
    upright.enabled, upright.free_tilt = True, free_tilt
    taus = []
    while sim.time < 8.0 - 1e-9:
        res = sim.step()
        assert res is not None
        if sim.time > 7.0:
            taus.append(np.array([res.out.tau_attractors[a.name] for a in sim.attractors]))
    stack = np.array(taus).transpose(1, 0, 2)  # (attractors, ticks, n)
    pos = np.where(stack > 0, stack, 0.0).max(axis=0)
    neg = np.where(stack < 0, -stack, 0.0).max(axis=0)
    return float(np.minimum(pos, neg).max())


def test_at_rest_upright_and_mineff_do_not_hold_the_waist_between_them() -> None:
    """MinEff leans COMAN's trunk 0.14 rad forward at rest: a spring from the vertical holds the
    waist against it (4.7 N m each way), one that is free to 0.15 rad does not (< 0.5 N m,
    tests/test_quiet_rest.py's bound)."""
    assert _held_at_rest(0.15) < 0.5
    assert _held_at_rest(0.0) > 2.0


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


def test_without_a_site_it_pushes_nothing(ws, rng) -> None:
    """A robot's scene that names no trunk site (the default): zero, not an error."""
    q = random_posture(ws.robot, rng)
    f = Upright(enabled=True).generalized_force(state_at(ws, q, rng.normal(size=ws.robot.nv)))
    assert np.array_equal(f, np.zeros(ws.robot.nv))


def test_without_a_site_it_stays_compiled_and_keeps_stepping_in_cpp(robot) -> None:
    """The library's default attractors (Upright off, no site) with stepping on: every one
    compiled, so the stepping attractor's limit on the total stays in C++ (an attractor in
    Python, even off, would take it out); the compiled and Python ticks agree (both zero)."""
    from wbmc.compiled import compiled_kinds
    from wbmc.controller import WbmcController
    from wbmc.sim import default_attractors

    if "upright" not in compiled_kinds():
        pytest.skip("the compiled tick is not installed")
    atts = default_attractors()
    for a in atts:
        a.enabled = a.enabled or a.kind == "swing_foot"
    ctrl = WbmcController(robot, atts, tick="compiled")
    assert ctrl.compiled is not None
    ctrl.compiled.sync(ctrl.attractor_set)  # (the slots, as the first tick builds them)
    assert ctrl.compiled.python_only == []
    assert "upright" in ctrl.compiled.names
