"""A classroom (``wbmc playground --classroom N``): each browser its own robot.

Browsers here are raw websocket clients of the page (each with its own cookie jar: the id
cookie the page sets), and, once, two Chromium contexts. What each robot does is read in its
loop; nothing waits on wall time but the grace period, itself waited for as a count."""

from __future__ import annotations

import http.client
import re
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from browser import RawBrowser
from helpers import CAMERA_MESSAGE, running_playground, wait_for, wait_until
from wbmc.app.playground import Playground
from wbmc.app.playground.seat import CLASSROOM_HISTORY_EVERY
from wbmc.app.playground.security import Gate

from wbmc.history import EVERY_TICKS

GRACE_S = 2.0


@pytest.fixture(scope="module")
def app() -> Iterator[Playground]:
    with running_playground(classroom=2, classroom_grace_s=GRACE_S) as playground:
        yield playground


def _seated(app: Playground, browser: RawBrowser) -> tuple[Any, bool]:
    """(the seat, owner?) of a browser, once its page is built."""
    room = app.classroom
    return wait_for(
        lambda: room.seat_of(browser.client_id), lambda s: s is not None and any(
            k == browser.client_id for k, _, _ in s[0].pages()), 60.0, "seated",
    )  # fmt: skip


def _alone_in_class(app: Playground, browser_id: str) -> tuple[RawBrowser, Any, Any]:
    """Once every seat is free (the grace periods passed): a browser, its seat, and its
    robot's snapshot once it has run 0.2 s."""
    assert wait_until(lambda: app.classroom.reserved() == 0, 10 * GRACE_S + 30)
    browser = RawBrowser(app, browser_id)
    seat, _ = _seated(app, browser)
    running = wait_for(seat.loop.snapshot, lambda s: s.sim_time > 0.2, 60.0, "its robot runs")
    return browser, seat, running


def _page_of(seat: Any, browser: RawBrowser) -> Any:
    return next(p for k, p, _ in seat.pages() if k == browser.client_id)


class PushWatch:
    """The pushes a seat's robot gets from now on (the x component of each, [N]), seen in its
    loop thread every tick (a push lasts 0.1 s: a look now and then could miss it)."""

    def __init__(self, seat: Any) -> None:
        self.loop, self.seen, self._ids = seat.loop, [], set()
        self._previous = self.loop.on_step
        self.loop.on_step = self._on_step

    def _on_step(self, sim: Any, res: Any) -> None:
        if self._previous is not None:
            self._previous(sim, res)
        for p in sim.pushes:
            if id(p) not in self._ids:
                self._ids.add(id(p))
                self.seen.append(float(p.force_world[0]))

    def stop(self) -> list[float]:
        self.loop.on_step = self._previous
        return self.seen


