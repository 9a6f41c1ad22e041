"""A request queued to the loop returns a ticket; the loop marks it applied with the serial of the
first snapshot showing its outcome. The three views that hold their controls while a click is on
its way (the timeline's scrub, Compare A/B's buttons, the stepping switch) wait on that ticket:
with the loop held inside a request, a stale snapshot drawn does not move their controls back,
and the first snapshot after the request shows its outcome. No test here sleeps: each waits on
an event or a count."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from helpers import running_playground, wait_until
from wbmc.app.playground import Playground

from wbmc.loop import SimLoop, Snapshot, Ticket
from wbmc.sim import Simulation, default_attractors

STEPPING = "swing_foot"  # push_step's stepping attractor


# --- the loop -----------------------------------------------------------------------------
@pytest.fixture
def loop(robot) -> Iterator[SimLoop]:  # noqa: ANN001
    lp = SimLoop(Simulation(robot, default_attractors()), pacing="fast")
    lp.start()
    yield lp
    lp.stop()


def test_a_ticket_says_which_snapshot_first_shows_the_outcome(loop: SimLoop) -> None:
    ticket = loop.ask(lambda sim: sim.attractor("mom_j").update(weight=2.5))
    assert isinstance(ticket, Ticket) and ticket.wait(30.0) and ticket.applied
    assert ticket.serial is not None and ticket.error is None
    assert not ticket.shown_in(Snapshot(serial=ticket.serial - 1))
    assert ticket.shown_in(Snapshot(serial=ticket.serial))
    assert wait_until(lambda: loop.snapshot().serial >= ticket.serial, 30.0)
    assert loop.snapshot().attractor("mom_j").values["weight"] == 2.5  # the outcome shown


def test_every_loop_command_returns_its_ticket(loop: SimLoop) -> None:
    tickets = [loop.pause(), loop.step_once(2), loop.scrub(0.0), loop.edit("a"), loop.resume()]
    assert all(isinstance(t, Ticket) for t in tickets)
    assert tickets[-1].wait(30.0)  # served in order: the earlier ones too
    assert all(t.applied for t in tickets)
    serials = [t.serial for t in tickets]
    assert serials == sorted(serials)


def test_a_failed_or_dropped_request_is_applied_with_its_error(loop: SimLoop) -> None:
    failed = loop.ask(lambda sim: 1 / 0)
    dropped = loop.ask(lambda sim: None, robots="b")  # no comparison: no robot B
    assert dropped.wait(30.0) and failed.applied
    assert isinstance(failed.error, ZeroDivisionError)
    assert isinstance(dropped.error, LookupError) and dropped.serial is not None
    with pytest.raises(ZeroDivisionError):  # submit(wait=True) waits on the same ticket
        loop.submit(lambda sim: 1 / 0, wait=True)
    assert loop.submit(lambda sim: 7, wait=True) == 7


# --- the views ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def app() -> Iterator[Playground]:
    with running_playground("push_step", min_sim_time=0.5) as playground:
        yield playground


@contextmanager
def loop_held(app: Playground) -> Iterator[threading.Event]:
    """The loop thread held inside a request until the block ends: no request is applied and
    no snapshot published meanwhile."""
    inside, release = threading.Event(), threading.Event()

    def hold(_sim: object) -> None:
        inside.set()
        release.wait(60.0)

    held = app.loop.ask(hold, robots="a")
    assert inside.wait(30.0)
    try:
        yield release
    finally:
        release.set()
        assert held.wait(30.0)


def drawn(app: Playground, ticket: Ticket) -> None:
    """Wait until the page drew a snapshot showing ``ticket``'s request applied."""
    assert ticket.wait(30.0)
    assert wait_until(lambda: app._last_serial >= ticket.serial, 30.0)


def paused(app: Playground) -> None:
    drawn(app, app.loop.pause())


def test_the_timeline_holds_a_scrub_until_a_snapshot_shows_it(app: Playground) -> None:
    paused(app)
    timeline, slider = app.view("timeline"), app.gui.timeline
    span = app.loop.snapshot().history_span
    target = round(span[1] - 0.3, 2)
    with loop_held(app):
        slider.value = target  # a drag: the scrub is queued
        ticket = timeline._pending
        assert isinstance(ticket, Ticket) and not ticket.applied
        stale = app.loop.snapshot()
        assert not stale.in_past
        timeline.draw(stale)  # a snapshot from before the scrub: the slider stays
        assert slider.value == pytest.approx(target)
    drawn(app, ticket)
    snap = app.loop.snapshot()
    assert snap.in_past and snap.sim_time == pytest.approx(target, abs=5e-4)
    assert not timeline._waiting(snap)
    assert wait_until(lambda: slider.value == pytest.approx(round(snap.sim_time, 2)), 30.0)
    drawn(app, app.loop.resume())


def test_compare_holds_its_controls_until_a_snapshot_shows_b(app: Playground) -> None:
    compare = app.view("compare")
    assert wait_until(lambda: not app.gui.compare.disabled, 30.0)
    with loop_held(app):
        compare.add_b()
        ticket = compare._ticket
        assert isinstance(ticket, Ticket) and not ticket.applied
        compare.add_b()  # a second click while the first is on its way: nothing asked
        assert compare._ticket is ticket and compare._pending()
        compare.observe(app.loop.snapshot())  # no B in it yet: the controls stay
        assert app.loop.snapshot().b is None
    drawn(app, ticket)
    assert app.loop.snapshot().b is not None and not compare._pending()
    assert wait_until(lambda: app.gui.compare.disabled and not app.gui.keep_a.disabled, 30.0)
    compare.keep("a")
    drawn(app, compare._ticket)
    assert app.loop.snapshot().b is None
    assert wait_until(lambda: not app.gui.compare.disabled, 30.0)


def test_the_stepping_switch_holds_a_click_until_a_snapshot_shows_it(app: Playground) -> None:
    stepping, switch = app.view("stepping"), app.gui.stepping
    drawn(app, app.loop.reset())
    assert wait_until(lambda: switch.value is True and not switch.disabled, 30.0)
    with loop_held(app):
        switch.value = False  # a click: its callback queues the change
        ticket = stepping._ticket
        assert isinstance(ticket, Ticket) and not ticket.applied
        stale = app.loop.snapshot()
        assert stale.attractor(STEPPING).values["enabled"] is True
        stepping.observe(stale)  # still on in it: the switch is not put back
        assert switch.value is False
    drawn(app, ticket)
    assert app.loop.snapshot().attractor(STEPPING).values["enabled"] is False
    assert switch.value is False
    switch.value = True
    drawn(app, stepping._ticket)
    assert app.loop.snapshot().attractor(STEPPING).values["enabled"] is True
    assert wait_until(lambda: switch.value is True, 30.0)
