"""End to end in Chromium at 1400 x 900: the page shows a step being chosen and taken.

The playground runs `push_step` (the stepping attractor on; a 0.1 s push on the torso at 1 s
beyond the feet-in-place limit). The page's *stepping* switch turns the attractor off and on in
the server; then, from a reset, the loop is held (in its own thread) at the tick a step is
chosen: the server's scene has the planned footstep drawn and the page reads which foot swings;
resumed, the page reads the step taken. Everything is asserted in simulated time (the loop's
snapshots), never the wall clock; whether the robot stays up after the step is not asserted
(the stepping itself is still being tuned: scenes/push_step.toml).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import pytest
from browser import chromium_page, hide_notifications, wait_for_canvas
from helpers import running_playground, wait_for
from wbmc.app.playground import Playground

# every test here starts Chromium and takes over 20 s alone
pytestmark = [pytest.mark.browser, pytest.mark.slow]

NAME = "swing_foot"
PUSH_AT_S = 1.0  # [s] the scene's push


@pytest.fixture(scope="module")
def app() -> Iterator[Playground]:
    with running_playground("push_step") as playground:
        yield playground


@pytest.fixture(scope="module")
def page(app: Playground) -> Iterator[Any]:
    with chromium_page(app.url, width=1400, height=900) as pg:
        hide_notifications(pg)
        wait_for_canvas(pg, timeout=60.0)
        yield pg


def enabled_in_sim(app: Playground) -> bool:
    return bool(app.loop.submit(lambda s: s.attractor(NAME).enabled, wait=True))


def set_switch(app: Playground, switch: Any, on: bool) -> None:
    """Click the page's switch until the server has the attractor ``on``: a click the starved
    page loses (the panel's layout moving under the pointer) leaves the page's box as it was
    and is made again; one it took is only waited for."""
    for attempt in range(3):
        if switch.is_checked() is not on:
            switch.click()
        try:
            wait_for(lambda: enabled_in_sim(app), lambda v: v is on, 30.0, f"stepping {on}")
            return
        except TimeoutError:
            if attempt == 2:
                raise


def readout(page: Any, pattern: str) -> None:
    """Wait until the page shows a text matching ``pattern`` (the view's readout)."""
    page.get_by_text(re.compile(pattern)).first.wait_for(timeout=60_000)


def test_the_page_shows_a_step_chosen_and_taken(app: Playground, page: Any) -> None:
    loop = app.loop
    # the attractor is on the board like any other (its row, short name "Step")
    page.get_by_text(re.compile(r"^Step( \d+%)?$")).first.wait_for(timeout=60_000)
    # 1. The page's switch: off in the server, on again
    switch = page.get_by_label("stepping", exact=True)
    switch.scroll_into_view_if_needed(timeout=60_000)
    assert switch.is_checked() and enabled_in_sim(app)
    set_switch(app, switch, False)
    readout(page, r"^stepping off$")
    assert app.gui.enabled[NAME].value is False  # the board's switch follows
    set_switch(app, switch, True)
    readout(page, r"^steps taken: \d+")  # (the loop ran on while the page loaded)

    # 2. From the scene's start: held at the tick the step is chosen (in the loop thread)
    chosen_at: list[float] = []  # [s] sim time of the tick the step was chosen
    counted_at: list[float] = []  # [s] ... of the tick it was counted (the touchdown)
    previous = loop.on_step

    def watch(sim: Any, res: Any) -> None:
        if previous is not None:
            previous(sim, res)
        stepper = sim.attractor(NAME)
        if not chosen_at and stepper.stepping:
            chosen_at.append(sim.time)
            loop.paused = True  # the loop thread's own flag
        if chosen_at and not counted_at and stepper.steps_taken >= 1:
            counted_at.append(sim.time)

    resets = loop.snapshot().resets
    loop.on_step = watch
    try:
        loop.reset()
        held = wait_for(loop.snapshot, lambda s: s.resets > resets and s.paused and chosen_at,
                        120.0, "a step chosen")  # fmt: skip
        assert PUSH_AT_S < chosen_at[0] < PUSH_AT_S + 0.5, chosen_at  # the push's answer
        ov = held.stepping
        assert ov is not None and ov["footstep"] is not None and ov["steps"] == 0
        # the page: the footstep drawn (the server's scene node) and the swing foot named
        readout(page, rf"stepping: swing {re.escape(str(ov['swing']))}")
        view = app.view("stepping")
        wait_for(lambda: view.footstep_drawn_at, lambda t: t == held.sim_time, 60.0, "drawn")
        assert view.nodes.nodes["footstep"].visible
        assert view.nodes.nodes["capture_point"].visible and view.nodes.nodes["region"].visible

        # 3. Resumed from the page: the step is taken and counted, in the page too
        resume = page.get_by_role("button", name="Resume", exact=True)
        for attempt in range(3):  # (a click the starved page loses is made again)
            resume.click()
            try:
                wait_for(loop.snapshot, lambda s: not s.paused, 30.0, "resumed")
                break
            except TimeoutError:
                if attempt == 2:
                    raise
        after = wait_for(loop.snapshot, lambda s: s.stepping is None or s.stepping["steps"] >= 1
                         or s.sim_time > held.sim_time + 2.0, 120.0, "the step")  # fmt: skip
    finally:
        loop.on_step = previous
    assert after.stepping is not None and after.stepping["steps"] >= 1, after.stepping
    values = held.attractor(NAME).values  # the step is counted by swing_s + land_timeout
    within = float(values["swing_s"]) + float(values["land_timeout"]) + 0.002  # [s]
    assert counted_at and counted_at[0] - chosen_at[0] <= within, (chosen_at, counted_at)
    readout(page, r"steps taken: [1-9]")
