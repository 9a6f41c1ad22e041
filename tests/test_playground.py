"""The playground at the server level, driving its GUI handles as a browser would."""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest
from browser import free_port, listening_on
from helpers import reset_and_wait, wait_until
from wbmc.app.playground import Playground, PlaygroundConfig


def sim_value(app, fn):
    return app.loop.submit(fn, wait=True)


def test_server_binds_loopback_only(app) -> None:
    port = app.server.get_port()
    addrs = listening_on(port)
    assert addrs and all(a.startswith("127.0.0.1") for a in addrs), addrs


def test_weight_slider_reaches_the_controller(app) -> None:
    app.gui.weight["mom_j"].value = math.log10(3.0)
    assert wait_until(
        lambda: abs(sim_value(app, lambda s: s.attractor("mom_j").weight) - 3.0) < 1e-9
    )
    app.gui.enabled["lin_mom_com"].value = False
    assert wait_until(lambda: not sim_value(app, lambda s: s.attractor("lin_mom_com").enabled))
    app.gui.params[("min_eff", "reading")].value = "effort_direction"
    assert wait_until(
        lambda: sim_value(app, lambda s: s.attractor("min_eff").reading) == "effort_direction"
    )
    reset_and_wait(app)
    assert sim_value(app, lambda s: s.attractor("mom_j").weight) == 1.0
    assert app.gui.weight["mom_j"].value == pytest.approx(0.0)  # the GUI shows the scene again
    assert app.gui.enabled["lin_mom_com"].value is True


def test_push_button_changes_the_base_velocity(app) -> None:
    reset_and_wait(app)
    assert wait_until(lambda: app.loop.snapshot().sim_time > 0.3)
    app.gui.push_mag.value = 80.0
    app.gui.push_dur.value = 0.1
    app.gui.push.value = "left"  # +y
    peak = 0.0
    t0 = app.loop.snapshot().sim_time
    wall0 = time.time()
    while app.loop.snapshot().sim_time < t0 + 0.5 and time.time() - wall0 < 120.0:
        peak = max(peak, sim_value(app, lambda s: float(s.data.qvel[1])))
        time.sleep(0.005)
    # [m/s] the torso was shoved sideways: 8 N s on COMAN's ~29 kg gives the CoM ~0.28 m/s,
    # the base (its pelvis) more: at least 0.15 m/s, well above the standing sway's 0.01
    assert peak > 0.15, peak
    assert wait_until(lambda: app.loop.snapshot().status.ok)


def drag_gizmo(app, site: str, position: np.ndarray) -> None:
    """Deliver the message a browser sends when the user drags a transform gizmo."""
    from viser import _messages

    msg = _messages.TransformControlsUpdateMessage(
        name=f"/targets/{site}", wxyz=(1.0, 0.0, 0.0, 0.0), position=tuple(position)
    )
    scene = app.server.scene
    loop = app.server._event_loop
    asyncio.run_coroutine_threadsafe(
        scene._handle_transform_controls_updates("test-client", msg), loop
    ).result(5)


def test_hand_target_moves_the_hand_and_release(app) -> None:
    reset_and_wait(app)
    hand0 = sim_value(app, lambda s: s.data.site("r_wrist").xpos.copy())
    target = hand0 + np.array([0.06, 0.0, 0.06])
    drag_gizmo(app, "r_wrist", target)
    assert wait_until(lambda: sim_value(app, lambda s: s.attractor("ee_r_wrist").enabled))
    assert app.gui.enabled["ee_r_wrist"].value is True
    t0 = app.loop.snapshot().sim_time
    assert wait_until(lambda: app.loop.snapshot().sim_time > t0 + 3.0, timeout=120.0)
    hand = sim_value(app, lambda s: s.data.site("r_wrist").xpos.copy())
    assert np.linalg.norm(hand - target) < 0.02, hand  # within 3 s of sim time
    app.release_target("r_wrist")
    assert wait_until(lambda: not sim_value(app, lambda s: s.attractor("ee_r_wrist").enabled))
    # a target set without the gizmo (a scene event, another tool): the gizmo follows it
    left = sim_value(app, lambda s: s.data.site("l_wrist").xpos.copy()) + [0.05, 0.0, 0.05]
    assert app.set_target("l_wrist", left)
    assert wait_until(
        lambda: (
            np.linalg.norm(np.array(app.view("targets").handles["ee_l_wrist"].position) - left)
            < 1e-6
        )
    )
    app.release_target("l_wrist")


