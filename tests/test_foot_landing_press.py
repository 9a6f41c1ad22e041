"""FootLanding's ``press``: a lifted sole's target is ``press`` below where it stood (world z),
so the foot comes down onto the floor instead of hovering where MinEff's gradient balances the
spring. Checked against the closed form from pinocchio's kinematics in both ticks, and in
`stand`: a push diagonally in front that leaves COMAN on one leg with the other foot hovering
over the floor without it ends on both feet with the scene's press."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers import settled_stand, sole_and_jacobian
from wbmc.attractors import FootLanding
from wbmc.controller import WbmcController
from wbmc.push import feet_positions, push_body, settle
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.validation import ValidationError

BOTH = ("l_sole", "r_sole")
K_SPRING = 3000.0  # [N/m]


@pytest.fixture(scope="module")
def standing():
    """COMAN's model, (q, v = 0) after 0.3 s of stand, and q with the left sole lifted ~1 cm by
    the left hip, knee and ankle (the base kept)."""
    robot, q, v = settled_stand()
    q_lifted = q.copy()
    for name, dq in (("LHipSag", -0.15), ("LKneeSag", 0.3), ("LAnkSag", -0.15)):
        q_lifted[7 + robot.joint_names.index(name)] += dq
    return robot, q, v * 0.0, q_lifted


def _lifted_torque(robot, tick: str, press: float, q, v, q_lifted) -> np.ndarray:
    """FootLanding's torque with the left sole lifted to q_lifted, still counted a support (the
    force at its leg's joints, unprojected), after a tick standing at q."""
    ctrl = WbmcController(robot, [FootLanding(k_spring=K_SPRING, press=press)], tick=tick)
    ctrl.reset(q[7:])
    ctrl(q, v, BOTH, 0.0, touching=BOTH)
    out = ctrl(q_lifted, v, BOTH, 0.001, touching=("r_sole",))
    return out.tau_attractors["foot_land"]


@pytest.mark.parametrize("tick", ["python", "compiled"])
def test_press_pulls_a_lifted_sole_below_where_it_stood(standing, tick) -> None:
    robot, q, v, q_lifted = standing
    x_td, _ = sole_and_jacobian(robot, q)
    x, jac = sole_and_jacobian(robot, q_lifted)
    assert 0.005 < x[2] - x_td[2] < 0.03, x - x_td  # (lifted ~1 cm)
    press = 0.02
    with_press = _lifted_torque(robot, tick, press, q, v, q_lifted)
    without = _lifted_torque(robot, tick, 0.0, q, v, q_lifted)
    # the closed form of the difference: the spring on a target press lower (no clamp here)
    expected = (jac.T @ np.array([0.0, 0.0, -K_SPRING * press]))[6:]
    assert np.abs(expected).max() > 1.0  # (a torque that shows)
    np.testing.assert_allclose(with_press - without, expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize("tick", ["python", "compiled"])
def test_a_touching_sole_is_not_pressed(standing, tick) -> None:
    """On the floor the attractor stays off whatever the press (no force on a support)."""
    robot, q, v, _ = standing
    ctrl = WbmcController(robot, [FootLanding(k_spring=K_SPRING, press=0.05)], tick=tick)
    ctrl.reset(q[7:])
    for t in (0.0, 0.001):
        out = ctrl(q, v, BOTH, t, touching=BOTH)
    assert np.abs(out.tau_attractors["foot_land"]).max() == 0.0


@pytest.mark.parametrize("value", [-0.01, 0.2, math.nan])
def test_press_out_of_range_is_refused(value) -> None:
    with pytest.raises(ValidationError, match=r"press"):
        FootLanding().update(press=value)


def _after_diagonal_push(press: float | None) -> tuple[dict[str, float], tuple[str, ...]]:
    """`stand` pushed to the front left (16 N s over 0.1 s on the torso at 45 deg, 0.75x its
    feet-in-place limit), 3 s on: each sole's height [m] above where it stood, and the
    supports. The stepping's front margin off: the step then comes late, once the push has
    rolled the feet (with it the step comes sooner and this push ends on both feet, pressed
    or not)."""
    sim = simulation_from_scene(resolve_scene("stand"))
    sim.attractor("swing_foot").front_margin = 0.0
    if press is not None:
        sim.attractor("foot_land").press = press
    settle(sim)
    z0 = {k: float(p[2]) for k, p in feet_positions(sim).items()}
    sim.add_push(push_body(sim), 160.0 * np.array([math.sqrt(0.5), math.sqrt(0.5), 0.0]), 0.1)
    t_end = sim.time + 3.1
    while sim.time < t_end:
        assert sim.step() is not None, sim.status.message
    heights = {k: float(p[2]) - z0[k] for k, p in feet_positions(sim).items()}
    return heights, sim.read_state().contacts


def test_stand_ends_a_diagonal_push_on_both_feet() -> None:
    """Without a press the right foot, after its step, is left hovering (MinEff's gradient
    against the spring); with the scene's it is back on the floor, both soles supports."""
    assert simulation_from_scene(resolve_scene("stand")).attractor("foot_land").press > 0
    hovering, supports = _after_diagonal_push(0.0)
    assert hovering["r_sole"] > 0.008 and supports == ("l_sole",), (hovering, supports)
    landed, supports = _after_diagonal_push(None)
    assert max(abs(h) for h in landed.values()) < 0.005 and set(supports) == set(BOTH), (
        landed,
        supports,
    )
