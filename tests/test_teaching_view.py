"""At the server level: the weights board, presets, scene files, slow motion, the torque
view, the joint plot and the projection bars, driving the GUI handles as a browser would."""

from __future__ import annotations

import math
import queue

import numpy as np
import pytest
from helpers import paced_steps, wait_until
from wbmc.app.playground.views.push import CLICK_MODES
from wbmc.app.playground.views.torque_rings import RING_FULL_TURN_NM, RING_RADIUS_M

from wbmc.scene import list_presets, parse_scene_text, simulation_from_scene


def settled(app) -> None:
    """Wait until the GUI shows the scene the loop runs (after a reset or a switch)."""
    assert wait_until(lambda: app._last_resets == app.loop.snapshot().resets)


def sim_value(app, fn):
    return app.loop.submit(fn, wait=True)


class FakeClient:
    """Stands for the browser that clicked: records the files sent to it."""

    def __init__(self) -> None:
        self.files: list[tuple[str, bytes]] = []

    def send_file_download(self, name: str, content: bytes, *args, **kwargs) -> None:
        self.files.append((name, content))


def test_the_board_has_a_row_per_attractor_with_its_share(app) -> None:
    settled(app)
    names = [a.name for a in app.loop.snapshot().attractors]
    assert set(app.gui.weight) == set(app.gui.enabled) == set(names)
    for name, slider in app.gui.weight.items():
        w = app.loop.snapshot().attractor(name).values["weight"]
        assert slider.value == pytest.approx(math.log10(w))  # the slider moves in log10 w
        assert slider.label == f"w {w:.3g}"  # and shows the weight itself
    rows = app.view("board").shares.rows

    def shares_shown():
        values = [float(bar.value) for _, _, bar in rows.values()]
        return values if sum(values) > 50 else None

    values = wait_until(shares_shown)
    assert values and sum(values) == pytest.approx(100.0, abs=len(values) * 1.0)
    switch, _, _ = rows["min_eff"]
    assert switch.label.startswith("MinEff") and switch.label.endswith("%")


def test_a_weight_change_relabels_its_slider(app) -> None:
    settled(app)
    app.gui.weight["mom_j"].value = math.log10(3.2)
    assert wait_until(lambda: app.gui.weight["mom_j"].label == "w 3.2")
    app.gui.weight["mom_j"].value = 0.0
    assert wait_until(lambda: app.gui.weight["mom_j"].label == "w 1")


def test_presets_load_their_scene(app) -> None:
    presets = dict(list_presets(app.cfg.scenes_dir))
    assert len(presets) >= 6 and {"Eq. 17 (Sec. III)", "Eq. 18 (Sec. IV)", "GC only"} <= set(
        presets
    )
    resets = app.loop.snapshot().resets
    app.view("presets").choose("GC only")
    assert wait_until(lambda: app.loop.snapshot().resets > resets)
    settled(app)
    assert app.scene_path.stem == presets["GC only"].stem
    assert app.gui.scene.value == presets["GC only"].stem
    weights = sim_value(app, lambda sim: {a.name: (a.weight, a.enabled) for a in sim.attractors})
    for name, (w, on) in weights.items():
        assert not on or w == 0.0, name  # gravity compensation alone
        assert app.gui.enabled[name].value is on
    n = len(app.notices)
    app.view("presets").choose("no such preset")
    assert len(app.notices) == n + 1 and "Preset refused" in list(app.notices)[-1]
    app.load_scene("stand")
    settled(app)


def test_save_as_scene_gives_a_file_the_loader_accepts(app) -> None:
    settled(app)
    app.gui.weight["mom_j"].value = math.log10(2.5)
    app.gui.params[("jlim", "margin")].value = 0.2
    assert wait_until(
        lambda: sim_value(app, lambda sim: sim.attractor("jlim").margin) == pytest.approx(0.2)
    )
    client = FakeClient()
    app.commands.save_scene(client)
    assert wait_until(lambda: client.files)  # sent by the render thread
    name, content = client.files[0]
    assert name.endswith(".toml")
    scene = parse_scene_text(content.decode("utf-8"), name)
    sim = simulation_from_scene(scene)
    assert sim.attractor("mom_j").weight == pytest.approx(2.5)
    assert sim.attractor("jlim").margin == pytest.approx(0.2)
    app.load_scene("stand")
    settled(app)


