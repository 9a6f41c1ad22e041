"""FootLanding's ``creep_tolerance``: a support that creeps farther than the tolerance from
where it landed is pulled back on the excess, at its leg's joints, in the Python tick and the
compiled one alike (against the closed form from pinocchio's kinematics); a released or
lifted sole forgets where it landed; and G1, whose soles crept apart until it fell after
115 s, keeps them where they landed in the scene ``wbmc init`` writes."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

from tests.helpers import settled_stand, sole_and_jacobian
from tests.robots import publisher_scene
from wbmc.attractors import FootLanding
from wbmc.bringup import init_scene
from wbmc.controller import WbmcController
from wbmc.scene import parse_scene_text, simulation_from_scene

BOTH = ("l_sole", "r_sole")
K_SPRING = 3000.0  # [N/m]


@pytest.fixture(scope="module")
def standing():
    """COMAN's model, (q, v) after 0.3 s of stand, and q with the left sole moved by the left
    hip and knee (the base kept: the sole ~1 cm away from where it stood)."""
    robot, q, v = settled_stand()
    q_moved = q.copy()
    for name, dq in (("LHipSag", 0.02), ("LKneeSag", -0.01), ("LHipLat", 0.01)):
        q_moved[7 + robot.joint_names.index(name)] += dq
    return robot, q, v * 0.0, q_moved


def _controller(robot, tick: str, tolerance: float, q) -> WbmcController:
    ctrl = WbmcController(
        robot, [FootLanding(k_spring=K_SPRING, creep_tolerance=tolerance)], tick=tick
    )
    ctrl.reset(q[7:])
    return ctrl


def _creep_torque(ctrl, q, v, q_moved, contacts=BOTH, touching=BOTH) -> np.ndarray:
    """FootLanding's torque after a tick on both soles at q (where they land), at q_moved."""
    ctrl(q, v, BOTH, 0.0, touching=BOTH)
    return ctrl(q_moved, v, contacts, 0.001, touching=touching).tau_attractors["foot_land"]


@pytest.mark.parametrize("tick", ["python", "compiled"])
def test_a_creeping_support_is_pulled_back_on_the_excess(standing, tick) -> None:
    robot, q, v, q_moved = standing
    x_land, _ = sole_and_jacobian(robot, q)
    x, jac = sole_and_jacobian(robot, q_moved)
    d = x - x_land
    dist = float(np.linalg.norm(d))
    assert 0.005 < dist < 0.03, dist  # (the setting moves the sole by ~1 cm)
    tolerance = dist / 3
    expected = (jac.T @ (-K_SPRING * (dist - tolerance) / dist * d))[6:]  # the leg's joints
    got = _creep_torque(_controller(robot, tick, tolerance, q), q, v, q_moved)
    assert np.abs(expected).max() > 1.0  # (a torque that shows)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    left_leg = {robot.joint_names.index(n) for n in robot.joint_names if n.startswith("L")}
    assert set(np.flatnonzero(np.abs(got) > 1e-12)) <= left_leg  # no base, no other leg
    # within the tolerance, or with it off: nothing
    for off in (dist * 1.01, 0.0):
        quiet = _creep_torque(_controller(robot, tick, off, q), q, v, q_moved)
        assert np.abs(quiet).max() == 0.0, off


@pytest.mark.parametrize("tick", ["python", "compiled"])
def test_a_released_or_lifted_sole_forgets_where_it_landed(standing, tick) -> None:
    robot, q, v, q_moved = standing
    x_land, _ = sole_and_jacobian(robot, q)
    tolerance = float(np.linalg.norm(sole_and_jacobian(robot, q_moved)[0] - x_land)) / 3
    # released for a step (touching, no support): nothing, and the landing is forgotten, so
    # standing on it again at q_moved is landing there (no pull)
    ctrl = _controller(robot, tick, tolerance, q)
    released = _creep_torque(ctrl, q, v, q_moved, contacts=("r_sole",))
    assert np.abs(released).max() == 0.0
    again = ctrl(q_moved, v, BOTH, 0.002, touching=BOTH).tau_attractors["foot_land"]
    assert np.abs(again).max() == 0.0
    # lifted (not touching): the lifted-foot spring acts, then a touchdown at q_moved lands
    ctrl = _controller(robot, tick, tolerance, q)
    lifted = _creep_torque(ctrl, q, v, q_moved, contacts=("r_sole",), touching=("r_sole",))
    assert np.abs(lifted).max() > 1.0  # (returned toward its touchdown pose, as before)
    again = ctrl(q_moved, v, BOTH, 0.002, touching=BOTH).tau_attractors["foot_land"]
    assert np.abs(again).max() == 0.0


