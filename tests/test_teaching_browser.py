"""Teaching views end to end in headless Chromium at 1400 x 900: the weights board, presets,
save as scene, a bad uploaded scene, slow motion and the joint plot, each through the page.

Assertions are on the server's state and on simulated time, never on wall-clock speed (the
slow-motion check bounds sim time from above: a slow machine only makes it smaller).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from browser import chromium_page, wait_for_canvas
from helpers import paced_steps, wait_for
from wbmc.app.playground import Playground
from wbmc.app.playground.board import BOARD_TITLE

from wbmc.scene import parse_scene_text, simulation_from_scene

pytestmark = pytest.mark.browser  # every test here starts Chromium

WIDTH, HEIGHT = 1400, 900


@pytest.fixture(scope="module")
def page(app: Playground) -> Iterator[Any]:
    with chromium_page(app.url, width=WIDTH, height=HEIGHT) as pg:
        wait_for_canvas(pg, timeout=40.0)
        yield pg


def folder(page: Any, title: str) -> Any:
    return page.get_by_text(title, exact=True).locator("xpath=..")


def board_sliders(page: Any) -> Any:
    return folder(page, BOARD_TITLE).get_by_role("slider")


def labelled(box: Any, label: str) -> Any:
    """The control labelled ``label`` inside ``box`` (viser: ``<label for=ID>`` + ``#ID``)."""
    target = box.locator("label", has_text=label).first.get_attribute("for")
    assert target, f"no label {label!r}"
    return box.locator(f'[id="{target}"]')


def server(app: Playground, fn: Callable[[Any], Any]) -> Any:
    return app.loop.submit(fn, wait=True)


def settled(app: Playground) -> None:
    wait_for(lambda: app._last_resets == app.loop.snapshot().resets, bool, 30.0, "GUI refresh")


@pytest.mark.slow
def test_on_load_every_weight_is_on_screen(app: Playground, page: Any) -> None:
    names = [a.name for a in app.loop.snapshot().attractors]
    sliders = board_sliders(page)
    sliders.nth(len(names) - 1).wait_for(state="visible", timeout=30_000)
    assert sliders.count() == len(names)
    assert page.get_by_role("slider").count() >= 10  # every weight plus the push (no clicks)
    for i in range(len(names)):  # all of them at once, without scrolling
        box = sliders.nth(i).bounding_box()
        assert box is not None and 0 <= box["y"] and box["y"] + box["height"] <= HEIGHT, (i, box)
    # the row shows the weight itself; the log10 exponent's number box is hidden
    folder(page, BOARD_TITLE).get_by_text("w 1", exact=True).first.wait_for(timeout=20_000)
    number_boxes = folder(page, BOARD_TITLE).locator("input.mantine-NumberInput-input")
    assert all(not number_boxes.nth(i).is_visible() for i in range(number_boxes.count()))


def test_a_preset_applies_its_weights(app: Playground, page: Any) -> None:
    settled(app)
    names = [a.name for a in app.loop.snapshot().attractors]
    thumb = board_sliders(page).nth(names.index("mom_j"))
    thumb.press("End")  # MomJ weight 10 ...
    wait_for(lambda: server(app, lambda s: s.attractor("mom_j").weight), lambda w: w == 10, 20, "w")
    assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(1.0)
    resets = app.loop.snapshot().resets
    page.get_by_role("button", name="Eq. 17 (Sec. III)", exact=True).click()
    wait_for(lambda: app.loop.snapshot().resets, lambda r: r > resets, 30, "preset loaded")
    settled(app)
    assert app.scene_path.stem == "bent_knees"
    # ... back to the preset's weight 1: the slider moved in the page
    thumb = board_sliders(page).nth(names.index("mom_j"))
    wait_for(lambda: float(thumb.get_attribute("aria-valuenow")), lambda v: v == 0.0, 20, "slider")
    assert server(app, lambda s: s.attractor("mom_j").weight) == 1.0


def test_save_as_scene_downloads_a_file_the_loader_accepts(
    app: Playground, page: Any, tmp_path: Path
) -> None:
    settled(app)
    app.gui.weight["lin_mom_com"].value = math.log10(0.5)
    wait_for(
        lambda: server(app, lambda s: s.attractor("lin_mom_com").weight),
        lambda w: w == pytest.approx(0.5),
        20,
        "weight",
    )
    with page.expect_download(timeout=30_000) as info:
        page.get_by_role("button", name="Save as scene").click()
    path = tmp_path / info.value.suggested_filename
    info.value.save_as(path)
    assert path.suffix == ".toml"
    scene = parse_scene_text(path.read_text(), str(path))
    sim = simulation_from_scene(scene)
    assert sim.attractor("lin_mom_com").weight == pytest.approx(0.5)
    assert scene.keyframe == "bent_knees"  # the scene running (the preset loaded above)


def test_a_bad_uploaded_scene_shows_the_loaders_message(
    app: Playground, page: Any, tmp_path: Path
) -> None:
    settled(app)
    running = app.scene_path
    stand = (app.cfg.scenes_dir / "stand.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(stand.replace("gain = 10.0", "gain = -3.0", 1))  # MomJ's gain
    page.locator("input[type=file]").first.set_input_files(str(bad))
    message = page.get_by_text("attractors.mom_j.gain", exact=False).first
    message.wait_for(state="visible", timeout=30_000)  # a notification with the loader's words
    assert "Scene file refused" in page.content()
    assert app.scene_path == running and app.loop.snapshot().status.ok


def test_slow_motion_slows_sim_time(app: Playground, page: Any) -> None:
    settled(app)
    speed = labelled(folder(page, "Simulation"), "speed").get_by_role("slider")
    speed.press("Home")  # 0.05x
    wait_for(lambda: app.loop.snapshot().speed, lambda s: s == 0.05, 20, "speed")
    page.get_by_text("speed 0.05x", exact=False).first.wait_for(timeout=20_000)  # the status
    # the pacing grants 0.05 s of sim time (50 steps) per second of its clock: counted in
    # the loop, from its clock's origin (simulated time, not a wall-clock measurement)
    dt = app.loop.sim.model.opt.timestep
    assert abs(paced_steps(app.loop, 0.2) - round(0.05 * 0.2 / dt)) <= 1
    t0 = app.loop.snapshot().sim_time
    wait_for(lambda: app.loop.snapshot().sim_time, lambda t: t > t0, 20, "sim time")  # runs
    speed.press("End")  # 1x
    wait_for(lambda: app.loop.snapshot().speed, lambda s: s == 1.0, 20, "speed")
    assert abs(paced_steps(app.loop, 0.2) - round(0.2 / dt)) <= 1


def test_choosing_a_joint_changes_the_plots_series(app: Playground, page: Any) -> None:
    settled(app)
    renderer = app.view("joint_plot")
    wait_for(lambda: len(renderer.plot.data[0]), lambda n: n > 10, 30, "plot rows")
    before = renderer.plot.data
    box = folder(page, "Plots")
    labelled(box, "joint").click()
    page.get_by_role("option", name="LHipSag", exact=True).click()
    wait_for(lambda: app.gui.joint.value, lambda v: v == "LHipSag", 20, "joint")
    page.get_by_text("LHipSag: torque contributions", exact=False).first.wait_for(timeout=20_000)
    i = app.joint_names.index("LHipSag")

    def shows_hip(data: tuple) -> bool:
        ref = renderer.history.series(i)
        return len(data[0]) > 10 and np.allclose(data[1][-3:], ref[1][-len(data[0]) :][-3:])

    wait_for(lambda: renderer.plot.data, shows_hip, 20, "hip series")
    assert not np.allclose(renderer.plot.data[1][-3:], before[1][-3:])