def test_a_bad_scene_file_gets_the_loaders_message_and_a_good_one_runs(app) -> None:
    settled(app)
    running = app.scene_path
    n = len(app.notices)
    stand = (app.cfg.scenes_dir / "stand.toml").read_text()
    bad = stand.replace("weight = 1.0", "weight = -1.0", 1).encode()  # min_eff's
    assert not app.commands.load_scene_file("bad.toml", bad)
    assert len(app.notices) == n + 1
    message = list(app.notices)[-1]
    assert "Scene file refused" in message and "attractors.min_eff.weight" in message
    assert app.scene_path == running  # the running scene goes on
    assert not app.commands.load_scene_file("x.toml", b"\xff\xfe not text")
    assert "not UTF-8" in list(app.notices)[-1]
    assert not app.commands.load_scene_file("big.toml", b"#" * (65 * 1024))
    assert "at most" in list(app.notices)[-1]

    good = (
        (app.cfg.scenes_dir / "stand.toml")
        .read_text()
        .replace('name = "stand"', 'name = "my_stand"')
    )
    resets = app.loop.snapshot().resets
    assert app.commands.load_scene_file("mine.toml", good.encode())
    assert wait_until(lambda: app.loop.snapshot().resets > resets)
    settled(app)
    shown = "my_stand (uploaded)"  # marked as uploaded
    assert shown in app.gui.scene.options and app.gui.scene.value == shown
    assert app.load_scene(shown)  # and it can be chosen again from the list
    settled(app)
    app.load_scene("stand")
    settled(app)


def test_speed_is_validated_and_shown(app) -> None:
    settled(app)
    n = len(app.notices)
    app.view("simulation").set_speed(0.01)
    assert len(app.notices) == n + 1 and "Speed refused" in list(app.notices)[-1]
    app.view("simulation").set_speed(0.25)
    assert wait_until(lambda: app.loop.snapshot().speed == 0.25)
    assert wait_until(lambda: "speed 0.25x" in app.gui.status.content)
    # slow motion: the pacing grants 0.25 s of sim time (250 steps) per second of its clock
    dt = app.loop.sim.model.opt.timestep
    assert abs(paced_steps(app.loop, 0.2) - round(0.25 * 0.2 / dt)) <= 1
    t0 = app.loop.snapshot().sim_time
    assert wait_until(lambda: app.loop.snapshot().sim_time > t0)  # and it runs
    app.view("simulation").set_speed(1.0)
    assert wait_until(lambda: app.loop.snapshot().speed == 1.0)
    assert abs(paced_steps(app.loop, 0.2) - round(0.2 / dt)) <= 1


def test_torque_rings_follow_the_selector(app) -> None:
    settled(app)
    drawn: list[tuple[np.ndarray, np.ndarray]] = []
    view = app.view("torque_rings").torque_view
    original = view.draw

    def spy(segments, colors):
        drawn.append((segments.copy(), colors.copy()))
        original(segments, colors)

    view.draw = spy
    try:
        app.gui.torque.value = "GC"
        assert wait_until(lambda: drawn and "gravity compensation" in app.gui.legend.content)
        drawn.clear()
        assert wait_until(lambda: drawn)
        segments, colors = drawn[-1]
        assert len(segments) > 0 and np.all(colors == 0)  # GC is black
        # every arc point lies on its ring: RING_RADIUS_M from some joint anchor
        snap = app.loop.snapshot()
        anchors = snap.joint_anchor[app.view("torque_rings").joint_ids]
        d = np.linalg.norm(segments[:, 0, None, :] - anchors[None], axis=2).min(axis=1)
        assert np.mean(np.abs(d - RING_RADIUS_M) < 0.02) > 0.5  # arcs (arrowheads aside)
        app.gui.torque.value = "dominant"
        assert wait_until(lambda: "MinEff" in app.gui.legend.content)
        assert f"{RING_FULL_TURN_NM:g} N m" in app.gui.legend.content
        app.gui.torque.value = "off"
        assert wait_until(lambda: app.gui.legend.content == "")
    finally:
        view.draw = original
        app.gui.torque.value = "dominant"


