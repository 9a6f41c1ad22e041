"""A hand of a robot brought in by ``wbmc init`` reaches a target 20 cm in front of it within
3 cm while the robot stands (H1 and G1 as their publisher ships them), measured from MuJoCo's
site position, not the controller's."""

from __future__ import annotations

import pytest

from tests.robots import publisher_scene


@pytest.mark.parametrize("robot", ["h1", "g1"])
def test_a_hand_reaches_20_cm_in_front_within_3_cm(robot: str) -> None:
    from app.init_robot import reach_error
    from wbmc.bringup import init_scene

    found = init_scene(publisher_scene(robot))
    assert found.hands, "no hand found"
    error, stood = reach_error(found.text, found.hands[0])
    assert stood, "the robot fell or a foot moved more than 1 cm"
    assert error is not None and error < 0.03, error


def test_the_reach_is_measured_after_standing(monkeypatch: pytest.MonkeyPatch) -> None:
    """(the target is set 2 s into the run: set at once, H1 still rising 5 cm falls)"""
    import app.init_robot as init_robot
    from wbmc.bringup import init_scene

    monkeypatch.setattr(init_robot, "REACH_SETTLE_S", 0.0)
    found = init_scene(publisher_scene("h1"))
    error, stood = init_robot.reach_error(found.text, found.hands[0])
    assert error is None and not stood
