"""FootLanding on point feet (Go2, the scene ``wbmc init`` writes): a lifted or sliding point
foot is pulled back to its touchdown point by the position spring alone, the compiled tick
equal to the Python one; a still, touching foot gets nothing."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin
import pytest

from tests.robots import publisher_scene
from wbmc.attractors import FootLanding
from wbmc.attractors.foot_landing import SLIDE_FRACTION, feet_of
from wbmc.bringup import init_scene
from wbmc.controller import WbmcController
from wbmc.robot_size import G
from wbmc.scene import parse_scene_text, simulation_from_scene

TOL = 1e-9  # [N m] compiled == Python


@lru_cache(maxsize=1)
def _go2():  # noqa: ANN202
    found = init_scene(publisher_scene("go2"))
    sim = simulation_from_scene(parse_scene_text(found.text))
    for _ in range(300):
        assert sim.step() is not None
    robot = sim.robot
    d = sim.data
    return found, robot, robot.q_from_mj(d.qpos), robot.v_from_mj(d.qpos, d.qvel)


def _pair(robot, slide_speed: float) -> tuple[WbmcController, WbmcController]:  # noqa: ANN001
    out = []
    for tick in ("compiled", "python"):
        a = FootLanding(k_spring=3000.0, k_damper=80.0, max_force=0.0, slide_speed=slide_speed)
        ctrl = WbmcController(robot, [a], tick=tick)
        out.append(ctrl)
    assert out[0].compiled is not None and out[1].compiled is None
    return out[0], out[1]


def _moved(robot, q: np.ndarray, foot: str, dq: float = 0.05) -> np.ndarray:  # noqa: ANN001
    """``q`` with the first joint of ``foot``'s leg turned by ``dq`` [rad]."""
    q = q.copy()
    i = next(k for k, n in enumerate(robot.joint_names) if n.startswith(foot))
    q[7 + i] += dq
    return q


def test_go2_init_scene_has_foot_landing_on_its_point_feet() -> None:
    found, robot, _, _ = _go2()
    assert feet_of(robot) == ("FL", "FR", "RL", "RR") and not robot.soles
    scene = parse_scene_text(found.text)
    params = scene.attractors["foot_land"].params
    assert params["slide_speed"] == pytest.approx(
        SLIDE_FRACTION * np.sqrt(G * found.size.leg_length_m)
    )


@pytest.mark.parametrize("case", ["lifted", "lifted_in_contacts", "sliding"])
def test_a_point_foot_is_pulled_back_compiled_equals_python(case: str) -> None:
    _, robot, q0, v0 = _go2()
    feet = feet_of(robot)
    ctrls = _pair(robot, slide_speed=0.05)
    for c in ctrls:  # the touchdown points: every foot standing
        out = c(q0, np.zeros_like(v0), feet, 0.0, touching=feet)
        assert np.abs(out.tau_attractors["foot_land"]).max() == 0.0
    q = _moved(robot, q0, "FL")
    v = np.zeros_like(v0)
    if case == "sliding":
        i = next(k for k, n in enumerate(robot.joint_names) if n.startswith("FL"))
        v[6 + i] = 2.0  # [rad/s]: the foot moves ~0.5 m/s, faster than slide_speed
    contacts = feet if case != "lifted" else ("FR", "RL", "RR")
    touching = feet if case == "sliding" else ("FR", "RL", "RR")
    outs = [c(q, v, contacts, 0.001, touching=touching) for c in ctrls]
    tau_c, tau_p = (o.tau_attractors["foot_land"] for o in outs)
    assert np.abs(tau_p).max() > 1.0  # it acts
    np.testing.assert_allclose(tau_c, tau_p, atol=TOL, rtol=0)

    # the position spring alone, by hand (pinocchio's kinematics, not the attractor's): F =
    # k (x_td - x) - k_d xd at the foot, J^T F on the leg's joints (the foot still a support)
    # or projected through P (not)
    data = robot.pin.createData()
    fid = outs[1].state.ws.frame_id("FL")
    pin.framesForwardKinematics(robot.pin, data, q0)
    x_td = data.oMf[fid].translation.copy()
    jac = pin.computeFrameJacobian(robot.pin, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    pin.framesForwardKinematics(robot.pin, data, q)
    force = 3000.0 * (x_td - data.oMf[fid].translation) - 80.0 * (jac @ v)
    f = jac.T @ force
    expected = f[6:] if "FL" in contacts else outs[1].state.project(f)
    np.testing.assert_allclose(tau_p, expected, atol=1e-9, rtol=0)


def test_a_touching_point_foot_slower_than_slide_speed_gets_nothing() -> None:
    """The refusals: a touching foot is left alone unless it slides faster than slide_speed,
    and slide_speed 0 never counts a touching foot as sliding."""
    _, robot, q0, v0 = _go2()
    feet = feet_of(robot)
    q = _moved(robot, q0, "FL")
    i = next(k for k, n in enumerate(robot.joint_names) if n.startswith("FL"))
    for slide_speed, speed in ((0.05, 0.01), (0.0, 2.0)):
        for c in _pair(robot, slide_speed):
            c(q0, np.zeros_like(v0), feet, 0.0, touching=feet)
            v = np.zeros_like(v0)
            v[6 + i] = speed
            out = c(q, v, feet, 0.001, touching=feet)
            assert np.abs(out.tau_attractors["foot_land"]).max() == 0.0, (slide_speed, c.tick_name)