def test_the_joint_plot_follows_the_joint_selector_and_clicks(app) -> None:
    settled(app)
    renderer = app.view("joint_plot")
    app.gui.joint.value = "RKneeSag"
    assert wait_until(lambda: renderer.plot.title.startswith("RKneeSag"))
    assert wait_until(lambda: len(renderer.plot.data[0]) > 10)
    labels = [s["label"] for s in renderer.plot.series]
    assert labels[0] == "t [s]" and "MinEff" in labels and "GC" in labels and "total" in labels
    knee = renderer.plot.data
    app.gui.click.value = CLICK_MODES[1]  # clicking the robot plots its joint
    try:
        app.page.click("LLowLeg", (0.0, 1.0, 0.0))  # the left shin: the left knee
        assert wait_until(lambda: app.gui.joint.value == "LKneeSag")
        assert wait_until(lambda: renderer.plot.title.startswith("LKneeSag"))
        i = app.joint_names.index("LKneeSag")
        gc = [k for k, g in enumerate(renderer.history.groups) if g == "gc"][0]

        def shows_left_knee():
            t, *series = renderer.plot.data
            ref = renderer.history.series(i)
            return len(t) > 10 and np.allclose(series[gc][-5:], ref[1 + gc][-len(t) :][-5:])

        assert wait_until(shows_left_knee)
        assert not np.array_equal(renderer.plot.data[1 + gc], knee[1 + gc])
    finally:
        app.gui.click.value = CLICK_MODES[0]


def test_projection_bars_show_an_attractors_request_and_its_torque(app) -> None:
    settled(app)
    app.gui.projection_of.value = "mom_j"
    assert wait_until(lambda: "<svg" in app.gui.projection.content, timeout=30)
    content = app.gui.projection.content
    assert "MomJ" in content and "RKneeSag" in content and "base part" in content
    app.gui.projection_of.value = "none"
    assert wait_until(lambda: app.gui.projection.content == "")


def test_downloads_queue_is_drained_by_the_render_thread(app) -> None:
    client = FakeClient()
    app.commands.downloads.put((client, "x.toml", b"x"))
    assert wait_until(lambda: client.files == [("x.toml", b"x")])
    with pytest.raises(queue.Empty):
        app.commands.downloads.get_nowait()


def test_the_scene_list_switches_robots(app) -> None:
    """A scene of another robot (the 1-link): its 3D view, joints, board and Rerun-free plots
    are rebuilt; a push goes to its link; back to COMAN, everything is COMAN's again."""
    settled(app)
    resets = app.loop.snapshot().resets
    assert app.load_scene("one_link")
    assert wait_until(lambda: app.loop.snapshot().resets > resets)
    settled(app)
    assert app.joint_names == ("shoulder",)
    assert app.gui.joint.options == ("shoulder",) and app.gui.joint.value == "shoulder"
    assert set(app.gui.weight) == {"min_eff", "mom_j", "lin_mom_com", "ang_mom_com", "jlim"}
    assert {info.body for info in app.view("robot").view.geom_info} >= {"base", "link"}
    assert wait_until(
        lambda: len(app.view("joint_plot").history) > 5
    )  # the plot fills for its joint
    assert wait_until(lambda: abs(app.loop.snapshot().sim_time) > 0.2)
    pushed: list[str] = []
    app.push(0.0, 20.0, 0.1)  # the push buttons: its last link (no torso here)
    assert wait_until(
        lambda: (sim_value(app, lambda s: pushed.extend(p.body for p in s.pushes)), pushed)[1]
    )
    assert pushed[0] == "link"
    assert app.loop.snapshot().status.ok
    resets = app.loop.snapshot().resets
    app.load_scene("stand")
    assert wait_until(lambda: app.loop.snapshot().resets > resets)
    settled(app)
    assert len(app.joint_names) == 23 and "RKneeSag" in app.gui.joint.options
    assert "foot_land" in app.gui.weight


def test_the_quadruped_runs_in_the_playground(app) -> None:
    """The quadruped's scene from the list: its 12 joints, its four feet as supports, the
    support polygon of its feet, its pushes on the trunk; then back to COMAN."""
    settled(app)
    resets = app.loop.snapshot().resets
    assert app.load_scene("quadruped")
    assert wait_until(lambda: app.loop.snapshot().resets > resets)
    settled(app)
    assert len(app.joint_names) == 12 and "fl_knee" in app.gui.joint.options
    feet = ("fl_foot", "fr_foot", "hl_foot", "hr_foot")
    assert wait_until(lambda: app.loop.snapshot().contacts == feet)
    snap = app.loop.snapshot()
    assert snap.overlay is not None and len(snap.overlay.support_polygon) == 4
    t0 = snap.sim_time
    app.push(90.0, 30.0, 0.1)
    assert wait_until(lambda: app.loop.snapshot().sim_time > t0 + 1.0, timeout=60)
    assert app.loop.snapshot().status.ok
    resets = app.loop.snapshot().resets
    app.load_scene("stand")
    assert wait_until(lambda: app.loop.snapshot().resets > resets)
    settled(app)
    assert len(app.joint_names) == 23