def test_each_browser_moves_its_own_robot_and_not_the_others(app: Playground) -> None:
    a, b = RawBrowser(app, "a" * 20), RawBrowser(app, "b" * 20)
    try:
        (seat_a, own_a), (seat_b, own_b) = _seated(app, a), _seated(app, b)
        assert own_a and own_b and seat_a is not seat_b
        assert seat_a.loop is not seat_b.loop and seat_a.loop.sim is not seat_b.loop.sim
        # a classroom robot keeps a history moment every 50 ticks (a single robot: every 10)
        assert seat_a.loop.history.every == seat_b.loop.history.every == CLASSROOM_HISTORY_EVERY
        assert CLASSROOM_HISTORY_EVERY != EVERY_TICKS
        wait_for(seat_b.loop.snapshot, lambda s: not s.paused and s.sim_time > 0.05, 60.0, "B runs")
        page_a, page_b = _page_of(seat_a, a), _page_of(seat_b, b)
        # A's page: MomJ off; B's robot keeps it
        a.set(page_a.gui.enabled["mom_j"], False)
        wait_for(
            seat_a.loop.snapshot, lambda s: not s.attractor("mom_j").values["enabled"], 30.0, "A"
        )
        assert seat_b.loop.snapshot().attractor("mom_j").values["enabled"]
        # B's page pushes (from behind, 100 N): B's robot, not A's
        b.set(page_b.gui.push_mag, 100.0)
        wait_for(lambda: page_b.gui.push_mag.value, lambda v: v == 100.0, 30.0, "B's magnitude")
        watch_a, watch_b = PushWatch(seat_a), PushWatch(seat_b)
        b.set(page_b.gui.push, "front")
        wait_for(lambda: watch_b.seen, bool, 30.0, "B pushed")
        a.set(page_a.gui.push_mag, 50.0)  # (handled after B's push: a tick of A after it)
        wait_for(lambda: page_a.gui.push_mag.value, lambda v: v == 50.0, 30.0, "A's magnitude")
        assert watch_b.stop() == [100.0] and watch_a.stop() == []
        # B's page's element ids mean nothing coming from A: A sends B's MomJ switch off,
        # then its own push magnitude; once that one is applied, B's MomJ is still on
        a.set(page_b.gui.enabled["mom_j"], False)
        a.set(page_a.gui.push_mag, 55.0)
        wait_for(lambda: page_a.gui.push_mag.value, lambda v: v == 55.0, 30.0, "A's magnitude")
        assert seat_b.loop.snapshot().attractor("mom_j").values["enabled"]
        assert page_b.gui.push_mag.value == 100.0
    finally:
        a.close()
        b.close()


def test_a_reload_gets_its_robot_back_and_a_full_class_sees_the_first_robot(
    app: Playground,
) -> None:
    room = app.classroom
    a, seat_a, running = _alone_in_class(app, "c" * 20)
    t_left = running.sim_time
    a.close()
    paused = wait_for(seat_a.loop.snapshot, lambda s: s.paused, 30.0, "A waits, paused")
    assert paused.sim_time >= t_left
    again = RawBrowser(app, "c" * 20)  # the same browser, reloaded
    try:
        seat, owner = _seated(app, again)
        assert seat is seat_a and owner
        resumed = wait_for(seat.loop.snapshot, lambda s: not s.paused, 30.0, "resumed")
        assert resumed.sim_time >= paused.sim_time  # as it was: not reset
        # the class is full (two robots): the next browser sees the first robot, view-only
        other = RawBrowser(app, "d" * 20)
        third = RawBrowser(app, "e" * 20)
        try:
            (_, own_o), (seat_t, own_t) = _seated(app, other), _seated(app, third)
            assert own_o and not own_t and seat_t is room.seats[0]
            gate: Gate = app.server._wbmc_gate  # noqa: SLF001
            assert third.client_id in gate.view_only_clients
            copy = _page_of(seat_t, third)
            watch = PushWatch(seat_t)
            third.set(copy.gui.push, "front")  # refused: no push
            third.set(copy.gui.enabled["mom_j"], False)  # refused
            third.send(CAMERA_MESSAGE)  # allowed; handled after the two above
            wait_until(lambda: third.client_id in app.server.get_clients(), 5.0)
            owner = next(k for k, _, _ in seat_t.pages() if k != third.client_id)
            assert owner in (again.client_id, other.client_id)
            # its own seat's owner, sending the same kind of change, is obeyed
            owner_browser = again if owner == again.client_id else other
            owner_page = _page_of(seat_t, owner_browser)
            owner_browser.set(owner_page.gui.push_mag, 77.0)
            wait_for(lambda: owner_page.gui.push_mag.value, lambda v: v == 77.0, 30.0, "owner")
            assert watch.stop() == []
            assert seat_t.loop.snapshot().attractor("mom_j").values["enabled"]
        finally:
            third.close()
            other.close()
    finally:
        again.close()
    assert wait_until(lambda: third.client_id not in gate.view_only_clients, 30.0)


