"""End to end in Chromium at 1400 x 900: rewind the push and try again.

The playground runs `push_recovery` (a 40 N push on the torso at 1.0 s for 0.1 s). The test
lets it pass the push, drags the page's timeline back into it (the loop pauses there and the
page shows that moment), adds robot B, switches the board to B, turns B's MomJ off, resumes
from there, and checks that B parts from A (its CoM sways further: MomJ is the damper) while
A repeats the original bit for bit. The screenshot of A and B is the README's.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from browser import (
    chromium_page,
    hide_notifications,
    wait_for_canvas,
    wait_until_stable,
)
from helpers import running_playground, wait_for
from wbmc.app.playground import Playground

from wbmc.scene import simulation_from_scene

# every test here starts Chromium and takes over 20 s alone
pytestmark = [pytest.mark.browser, pytest.mark.slow]

SCREENSHOT = "/tmp/compare.png"
PUSH_START_S, PUSH_END_S = 1.0, 1.1


@pytest.fixture(scope="module")
def app() -> Iterator[Playground]:
    with running_playground("push_recovery") as playground:
        yield playground


@pytest.fixture(scope="module")
def page(app: Playground) -> Iterator[Any]:
    with chromium_page(app.url, width=1400, height=900) as pg:
        hide_notifications(pg)
        wait_for_canvas(pg, timeout=60.0)
        yield pg


def _label_root(page: Any, label: str) -> Any:
    """The control whose ``<label for=ID>`` contains ``label`` (viser's Mantine controls)."""
    target = page.locator("label", has_text=label).first.get_attribute("for", timeout=30_000)
    assert target, f"no control labelled {label!r}"
    return page.locator(f'[id="{target}"]')


def _reference_qpos(ticks: int, push_tick: int | None = None) -> np.ndarray:
    """The scene run headless for ``ticks`` ticks (with the page's 100 N push from behind
    made before tick ``push_tick``, as the page's button does between two ticks)."""
    sim = simulation_from_scene(app_scene())
    for k in range(ticks):
        if k == push_tick:
            sim.add_push("DWYTorso", np.array([100.0, 0.0, 0.0]), 0.1)
        sim.step()
    return sim.data.qpos.copy()


def app_scene() -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parents[1] / "scenes" / "push_recovery.toml")


def _com_x(snap: Any, model: Any) -> float:
    """The robot's CoM along the push (+x) [m], from the snapshot's body positions."""
    m = model.body_mass
    return float((m[:, None] * snap.xpos).sum(axis=0)[0] / m.sum())