def test_the_compiled_creep_is_the_python_one_over_a_run(standing) -> None:
    """A walk of the left sole away and back, a lift and a landing elsewhere: the two ticks
    agree at every tick (their memories of where the sole landed move alike)."""
    robot, q, v, q_moved = standing
    tolerance = 0.003
    ctrls = [_controller(robot, t, tolerance, q) for t in ("compiled", "python")]
    phases = [(BOTH, BOTH)] * 4 + [(BOTH, ("r_sole",))] * 2 + [(BOTH, BOTH)] * 5
    acted = 0
    for k, (contacts, touching) in enumerate(phases):
        s = 0.25 * (k % 5)  # out along the move and back
        qk = pin.interpolate(robot.pin, q, q_moved, s)
        taus = [c(qk, v, contacts, 0.001 * k, touching=touching) for c in ctrls]
        a, b = (t.tau_attractors["foot_land"] for t in taus)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9, err_msg=f"tick {k}")
        acted += np.abs(a).max() > 1e-6
    assert acted >= 4


def _g1_standing_feet(tolerance: float | None, seconds: float) -> tuple[float, str]:
    """The farthest either G1 sole [m] ends from where it stood at 2 s, after ``seconds`` of
    standing in its ``wbmc init`` scene (``tolerance`` replacing the scene's), and the scene's
    creep line."""
    text = init_scene(publisher_scene("g1")).text
    line = next(x for x in text.splitlines() if x.startswith("creep_tolerance"))
    if tolerance is not None:
        text = re.sub(r"(?m)^creep_tolerance = .*$", f"creep_tolerance = {tolerance}", text)
    sim = simulation_from_scene(parse_scene_text(text))
    feet = sim.contacts.sites
    start = None
    while sim.time < seconds:
        assert sim.step() is not None, sim.status.message
        if start is None and sim.time >= 2.0:
            start = [sim.data.body(f).xpos.copy() for f in feet]
    assert start is not None
    ends = [sim.data.body(f).xpos for f in feet]
    moved = max(float(np.linalg.norm(e - x)) for e, x in zip(ends, start, strict=True))
    return moved, line


def test_g1_keeps_its_soles_where_they_landed() -> None:
    """Measured: with the creep off G1's soles creep 3.4 cm apart in 60 s (0.12 -> 0.15 m from
    its centre, faster as they spread; it falls at 115 s); with the init scene's 7.5 mm they
    end 8.0 mm from where they stood at 2 s: the tolerance from where they landed, plus the
    spring's excess that holds the creeping force (~0.3 mm)."""
    held, line = _g1_standing_feet(None, 60.0)
    tolerance = float(line.split("=")[1].split("#")[0])
    assert 0.005 < tolerance < 0.01, line  # (1 % of G1's leg length)
    assert held < tolerance + 0.002, held
    crept, _ = _g1_standing_feet(0.0, 60.0)
    assert crept > 3 * tolerance, crept


@pytest.mark.parametrize("tick", ["python", "compiled"])
def test_a_point_foot_is_not_held(tick) -> None:
    """Go2's point feet (its ``wbmc init`` scene): a support moved 2 cm from where it landed
    gets nothing from the creep hold (held, Go2's pushes survived 0.38 of its limit in front
    instead of 0.75)."""
    found = init_scene(publisher_scene("go2"))
    sim = simulation_from_scene(parse_scene_text(found.text))
    robot = sim.robot
    q = robot.q_from_mj(sim.data.qpos)
    feet = tuple(robot.contact_sites)
    q_moved = q.copy()
    q_moved[7 + next(k for k, n in enumerate(robot.joint_names) if n.startswith(feet[0]))] += 0.1
    ctrl = WbmcController(robot, [FootLanding(k_spring=K_SPRING, creep_tolerance=1e-3)], tick=tick)
    ctrl.reset(q[7:])
    v = np.zeros(robot.nv)
    ctrl(q, v, feet, 0.0, touching=feet)
    out = ctrl(q_moved, v, feet, 0.001, touching=feet).tau_attractors["foot_land"]
    assert np.abs(out).max() == 0.0