def test_pause_step_resume_buttons(app) -> None:
    app.gui.pause.value = True
    assert wait_until(lambda: app.loop.snapshot().paused)
    t = sim_value(app, lambda s: s.time)
    for _ in range(20):  # 20 turns of the loop, paused
        app.loop.submit(lambda s: None, wait=True)
    assert sim_value(app, lambda s: s.time) == t
    app.gui.step.value = True
    assert wait_until(lambda: sim_value(app, lambda s: s.time) >= t + 0.0099)
    app.gui.resume.value = True
    assert wait_until(lambda: sim_value(app, lambda s: s.time) > t + 0.1)


def test_bad_values_refused_with_a_notice_and_the_loop_keeps_running(app) -> None:
    n0 = len(app.notices)
    assert not app.set_attractor("mom_j", "weight", float("nan"), check=lambda w: "not finite")
    assert not app.set_target("l_wrist", np.array([np.nan, 0.0, 0.5]))
    assert not app.set_target("l_wrist", np.array([50.0, 0.0, 0.5]))  # unreachable, far away
    assert not app.push(0.0, float("inf"), 0.1)
    app.gui.params[("jlim", "margin")].value = 0.9  # outside [0, 0.5]
    app.gui.params[("lin_mom_com", "v_ref")].value = (float("nan"), 0.0, 0.0)
    assert len(app.notices) >= n0 + 6
    assert any("v_ref" in n for n in list(app.notices)[n0:])
    v_ref = sim_value(app, lambda s: s.attractor("lin_mom_com").v_ref.copy())
    np.testing.assert_array_equal(v_ref, 0.0)
    assert any("margin" in n for n in list(app.notices)[n0:])
    assert sim_value(app, lambda s: s.attractor("jlim").margin) == pytest.approx(0.174)
    assert app.gui.params[("jlim", "margin")].value == pytest.approx(0.174)  # GUI reverted
    t = app.loop.snapshot().sim_time
    assert wait_until(lambda: app.loop.snapshot().sim_time > t + 0.1)
    assert app.loop.snapshot().status.ok
    assert app.loop.exceptions == 0


def test_scene_dropdown_switches_scene(app) -> None:
    app.gui.scene.value = "bent_knees"
    knee = app.joint_names.index("RKneeSag")
    assert wait_until(
        lambda: abs(sim_value(app, lambda s: float(s.read_state().q_joints[knee])) - 1.0) < 0.05
    )
    assert sim_value(app, lambda s: s.keyframe) == "bent_knees"
    app.gui.scene.value = "stand"
    assert wait_until(lambda: sim_value(app, lambda s: s.keyframe) == "stand")


def test_a_fall_is_reported_and_reset_recovers(app) -> None:
    reset_and_wait(app)
    assert app.push(0.0, 400.0, 0.6)
    assert wait_until(lambda: app.loop.snapshot().status.fell, timeout=10.0)
    assert wait_until(lambda: "fell" in app.gui.status.content)
    reset_and_wait(app)
    assert wait_until(lambda: app.loop.snapshot().status.ok and app.loop.snapshot().sim_time > 0.1)
    assert "fell" not in app.gui.status.content or wait_until(
        lambda: "fell" not in app.gui.status.content
    )


