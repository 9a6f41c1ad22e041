"""A hand of a robot brought in by ``wbmc init`` reaches a target 20 cm in front of it within
3 cm while the robot stands (H1 and G1 as their publisher ships them), measured from MuJoCo's
site position, not the controller's."""

from __future__ import annotations

import pytest

from tests.robots import publisher_scene


@pytest.mark.parametrize("robot", ["h1", "g1"])
def test_a_hand_reaches_20_cm_in_front_within_3_cm(robot: str) -> None:
    from wbmc.app.init_robot import reach_error

    from wbmc.bringup import init_scene

    found = init_scene(publisher_scene(robot))
    assert found.hands, "no hand found"
    error, stood = reach_error(found.text, found.hands[0])
    assert stood, "the robot fell or a foot moved more than 1 cm"
    assert error is not None and error < 0.03, error


def test_the_reach_is_measured_after_standing(monkeypatch: pytest.MonkeyPatch) -> None:
    """The target is set once the robot has stood REACH_SETTLE_S (H1 rises 5 cm in its first
    2 s: a target set at once fell, before line soles were summed sideways)."""
    import wbmc.app.init_robot as init_robot

    from wbmc.bringup import init_scene

    calls: list[tuple[float, float]] = []
    real = init_robot._run_for

    def spy(sim, seconds):  # noqa: ANN001, ANN202
        calls.append((float(sim.time), float(seconds)))
        return real(sim, seconds)

    monkeypatch.setattr(init_robot, "_run_for", spy)
    found = init_scene(publisher_scene("g1"))
    init_robot.reach_error(found.text, found.hands[0])
    assert calls[0] == (0.0, init_robot.REACH_SETTLE_S) and init_robot.REACH_SETTLE_S >= 1.0
    assert calls[1] == (pytest.approx(init_robot.REACH_SETTLE_S, abs=2e-3), init_robot.REACH_S)
