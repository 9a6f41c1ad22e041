"""FootLanding's ``slide_speed``: a touching support that slides is pulled back to where it
stood; a sole released for a step (touching, no support) swings and is left alone, in the
Python tick and the compiled one alike."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import settled_stand
from wbmc.attractors import FootLanding
from wbmc.controller import WbmcController

BOTH = ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def standing():
    """The robot, (q, v) after 0.3 s of stand, and a velocity moving the left sole at
    ~0.5 m/s (the left leg's joints only)."""
    robot, q, v = settled_stand()
    v_slide = v.copy()
    for name in ("LHipSag", "LKneeSag"):
        v_slide[6 + robot.joint_names.index(name)] += 1.0  # [rad/s]
    return robot, q, v, v_slide


def _foot_land_torque(robot, tick, q, v, v_slide, contacts) -> np.ndarray:
    """FootLanding alone (slide_speed 0.07 m/s): a tick standing still on both soles (the
    touchdown poses), then one with the left sole moving, touching, ``contacts`` the supports."""
    ctrl = WbmcController(robot, [FootLanding(slide_speed=0.07)], tick=tick)
    ctrl.reset(q[7:])
    ctrl(q, v * 0.0, BOTH, 0.0, touching=BOTH)
    out = ctrl(q, v_slide, contacts, 0.001, touching=BOTH)
    return out.tau_attractors["foot_land"]


@pytest.mark.parametrize("tick", ["python", "compiled"])
def test_a_sliding_support_is_pulled_back_and_a_released_sole_is_not(standing, tick) -> None:
    robot, q, v, v_slide = standing
    support = _foot_land_torque(robot, tick, q, v, v_slide, BOTH)
    released = _foot_land_torque(robot, tick, q, v, v_slide, ("r_sole",))
    left_leg = [robot.joint_names.index(f"L{j}") for j in ("HipSag", "KneeSag", "AnkSag")]
    assert np.abs(support[left_leg]).max() > 1.0  # the sliding support: damped back
    assert np.abs(released).max() < 1e-12  # the released (swinging) sole: nothing


def test_the_compiled_slide_test_is_the_python_one(standing) -> None:
    robot, q, v, v_slide = standing
    for contacts in (BOTH, ("r_sole",)):
        a = _foot_land_torque(robot, "compiled", q, v, v_slide, contacts)
        b = _foot_land_torque(robot, "python", q, v, v_slide, contacts)
        assert np.abs(a - b).max() < 1e-9, contacts