def test_a_robot_whose_browser_stays_away_is_reset_and_given_to_the_next(
    app: Playground,
) -> None:
    room = app.classroom
    a, seat_a, _ = _alone_in_class(app, "f" * 20)
    resets = seat_a.loop.snapshot().resets
    a.close()
    # the grace period passes: the robot is reset (to the scene's start), paused, free
    freed = wait_for(
        seat_a.loop.snapshot, lambda s: s.resets > resets and s.paused, 10 * GRACE_S + 30, "freed"
    )
    assert freed.sim_time == 0.0
    newcomer = RawBrowser(app, "g" * 20)
    try:
        seat, owner = _seated(app, newcomer)
        assert owner and seat in room.seats and len(room.seats) <= room.capacity
        q0 = seat.loop.submit(lambda sim: sim.data.qpos.copy(), wait=True, robots="a")
        assert np.all(np.isfinite(q0))
    finally:
        newcomer.close()


def test_the_page_gives_each_browser_an_id_cookie_once(app: Playground) -> None:
    port = app.server.get_port()

    def get(cookie: str | None) -> list[str]:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        conn.request("GET", "/", headers={"Cookie": cookie} if cookie else {})
        response = conn.getresponse()
        response.read()
        conn.close()
        assert response.status == 200
        return [v for k, v in response.getheaders() if k.lower() == "set-cookie"]

    (first,) = get(None)
    name, value = first.split(";")[0].split("=", 1)
    assert name == f"wbmc_browser_{port}" and len(value) >= 16 and "HttpOnly" in first
    assert get(f"{name}={value}") == []  # known: no new id
    assert len(get(f"{name}=short")) == 1  # not an id this gate gives: a new one


def test_the_classroom_option_is_checked() -> None:
    from wbmc.app.cli import main

    for args in (["--classroom", "-1"], ["--classroom", "65"], ["--classroom-grace", "nan"],
                 ["--classroom-grace", "-1"], ["--classroom-grace", "3601"]):  # fmt: skip
        assert main(["playground", "--classroom", "2", *args]) == 2, args


@pytest.mark.browser
@pytest.mark.slow
def test_two_chromium_browsers_each_push_their_own_robot(app: Playground) -> None:
    """End to end: two browsers (separate cookie jars) open the link; each page draws its
    robot, and a push from one page's button pushes that browser's robot only."""
    from browser import CHROMIUM, CHROMIUM_ARGS, wait_for_canvas
    from playwright.sync_api import sync_playwright

    room = app.classroom
    assert wait_until(lambda: room.reserved() == 0, 10 * GRACE_S + 30)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        try:
            pages = []
            for _ in range(2):
                page = browser.new_context(viewport={"width": 1400, "height": 900}).new_page()
                page.goto(app.url, wait_until="domcontentloaded")
                pages.append(page)
            for page in pages:
                wait_for_canvas(page, timeout=90.0)
            assert wait_until(lambda: room.occupied() == 2, 60.0)
            seats = [s for s in room.seats if any(True for _ in s.pages())]
            assert len(seats) == 2 and seats[0] is not seats[1]
            labels = {s.label for s in seats}
            for page in pages:  # each page names its robot, and they differ
                page.get_by_text("Your robot: robot").first.wait_for(timeout=60_000)
            shown = [p.get_by_text("Your robot: robot").first.inner_text() for p in pages]
            named = [re.search(r"Your robot: (robot \d+)", t) for t in shown]
            assert all(named) and {m.group(1) for m in named} == labels, shown
            owner = [next(s for s in seats if s.label == m.group(1)) for m in named]
            # (the robot the first page names: the two pages load side by side, so which
            # connected first is not known)
            pushed, other = owner[0], owner[1]
            assert pushed is not other
            watches = PushWatch(pushed), PushWatch(other)
            button = pages[0].get_by_role("button", name="front", exact=True)
            button.click(timeout=120_000)  # (scrolled to first; two pages share the cores)
            wait_for(lambda: watches[0].seen, bool, 60.0, "the first page's robot pushed")
            steps = other.loop.steps
            wait_until(lambda: other.loop.steps > steps + 100, 60.0)  # B ran on meanwhile
            assert [w.stop() for w in watches] == [[40.0], []]
        finally:
            browser.close()