def test_rewind_the_push_and_try_again_with_momj_off(app: Playground, page: Any) -> None:
    loop = app.loop
    # after the push the user pauses (the loop may have run far on while the page loaded:
    # a reset first, then pause soon after the push)
    resets = loop.snapshot().resets
    loop.reset()
    wait_for(loop.snapshot, lambda s: s.resets > resets and s.sim_time > 1.06, 120.0, "the push")
    loop.pause()
    snap = wait_for(loop.snapshot, lambda s: s.paused, 30.0, "paused")
    # 1. Scrub: the timeline slider's thumb, moved back by keyboard (0.01 s a step) into the
    # push
    thumb = _label_root(page, "timeline").get_by_role("slider")
    thumb.scroll_into_view_if_needed()
    value = wait_for(lambda: thumb.get_attribute("aria-valuenow"), lambda v: v and abs(
        float(v) - snap.sim_time) < 0.011, 30.0, "the thumb at the moment shown")  # fmt: skip
    for _ in range(round((float(value) - 1.05) / 0.01)):
        thumb.press("ArrowLeft")
    snap = wait_for(loop.snapshot, lambda s: s.in_past and s.paused, 60.0, "scrubbed")
    shown = snap.sim_time
    assert PUSH_START_S <= shown < PUSH_END_S, f"scrubbed to {shown:.3f} s"
    assert snap.last is not None and snap.last.pushes  # the push in progress is shown
    page.get_by_text("rewound to").first.wait_for(timeout=30_000)
    ticks = round(shown / 1e-3)
    a_then = loop.submit(lambda sim: sim.data.qpos.copy(), wait=True, robots="a")
    assert np.array_equal(a_then, _reference_qpos(ticks))  # that moment, exactly

    # 2. Compare: robot B from this moment; the board edits B; B's MomJ off
    page.get_by_role("button", name="Compare: add robot B").click()
    wait_for(loop.snapshot, lambda s: s.b is not None, 60.0, "robot B")
    for attempt in range(3):  # (a starved page may drop the list's first click)
        _label_root(page, "board edits").click()
        option = page.get_by_role("option", name="B", exact=True)
        try:
            option.click(timeout=20_000)
            wait_for(loop.snapshot, lambda s: s.editing == "b", 30.0, "the board edits B")
            break
        except Exception:
            if attempt == 2:
                raise
            page.keyboard.press("Escape")
    app.gui.enabled["mom_j"].value = False  # (the board's MomJ switch, as the page's click)
    wait_for(loop.snapshot, lambda s: not s.b.attractor("mom_j").values["enabled"], 30.0, "B")
    assert loop.snapshot().attractor("mom_j").values["enabled"]  # A keeps its MomJ

    # 3. Resume from here: a branch for both; B sways further than A after the push
    page.get_by_role("button", name="Resume from here").click()
    wait_for(loop.snapshot, lambda s: not s.paused, 30.0, "resumed")
    # and a push from the page acts on both: 100 N from behind, 0.1 s. Watched in the loop
    # thread, every tick from the push on: each robot's CoM along the push [m]
    masses = loop.sim.model.body_mass
    sway: dict[str, list[float]] = {"a": [], "b": []}
    push_at: list[float] = []  # [s] when the page's push started
    b_pushed: list[bool] = []  # per tick of A's push: B has it too
    previous = loop.on_step

    def com_x(sim: Any) -> float:
        return float(masses @ sim.data.xipos[:, 0] / masses.sum())

    def watch(sim: Any, res: Any) -> None:
        if previous is not None:
            previous(sim, res)
        b = loop.b
        started = [p.start for p in sim.pushes if p.force_world[0] == 100.0]
        if started and not push_at:
            push_at.append(started[0])
        if started:  # (checked here, asserted in the test's thread: the loop logs errors)
            b_pushed.append(b is not None and any(p.force_world[0] == 100.0 for p in b.sim.pushes))
        if sway["a"] or started:
            sway["a"].append(com_x(sim))
            sway["b"].append(com_x(b.sim))

    loop.on_step = watch
    app.gui.push_mag.value = 100.0
    front = page.get_by_role("button", name="front", exact=True)
    front.scroll_into_view_if_needed()
    front.click()
    try:  # 1.5 s of sim time from the push
        wait_for(lambda: len(sway["a"]), lambda n: n >= 1500, 120.0, "1.5 s after the push")
    finally:
        loop.on_step = previous
    assert len(b_pushed) >= 50 and all(b_pushed)  # the page's push acted on both, every tick
    # without its damper B sways further: forward and back again (headless, the same push
    # 0.2 s after the fork: CoM range 41 mm for B, 28 mm for A)
    range_a, range_b = (float(np.ptp(sway[r][:1500])) for r in "ab")
    assert range_b > range_a + 0.003, (range_a, range_b)
    loop.pause()
    wait_for(loop.snapshot, lambda s: s.paused, 30.0, "paused")
    b_q = loop.submit(lambda sim: loop.b.sim.data.qpos.copy(), wait=True)
    a_q = loop.submit(lambda sim: sim.data.qpos.copy(), wait=True, robots="a")
    assert not np.array_equal(a_q, b_q)
    # A, resumed with nothing changed, is the original run again
    ticks = round(loop.snapshot().sim_time / 1e-3)
    assert np.array_equal(a_q, _reference_qpos(ticks, round(push_at[0] / 1e-3)))
    # 4. The picture: both rewound to where they differ most (the timeline again)
    gap = np.abs(np.array(sway["a"][:1500]) - np.array(sway["b"][:1500]))
    loop.scrub(push_at[0] + float(np.argmax(gap)) * 1e-3)
    wait_for(loop.snapshot, lambda s: s.in_past and s.b is not None, 60.0, "rewound")
    b_q = loop.submit(lambda sim: loop.b.sim.data.qpos.copy(), wait=True)
    keep_a = page.get_by_role("button", name="Keep A")
    keep_a.wait_for(timeout=30_000)
    keep_a.scroll_into_view_if_needed()  # the compare folder and its readout in the picture
    page.get_by_text("rewound to").first.wait_for(timeout=30_000)
    png, _ = wait_until_stable(page, timeout=60.0)  # the paused pair, rendered and settled
    with open(SCREENSHOT, "wb") as f:
        f.write(png)

    # 5. Keep B: B is the robot (in the moment shown), its MomJ off on the board
    page.get_by_role("button", name="Keep B").click()
    snap = wait_for(loop.snapshot, lambda s: s.b is None, 60.0, "comparison ended")
    assert not snap.attractor("mom_j").values["enabled"]
    assert np.array_equal(loop.submit(lambda sim: sim.data.qpos.copy(), wait=True), b_q)


def test_a_second_browser_resumes_the_moment_another_rewound_to_after_it_closed(
    app: Playground, page: Any
) -> None:
    """The moment shown is the server's, shared by every browser: a second browser rewinds and
    closes; *Resume from here* in the first branches from that moment, not from the live time."""
    loop = app.loop
    if loop.snapshot().b is not None:
        loop.end_compare("a")
    resets = loop.snapshot().resets
    loop.reset()
    loop.resume()
    wait_for(loop.snapshot, lambda s: s.resets > resets and s.sim_time > 1.5, 120.0, "1.5 s")
    loop.pause()
    live = wait_for(loop.snapshot, lambda s: s.paused, 30.0, "paused").sim_time
    other = page.context.browser.new_page(viewport={"width": 1400, "height": 900})
    try:
        other.goto(app.url, wait_until="domcontentloaded")
        thumb = _label_root(other, "timeline").get_by_role("slider")
        thumb.scroll_into_view_if_needed()
        value = wait_for(lambda: thumb.get_attribute("aria-valuenow"), lambda v: v and abs(
            float(v) - live) < 0.011, 60.0, "the other page's thumb")  # fmt: skip
        for _ in range(round((float(value) - 1.05) / 0.01)):
            thumb.press("ArrowLeft")
        shown = wait_for(
            loop.snapshot, lambda s: s.in_past and abs(s.sim_time - 1.05) < 0.006, 60.0, "1.05 s"
        ).sim_time
    finally:
        other.close()
    page.get_by_text(f"rewound to t = {shown:.3f} s").first.wait_for(timeout=30_000)
    first_step: list[float] = []
    previous = loop.on_step

    def watch(sim: Any, res: Any) -> None:
        if previous is not None:
            previous(sim, res)
        if not first_step:
            first_step.append(float(sim.data.time))

    loop.on_step = watch
    try:
        page.get_by_role("button", name="Resume from here").click()
        wait_for(lambda: first_step, bool, 60.0, "a step after Resume from here")
    finally:
        loop.on_step = previous
    dt = loop.sim.model.opt.timestep
    assert abs(first_step[0] - (shown + dt)) < dt / 2, (first_step[0], shown, live)
