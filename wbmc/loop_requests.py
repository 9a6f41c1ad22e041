"""Requests to the loop thread: queued by any thread, served by the loop between two ticks, each
with a :class:`Ticket` saying when the loop applied it (see :mod:`wbmc.loop`)."""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from wbmc.history import Twin
    from wbmc.sim import Simulation
    from wbmc.snapshot import Snapshot

log = logging.getLogger(__name__)

Robots = Literal["edited", "all", "a", "b"]  # which robots a request runs on
Request = Callable[["Simulation"], object]


class Ticket:
    """A request queued to the loop thread, and when the loop applied it.

    The loop marks it applied after running the request (or dropping it: robot B gone), with
    ``serial``: the serial of the first snapshot published after it, the first one showing its
    outcome (:meth:`shown_in`). A UI that must not show stale values while its request is on
    its way waits for that snapshot, never on wall time; :meth:`wait` blocks (scripts, tests,
    the render thread) on the same event."""

    def __init__(self) -> None:
        self._applied = threading.Event()
        self.serial: int | None = None  # the first snapshot showing the outcome (once applied)
        self.result: object = None  # what the request returned (robot A's, or the only one)
        self.error: BaseException | None = None  # what it raised, or why it was dropped

    def mark_applied(self, serial: int) -> None:
        """(The loop thread) the request ran; snapshots from ``serial`` on show its outcome."""
        self.serial = serial
        self._applied.set()

    @property
    def applied(self) -> bool:
        """Whether the loop has run (or dropped) the request."""
        return self._applied.is_set()

    def shown_in(self, snap: Snapshot) -> bool:
        """Whether ``snap`` was published after the loop applied the request."""
        serial = self.serial
        return serial is not None and snap.serial >= serial

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the loop applied the request (False: ``timeout`` [s] passed first)."""
        return self._applied.wait(timeout)

    def outcome(self, timeout: float) -> object:
        """Block until the loop applied the request, then its result (its exception raised;
        TimeoutError after ``timeout`` [s])."""
        if not self.wait(timeout):
            raise TimeoutError("the simulation loop did not answer in time")
        if self.error is not None:
            raise self.error
        return self.result


class Requests:
    """Requests from other threads, served by the loop thread between two ticks."""

    def __init__(self) -> None:
        self._queue: queue.Queue[tuple[Request, Ticket, Robots]] = queue.Queue()

    def submit(self, fn: Request, robots: Robots) -> Ticket:
        """Queue ``fn``; its ticket."""
        ticket = Ticket()
        self._queue.put((fn, ticket, robots))
        return ticket

    def run(
        self, targets: Callable[[Robots], list[Simulation]], next_serial: Callable[[], int]
    ) -> str | None:
        """Serve every request waiting on its robots (``targets``), in the loop thread, each
        ticket marked applied with ``next_serial()`` (the next snapshot's): None if none
        waited, else the last failure's message ("" if none failed)."""
        error: str | None = None
        while True:
            try:
                fn, ticket, robots = self._queue.get_nowait()
            except queue.Empty:
                return error
            error = error or ""
            try:
                sims = targets(robots)
            except LookupError as exc:  # its robot is gone (B, after the comparison ended)
                ticket.error = exc
                log.info("request dropped: %s", exc)
                sims = []
            try:
                for i, sim in enumerate(sims):
                    out = fn(sim)
                    if i == 0:
                        ticket.result = out
            except Exception as exc:  # a bad request must not kill the loop
                ticket.error = exc
                error = f"{type(exc).__name__}: {exc}"
                log.warning("request failed: %s", error)
            finally:
                ticket.mark_applied(next_serial())


def request_targets(
    a: Simulation, b: Twin | None, editing: str, robots: Robots
) -> list[Simulation]:
    """The robots a request runs on (see :meth:`SimLoop.submit`); LookupError for B without
    a comparison."""
    if robots == "b":
        if b is None:
            raise LookupError("a request for robot B after the comparison ended: dropped")
        return [b.sim]
    if b is None or robots == "a":
        return [a]
    if robots == "all":
        return [a, b.sim]
    return [b.sim] if editing == "b" else [a]
