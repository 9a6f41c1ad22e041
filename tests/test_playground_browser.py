"""End to end: the playground (app/playground.py) in headless Chromium, driven through its page.

One playground (Rerun off) and one browser page serve the whole module: the first frame takes
seconds in SwiftShader and, with the simulation sharing the CPU, one screenshot or one
playwright action takes 1-3 s, so the page is opened once and round trips are few (~40 s for
the module on an idle 2-core machine). Timeouts are generous: on a loaded machine everything
takes several times longer. The tests run in file order; each leaves the robot standing with
the scene's settings for the next.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from browser import (
    chromium_page,
    crop,
    hide_notifications,
    image_stats,
    region_difference,
    screenshot,
    wait_for_canvas,
)
from helpers import wait_for
from wbmc.app.playground import Playground
from wbmc.app.playground.board import BOARD_TITLE

pytestmark = pytest.mark.browser  # every test here starts Chromium

SCREENSHOT = "/tmp/playground.png"
TORSO_BODY = (
    "DWYTorso"  # the pushed body: the upper body bends at the waist, the pelvis barely moves
)
# (x0, y0, x1, y1) fractions of the 1280 x 800 viewport: where the initial camera shows the
# robot, and a patch of floor (grid only) left of it.
ROBOT_BOX = (0.42, 0.2, 0.6, 0.75)
FLOOR_BOX = (0.02, 0.55, 0.2, 0.85)
PUSH_N = 120.0  # [N] for the default 0.1 s: 12 N s, below the 13 N s the robot survives
MIN_PUSH_MOVE_M = 0.015  # [m]


@pytest.fixture(scope="module")
def page(app: Playground) -> Iterator[Any]:
    with chromium_page(app.url, width=1280, height=800) as pg:
        hide_notifications(pg)
        wait_for_canvas(pg, timeout=40.0)
        yield pg


def folder(page: Any, title: str) -> Any:
    """The GUI folder titled ``title``: viser draws it as a bordered box whose first child, the
    clickable title bar, holds the title text (plus a chevron icon)."""
    return page.get_by_text(title, exact=True).locator("xpath=..")


def open_folder(page: Any, title: str) -> Any:
    """Click a collapsed folder's title bar (viser renders no content until then); return the
    folder once a slider in it is visible."""
    box = folder(page, title)
    if box.get_by_role("slider").count() == 0:
        page.get_by_text(title, exact=True).click()
    box.get_by_role("slider").first.wait_for(state="visible", timeout=20_000)
    return box


def slider_root(box: Any, label: str) -> Any:
    """The slider labelled ``label`` inside ``box`` (track, marks and thumb).

    viser writes ``<label for=ID>`` beside ``<div id=ID>`` (the Mantine slider); a div is not
    labelable, so the ``for`` attribute is followed instead of using ``get_by_label``.
    """
    target = box.locator("label", has_text=label).first.get_attribute("for")
    assert target, f"no label {label!r} in the folder"
    return box.locator(f'[id="{target}"]')


def test_page_draws_robot(app: Playground, page: Any) -> None:
    # (the page fixture waited for a drawn, settled scene: one screenshot is enough)
    png, rgb = screenshot(page)
    with open(SCREENSHOT, "wb") as f:  # the page is one viewport high: this is all of it
        f.write(png)
    stats = image_stats(rgb)
    assert stats.distinct_colors > 500 and stats.std > 10.0, stats
    robot, floor = image_stats(crop(rgb, ROBOT_BOX)), image_stats(crop(rgb, FLOOR_BOX))
    # The robot (grey-blue shells, dark joints and feet) against the white floor grid.
    assert robot.std > floor.std + 15.0, (robot, floor)
    assert robot.distinct_colors > 2 * floor.distinct_colors, (robot, floor)
    assert robot.foreground_fraction > 0.3, robot
    # The GUI is there and the loop runs.
    page.get_by_text("real-time factor").first.wait_for(timeout=20_000)
    # and the status says which controller tick runs
    page.get_by_text(f"({app.loop.sim.controller.tick_name})").first.wait_for(timeout=20_000)
    snap = app.loop.snapshot()
    assert snap.sim_time > 0.0 and snap.status.ok and not snap.paused


def board_slider(app: Playground, page: Any, name: str) -> Any:
    """The weight slider of attractor ``name`` on the weights board (open on load): the
    board's rows follow the attractors' order."""
    names = [a.name for a in app.loop.snapshot().attractors]
    return folder(page, BOARD_TITLE).get_by_role("slider").nth(names.index(name))


def test_weight_slider_sets_server_weight(app: Playground, page: Any) -> None:
    def server_weight() -> float:
        return float(app.loop.submit(lambda sim: sim.attractor("mom_j").weight, wait=True))

    w0 = server_weight()  # the scene's weight (1 in stand): the slider moves in log10 w0
    slider0 = app.gui.weight["mom_j"].value
    assert slider0 == pytest.approx(math.log10(w0)) and slider0 < 1.0
    thumb = board_slider(app, page, "mom_j")
    thumb.wait_for(state="visible", timeout=20_000)  # no folder to open: the board is open

    # Keyboard: one step right (+0.05 in log10 w), then the top of the range (log10 w = 1).
    # (A mouse drag works too but costs a dozen round trips to a CPU-starved browser.)
    thumb.press("ArrowRight")  # (press focuses the thumb first)
    w = wait_for(server_weight, lambda w: w != pytest.approx(w0), 20.0, "MomJ weight")
    assert math.log10(w) == pytest.approx(math.log10(w0) + 0.05, abs=0.026)
    thumb.press("End")
    wait_for(server_weight, lambda w: w == pytest.approx(10.0), 20.0, "MomJ weight")
    assert app.gui.weight["mom_j"].value == pytest.approx(1.0)
    assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(1.0)
    # the row shows the weight itself, not its exponent
    folder(page, BOARD_TITLE).get_by_text("w 10", exact=True).wait_for(timeout=20_000)

    app.gui.weight["mom_j"].value = slider0  # the scene's weight again, set from the server
    wait_for(server_weight, lambda w: w == pytest.approx(w0), 20.0, "MomJ weight")


def test_push_button_moves_robot(app: Playground, page: Any) -> None:
    assert app.loop.snapshot().status.ok
    app.gui.push_mag.value = PUSH_N
    front = folder(page, "Push the torso").get_by_role("button", name="front", exact=True)
    front.wait_for(state="visible", timeout=20_000)
    _, before = screenshot(page)

    torso = app.loop.sim.model.body(TORSO_BODY).id
    x0 = float(app.loop.snapshot().xpos[torso][0])
    # The torso moves forward (+x) by centimetres within ~0.3 s of sim time (76 mm at most
    # in a headless run; the pelvis moves ~3 mm: the feet hold it). Watched in the loop thread
    # (a starved browser may take seconds to return from the click, by when the robot is back):
    # there the loop is held (its pause) as soon as the torso has moved.
    # (a starved page takes seconds to send the click: the push's own start is the reference)
    moved_at: list[float] = []
    pushed_at: list[float] = []
    previous = app.loop.on_step

    def watch(sim: Any, res: Any) -> None:  # in the loop thread, after each step
        if previous is not None:
            previous(sim, res)
        if not pushed_at and sim.pushes:
            pushed_at.append(sim.pushes[0].start)
        if pushed_at and not moved_at and sim.data.xpos[torso][0] - x0 > MIN_PUSH_MOVE_M:
            moved_at.append(sim.time)
            app.loop.paused = True  # the loop thread's own flag: held where it moved

    app.loop.on_step = watch
    try:
        front.click()
        paused = wait_for(app.loop.snapshot, lambda s: s.paused and moved_at, 60.0, "pushed")
    finally:
        app.loop.on_step = previous
    assert moved_at[0] - pushed_at[0] < 2.0, f"moved {moved_at[0] - pushed_at[0]:.2f} s after"
    shift = float(paused.xpos[torso][0] - x0)
    assert shift > MIN_PUSH_MOVE_M, f"torso moved {1e3 * shift:.1f} mm forward"

    # Held there, the page shows it moved. Two frames of the standing robot differ in ~3 % of
    # the box (sway, antialiasing).
    # the page draws a few frames per second in software WebGL (fewer on a loaded machine):
    # wait until it shows the moved robot
    changed = 0.0
    deadline = time.monotonic() + 20.0
    while changed <= 0.08 and time.monotonic() < deadline:
        time.sleep(0.3)
        _, after = screenshot(page)
        changed = region_difference(before, after, ROBOT_BOX)
    assert changed > 0.08, f"robot pixels changed by {changed:.1%} (torso {1e3 * shift:.0f} mm)"

    # Resume in the page: the simulation goes on and the robot recovers.
    page.get_by_role("button", name="Resume", exact=True).click()
    t_resume = wait_for(app.loop.snapshot, lambda s: not s.paused, 20.0, "resumed").sim_time
    end = wait_for(app.loop.snapshot, lambda s: s.sim_time > t_resume + 1.5, 30.0, "sim time")
    assert end.status.ok, end.status.message
    assert np.isfinite(end.xpos).all()


def test_clicking_the_robot_pushes_the_clicked_link(app: Playground, page: Any) -> None:
    """A click on the robot in the page pushes the link under the cursor (a real 3D pick): the
    push that reaches the simulation acts on the clicked body, away from the viewer."""
    hits: list[str] = []
    pushed: list[tuple[str, np.ndarray]] = []
    original = app.page.click
    sim = app.loop.sim
    add_push = sim.add_push

    def spy(body: str, ray: tuple[float, float, float]) -> None:
        hits.append(body)
        original(body, ray)

    def spy_push(body: str, force: Any, duration: float, *args: Any, **kwargs: Any) -> Any:
        pushed.append((body, np.asarray(force, dtype=float).copy()))
        return add_push(body, force, duration, *args, **kwargs)

    app.page.click = spy  # type: ignore[method-assign]
    sim.add_push = spy_push  # type: ignore[method-assign]
    try:
        width, height = 1280, 800
        for fx, fy in ((0.507, 0.337), (0.49, 0.31), (0.51, 0.42), (0.47, 0.27)):
            page.mouse.move(fx * width, fy * height)
            time.sleep(0.3)
            page.mouse.down()
            time.sleep(0.05)
            page.mouse.up()
            deadline = time.time() + 5.0
            while not pushed and time.time() < deadline:
                time.sleep(0.1)
            if pushed:
                break
    finally:
        app.page.click = original  # type: ignore[method-assign]
        sim.add_push = add_push  # type: ignore[method-assign]
    assert hits, "no click on the robot reached the app"
    assert pushed, f"clicks on {hits} pushed nothing"
    body, force = pushed[0]
    assert body == hits[0]  # the clicked link, not the torso default or another link
    # the upper body is what lies under those pixels (the page frames the standing robot)
    model = app.loop.sim.model
    trunk = {model.body(i).name for i in range(model.nbody) if model.body_parentid[i] != 0}
    assert body in trunk
    camera = next(iter(app.server.get_clients().values())).camera
    away = np.asarray(camera.look_at) - np.asarray(camera.position)
    away[2] = 0.0
    assert force[2] == 0.0 and float(force @ away) > 0.0  # horizontal, away from the viewer
