"""Stepping in the page, without a browser: the *stepping* switch turns the stepping attractor
(swing_foot) of the robot the board edits on and off through the server's checked commands
(a value the switch does not offer is refused), and the floor drawing (capture point,
feet-in-place region, planned footstep) appears exactly when the snapshot's stepping overlay
says so; a robot without the attractor (the quadruped) gets a disabled switch and no drawing."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
import pytest
from helpers import as_a_browser, reset_and_wait, running_playground, wait_for, wait_until
from wbmc.app.playground import Playground
from wbmc.app.playground.views.stepping import (
    ABSENT_TEXT,
    OFF_TEXT,
    SoleOutlines,
    readout,
    stepping_view,
)

from wbmc.loop import AttractorView, Snapshot
from wbmc.model import load_robot
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.snapshot import stepping_overlay

NAME = "swing_foot"  # the stepping attractor's name (its kind) in push_step
NODES = ("capture_point", "region", "footstep")


@pytest.fixture(scope="module")
def app() -> Iterator[Playground]:
    with running_playground("push_step", min_sim_time=0.05) as playground:
        yield playground


# --- the pure parts -----------------------------------------------------------------------
def test_the_footstep_outline_is_the_sole_box_under_the_foot() -> None:
    """Centred on a sole's box, the outline is that box's bottom corners on the floor (from
    MuJoCo's own geom pose, an independent computation), for both soles and a turned foot."""
    robot = load_robot()
    mj = robot.mj
    data = mujoco.MjData(mj)
    mujoco.mj_resetDataKeyframe(mj, data, mj.key("stand").id)
    yaw = 0.4  # turn the whole robot about z: the outline turns with the foot
    data.qpos[3:7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    mujoco.mj_kinematics(mj, data)
    outlines = SoleOutlines()
    outlines.set_model(mj)
    assert len(robot.soles) == 2
    for site in robot.soles:
        from wbmc.contacts import foot_geom

        g = mj.geom(foot_geom(mj, site)).id
        hx, hy, hz = mj.geom_size[g]
        rot = data.geom_xmat[g].reshape(3, 3)
        local = np.array([[hx, hy, -hz], [-hx, hy, -hz], [-hx, -hy, -hz], [hx, -hy, -hz]])
        corners = (data.geom_xpos[g] + local @ rot.T)[:, :2]
        centre = corners.mean(axis=0)
        got = outlines.outline(site, centre, data.xquat)
        assert got.shape == (4, 2)
        np.testing.assert_allclose(got, corners, atol=2e-3)  # (the stand's sole tilt: < 2 mm)
        # elsewhere: the same shape, moved
        moved = outlines.outline(site, centre + (0.1, -0.2), data.xquat)
        np.testing.assert_allclose(moved - got, np.tile((0.1, -0.2), (4, 1)), atol=1e-12)
    circle = outlines.outline("no_such_site", np.zeros(2), data.xquat)  # not a box foot
    np.testing.assert_allclose(np.linalg.norm(circle, axis=1), 0.05)


def test_the_snapshot_takes_the_overlay_only_when_on() -> None:
    """``Snapshot.stepping`` (:func:`stepping_overlay`, in the loop thread): the attractor's own
    overlay of this tick, the footstep from the tick a step is chosen; None while it is off."""
    sim = simulation_from_scene(resolve_scene("push_step"))
    stepper = sim.attractor(NAME)
    sim.step()
    first = stepping_overlay(sim)
    assert first is not None and first["steps"] == 0 and first["footstep"] is None
    while sim.time < 0.5:
        sim.step()
    fresh = stepping_overlay(sim)
    np.testing.assert_array_equal(fresh["capture_point"], stepper.overlay()["capture_point"])
    np.testing.assert_array_equal(fresh["region"], stepper.overlay()["region"])
    assert len(fresh["region"]) >= 4  # standing: the two soles' hull shrunk by the margin
    while not stepper.stepping and sim.time < 2.0:
        sim.step()
    assert stepper.stepping, "no step chosen by 2 s"
    chosen = stepping_overlay(sim)  # the tick the step was chosen: the footstep at once
    assert chosen["footstep"] is not None and chosen["swing"] == stepper.overlay()["swing"]
    stepper.update(enabled=False)
    assert stepping_overlay(sim) is None


def _snap(values: dict[str, Any] | None, stepping: dict[str, Any] | None) -> Snapshot:
    views = () if values is None else (AttractorView(NAME, NAME, values),)
    return Snapshot(attractors=views, stepping=stepping)


def test_the_readout_says_steps_taken_and_which_foot_swings() -> None:
    assert readout(_snap(None, None)) == ABSENT_TEXT
    assert readout(_snap({"enabled": False}, None)) == OFF_TEXT
    idle = {"capture_point": None, "region": np.zeros((0, 2)), "footstep": None, "swing": None,
            "steps": 2}  # fmt: skip
    assert readout(_snap({"enabled": True}, idle)) == "steps taken: 2"
    swing = {**idle, "footstep": np.zeros(2), "swing": "sole_x", "steps": 0}
    assert readout(_snap({"enabled": True}, swing)) == "steps taken: 0  \nstepping: swing sole_x"
    # robot B's, when the board edits B
    b = _snap({"enabled": True}, swing)
    a = Snapshot(attractors=(), b=b, editing="b")
    assert readout(a) == readout(b)
    assert stepping_view(b.attractors) is b.attractors[0] and stepping_view(()) is None


def test_after_a_fall_the_readout_no_longer_says_a_foot_swings() -> None:
    from dataclasses import replace

    from wbmc.sim import SimStatus

    swing = {"capture_point": None, "region": np.zeros((0, 2)), "footstep": np.zeros(2),
             "swing": "l_sole", "steps": 1}  # fmt: skip
    snap = _snap({"enabled": True}, swing)
    assert "stepping: swing l_sole" in readout(snap)
    fell = replace(snap, status=SimStatus(fell=True, message="fell", fell_at=1.2))
    assert readout(fell) == "steps taken: 1"
    diverged = replace(snap, status=SimStatus(diverged=True, message="diverged"))
    assert readout(diverged) == "steps taken: 1"


# --- the page -------------------------------------------------------------------------------
def snap(app: Playground) -> Snapshot:
    return app.loop.snapshot()


def enabled_in_sim(app: Playground, robots: str = "a") -> bool:
    return bool(app.loop.submit(lambda s: s.attractor(NAME).enabled, wait=True, robots=robots))


def drawn(app: Playground, n: int = 4) -> None:
    """Wait until the render thread has drawn ``n`` more snapshots (the view draws at 20 Hz,
    the render thread at 40: every other one at least)."""
    serial = snap(app).serial
    assert wait_until(lambda: app._last_serial >= serial + 2 * n, timeout=60.0)
    assert wait_until(lambda: app._last_serial >= snap(app).serial, timeout=60.0)


def visible(app: Playground) -> dict[str, bool]:
    nodes = app.view("stepping").nodes.nodes
    return {n: bool(nodes[n].visible) if n in nodes else False for n in NODES}


def test_the_attractor_is_on_the_board_and_in_the_torque_view(app: Playground) -> None:
    assert NAME in app.gui.weight and NAME in app.gui.enabled
    assert app.gui.enabled[NAME].value is True  # push_step has it on
    assert "Step" in app.gui.torque.options  # its rings (the board's short name)
    assert app.gui.stepping.value is True and not app.gui.stepping.disabled


def test_the_switch_turns_the_attractor_off_and_on_in_the_server(app: Playground) -> None:
    reset_and_wait(app)
    assert enabled_in_sim(app)
    app.gui.stepping.value = False  # a click
    assert wait_until(lambda: not enabled_in_sim(app), timeout=30.0)
    assert wait_until(lambda: app.gui.enabled[NAME].value is False)  # the board follows
    assert wait_until(lambda: snap(app).stepping is None)  # nothing taken in the loop
    drawn(app)
    assert visible(app) == dict.fromkeys(NODES, False)
    assert app.gui.stepping_readout.content == OFF_TEXT
    app.gui.stepping.value = True
    assert wait_until(lambda: enabled_in_sim(app), timeout=30.0)
    assert wait_until(lambda: app.gui.enabled[NAME].value is True)
    # and the board's switch moves this one
    app.gui.enabled[NAME].value = False
    assert wait_until(lambda: app.gui.stepping.value is False, timeout=30.0)
    assert not enabled_in_sim(app)
    app.gui.enabled[NAME].value = True
    assert wait_until(lambda: app.gui.stepping.value is True, timeout=30.0)
    assert enabled_in_sim(app)


def test_a_value_the_switch_does_not_offer_is_refused(app: Playground) -> None:
    """From a browser's websocket: values that are not booleans change nothing; ``false``
    turns stepping off. Past viser's own check, the view's refuses with the engine's message
    and shows the value in use again."""
    reset_and_wait(app)
    serial = snap(app).serial
    switch = app.gui.stepping
    as_a_browser(app, [
        ([(switch, v) for v in ("yes", 1, None, 0.5)],
         lambda: snap(app).serial > serial + 4),  # (taken or not)
        ([], lambda: switch.value is True and enabled_in_sim(app)),  # nothing changed
        ([(switch, False)],
         lambda: not enabled_in_sim(app) and app.gui.enabled[NAME].value is False),
        ([(switch, True)], lambda: enabled_in_sim(app) and app.gui.enabled[NAME].value is True),
    ])  # fmt: skip
    drawn(app, 2)
    view = app.view("stepping")
    for bad in ("yes", 1, None, float("nan")):
        n0 = len(app.notices)
        view._switched(bad)  # what the switch's callback does with a value viser let through
        assert len(app.notices) == n0 + 1
        text = list(app.notices)[-1]
        assert "Value refused" in text and f"{NAME}.enabled: must be a boolean" in text, text
        assert app.gui.stepping.value is True  # the value in use, shown again
    drawn(app, 2)
    assert enabled_in_sim(app) and snap(app).attractor(NAME).values["enabled"] is True


def test_a_click_is_the_value_its_message_set(app: Playground) -> None:
    """The render thread shows the value in use on the switch (``observe``, before the click's
    request is queued) right after viser stored the browser's value and before the callback
    runs: the click still turns stepping off, and on again."""
    reset_and_wait(app)
    switch = app.gui.stepping

    async def shown_in_use(_event: Any) -> None:  # the render thread's write, just then
        on = enabled_in_sim(app)
        app.sync.write(lambda: setattr(switch, "value", on))

    switch._impl.update_cb.insert(0, shown_in_use)  # before the view's own callbacks
    try:
        as_a_browser(app, [
            # (the switch then shows the value in use, off, as a browser sees it before the
            # next click: viser drops a message that changes nothing)
            ([(switch, False)], lambda: not enabled_in_sim(app) and switch.value is False),
            ([(switch, True)], lambda: enabled_in_sim(app)),
        ])  # fmt: skip
    finally:
        switch._impl.update_cb.remove(shown_in_use)


def test_the_drawing_follows_the_overlay_through_a_step(app: Playground) -> None:
    """The push at 1 s: before it the capture point and the region are drawn, no footstep;
    held where a step is chosen, the footstep too (an outline around the planned sole centre)
    and the readout names the swing foot; after the touchdown the footstep goes and the step
    is counted. Off, nothing is drawn."""
    loop = app.loop
    previous = loop.on_step
    armed: list[float] = []  # [s] sim time the watch started at (the scene's start)
    early: list[float] = []  # ... of the hold before the push
    held_at: list[float] = []  # ... of the hold at the tick a step is chosen
    counted_at: list[float] = []  # ... of the tick the step was counted

    def watch(sim: Any, res: Any) -> None:  # in the loop thread, after each step
        if previous is not None:
            previous(sim, res)
        if not armed:  # from the scene's start on (after the reset)
            if sim.time < 0.1:
                armed.append(sim.time)
            return
        stepper = sim.attractor(NAME)
        if not early and sim.time >= 0.5:
            early.append(sim.time)
            loop.paused = True  # the loop thread's own flag: held before the push
        if not held_at and stepper.stepping:
            held_at.append(sim.time)
            loop.paused = True  # held at the step's start
        if held_at and not counted_at and stepper.steps_taken >= 1:
            counted_at.append(sim.time)

    loop.on_step = watch
    try:
        reset_and_wait(app)
        before = wait_for(lambda: snap(app), lambda s: s.paused and early, 120.0, "0.5 s")
        assert before.stepping is not None and before.stepping["footstep"] is None
        assert before.stepping["steps"] == 0
        drawn(app)
        assert visible(app) == {"capture_point": True, "region": True, "footstep": False}
        loop.resume()
        held = wait_for(lambda: snap(app), lambda s: s.paused and held_at, 180.0, "a step")
        assert 1.0 <= held_at[0] < 1.6, held_at  # chosen after the push at 1 s
        ov = held.stepping
        assert ov["footstep"] is not None and ov["swing"] in loop.sim.robot.soles
        drawn(app)
        assert visible(app) == dict.fromkeys(NODES, True)
        view = app.view("stepping")
        assert view.footstep_drawn_at == pytest.approx(held.sim_time)
        node = view.nodes.nodes["footstep"]
        corners = np.asarray(node.points)[:, 0, :]  # the segments' starts: the outline's corners
        np.testing.assert_allclose(corners[:, :2].mean(axis=0), ov["footstep"], atol=1e-6)
        assert np.all(np.abs(corners[:, 2] - 0.0018) < 1e-6)  # on the floor
        cp = np.asarray(view.nodes.nodes["capture_point"].position)
        np.testing.assert_allclose(cp[:2], ov["capture_point"], atol=1e-6)
        assert f"stepping: swing {ov['swing']}" in app.gui.stepping_readout.content
        assert "steps taken: 0" in app.gui.stepping_readout.content
        # on: the step is taken (counted at the touchdown) and the footstep goes
        loop.resume()
        wait_for(lambda: snap(app), lambda s: s.stepping is not None and
                 s.stepping["steps"] >= 1, 180.0, "the step taken")  # fmt: skip
    finally:
        loop.on_step = previous
    values = held.attractor(NAME).values  # counted by swing_s + land_timeout
    within = values["swing_s"] + values["land_timeout"] + 0.002
    assert counted_at and counted_at[0] - held_at[0] <= within, (held_at, counted_at)
    loop.pause()
    wait_for(lambda: snap(app), lambda s: s.paused, 30.0, "paused")
    drawn(app)
    if snap(app).stepping["footstep"] is None:  # (not a second step already)
        assert not visible(app)["footstep"]
    assert "steps taken: " in app.gui.stepping_readout.content
    assert int(app.gui.stepping_readout.content.split("steps taken: ")[1].split()[0]) >= 1
    # off: nothing drawn, even paused
    app.gui.stepping.value = False
    assert wait_until(lambda: snap(app).stepping is None, timeout=30.0)
    drawn(app)
    assert visible(app) == dict.fromkeys(NODES, False)
    app.gui.stepping.value = True
    assert wait_until(lambda: enabled_in_sim(app), timeout=30.0)
    loop.resume()


def test_the_switch_follows_the_robot_the_board_edits(app: Playground) -> None:
    reset_and_wait(app)
    app.gui.compare.value = True  # a click: robot B from this moment
    assert wait_until(lambda: snap(app).b is not None, timeout=60.0)
    app.gui.board_edits.value = "B"
    assert wait_until(lambda: snap(app).editing == "b", timeout=30.0)
    app.gui.stepping.value = False
    assert wait_until(lambda: not enabled_in_sim(app, robots="edited"), timeout=30.0)
    assert enabled_in_sim(app, robots="a")  # A keeps its stepping
    assert wait_until(lambda: snap(app).b.stepping is None and snap(app).stepping is not None)
    assert wait_until(lambda: app.gui.stepping_readout.content == OFF_TEXT)  # B's
    app.gui.board_edits.value = "A"  # the switch shows A's value again
    assert wait_until(lambda: snap(app).editing == "a", timeout=30.0)
    assert wait_until(lambda: app.gui.stepping.value is True, timeout=30.0)
    assert wait_until(lambda: app.gui.stepping_readout.content.startswith("steps taken"))
    app.gui.keep_a.value = True
    assert wait_until(lambda: snap(app).b is None, timeout=30.0)


def test_a_robot_without_the_attractor_gets_a_disabled_switch_and_no_drawing(
    app: Playground,
) -> None:
    resets = snap(app).resets
    assert app.load_scene("quadruped")
    assert wait_until(lambda: app._last_resets == snap(app).resets > resets, timeout=60.0)
    assert wait_until(lambda: snap(app).sim_time > 0.1, timeout=60.0)
    drawn(app)
    assert app.gui.stepping.disabled and app.gui.stepping.value is False
    assert app.gui.stepping_readout.content == ABSENT_TEXT
    assert snap(app).stepping is None and NAME not in app.gui.enabled
    assert visible(app) == dict.fromkeys(NODES, False)
    assert not any(view == "stepping" for view, _ in app.page._failed)  # no error drawing
    n0 = len(app.notices)
    app.gui.stepping.value = True  # a raw client's click on the disabled switch
    assert wait_until(lambda: len(app.notices) > n0, timeout=30.0)
    assert "no stepping attractor" in list(app.notices)[-1]
    assert wait_until(lambda: app.gui.stepping.value is False)
    resets = snap(app).resets
    assert app.load_scene("push_step")  # back: the switch on again
    assert wait_until(lambda: app._last_resets == snap(app).resets > resets, timeout=60.0)
    assert wait_until(lambda: app.gui.stepping.value is True and not app.gui.stepping.disabled)