def test_embedded_rerun_binds_loopback_and_streams(tmp_path, monkeypatch) -> None:
    """Every port the app opens (viser, Rerun gRPC, Rerun web viewer) listens on 127.0.0.1."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    cfg = PlaygroundConfig(
        port=free_port(), rerun="embedded", rerun_grpc_port=free_port(), rerun_web_port=free_port()
    )
    pg = Playground(cfg)
    pg.start()
    try:
        for port in (pg.server.get_port(), cfg.rerun_grpc_port, cfg.rerun_web_port):
            addrs = wait_until(lambda p=port: listening_on(p))
            assert addrs and all(a.startswith("127.0.0.1") for a in addrs), (port, addrs)
        assert pg.rerun_urls is not None and "127.0.0.1" in pg.rerun_urls.web
        assert wait_until(lambda: pg.loop.snapshot().sim_time > 0.3)
        assert pg.loop.exceptions == 0
    finally:
        pg.stop()


def test_soak_findings_are_refused_and_reverted(app) -> None:
    """Inputs the soak found: each is refused, the GUI shows the value in use again."""
    reset_and_wait(app)
    n0 = len(app.notices)
    app.gui.weight["mom_j"].value = 400.0  # log10 weight far out of range (10^400 overflows)
    app.gui.params[("min_eff", "reading")].value = "bogus"
    app.gui.params[("ang_mom_com", "l_ref")].value = (0.0, 50.0, 0.0)
    app.gui.scene.value = "no_such_scene"
    assert len(app.notices) >= n0 + 4
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(0.0))
    assert app.gui.params[("min_eff", "reading")].value == "gradient"
    assert tuple(app.gui.params[("ang_mom_com", "l_ref")].value) == (0.0, 0.0, 0.0)
    assert app.gui.scene.value == "stand"
    assert sim_value(app, lambda s: s.attractor("mom_j").weight) == 1.0
    assert sim_value(app, lambda s: s.attractor("min_eff").reading) == "gradient"
    # a refused drag puts the gizmo back
    drag_gizmo(app, "l_wrist", np.array([np.nan, 0.0, 0.5]))
    assert wait_until(
        lambda: np.all(np.isfinite(app.view("targets").handles["ee_l_wrist"].position))
    )
    t = app.loop.snapshot().sim_time
    assert wait_until(lambda: app.loop.snapshot().sim_time > t + 0.1)
    assert app.loop.exceptions == 0


def test_a_failing_step_pauses_once_and_reset_runs_again(app) -> None:
    reset_and_wait(app)
    app.loop.submit(lambda s: setattr(s.attractor("mom_j"), "gain", "bad"), wait=True)
    assert wait_until(lambda: app.loop.snapshot().paused)
    n = app.loop.exceptions
    app.gui.step.value = True  # 10 steps asked: the first fails, the rest are dropped
    assert wait_until(lambda: app.loop.exceptions >= n + 1)
    for _ in range(2):  # two requests answered: the loop went round after the steps
        app.loop.submit(lambda s: None, wait=True)
    assert app.loop.exceptions == n + 1
    reset_and_wait(app, resume=False)  # the scene's attractors come back; an automatic pause ends
    t = app.loop.snapshot().sim_time
    assert wait_until(lambda: app.loop.snapshot().sim_time > t + 0.1)
    assert not app.loop.snapshot().paused


def test_clicking_a_link_pushes_that_link(app) -> None:
    """Every drawn geom is clickable; a click pushes its body away from the viewer."""
    assert all(h._impl.click_cb for h in app.view("robot").view.geoms.values())
    reset_and_wait(app)
    app.gui.push_mag.value = 30.0
    app.gui.push_dur.value = 0.5
    pushed = []

    def spy(sim):
        pushed.extend((p.body, p.force_world.copy()) for p in sim.pushes)

    app.page.click("RElb", (0.0, 1.0, -0.5))  # as the click handler of a forearm geom
    assert wait_until(lambda: (app.loop.submit(spy, wait=True), pushed)[1])
    body, force = pushed[0]
    assert body == "RElb"
    np.testing.assert_allclose(force, [0.0, 30.0, 0.0], atol=1e-9)  # horizontal, 30 N
    app.gui.click.value = "nothing"
    n = len(app.notices)
    app.page.click("RElb", (0.0, 1.0, 0.0))
    assert len(app.notices) == n
