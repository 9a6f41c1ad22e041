"""A classroom (``wbmc playground --classroom N``): a robot for every browser.

Each browser that connects gets a seat (:class:`~wbmc.app.playground.seat.Seat`): its own
simulation on the playground's scene, its own board, timeline, compare, realism and pushes,
drawn on that browser's own page (viser's per-client GUI and scene; the floor and lights are
the server's, shared). Up to ``N`` seats; the next browser is told the class is full and gets
a view-only copy of the first robot, as does a view-only link.

A browser is known by a cookie the page sets (:func:`~wbmc.app.playground.security.browser_id`):
when it leaves, its robot waits ``classroom_grace_s`` for it, paused (a reload gets it back,
as it was); after that the seat is reset to the scene's start and given to the next browser
that needs one. Each robot's loop is its own thread; the torque traces stream to Rerun for the
first robot only (each page plots its own robot).
"""

from __future__ import annotations

import logging
import sys
import threading
import time
import warnings
from pathlib import Path
from typing import Any

from wbmc.app.playground.clients import browser_id, client_role, gate_of
from wbmc.app.playground.seat import ClientSurface, Seat
from wbmc.app.playground.security import VIEW

log = logging.getLogger(__name__)

REAP_PERIOD_S = 1.0  # [s] how often seats whose browser left are looked at
# [s] Python's thread switch interval while a classroom runs (the default 5 ms): each robot's
# loop takes the GIL briefly between its C++ steps, and with 8 loops and 8 pages a loop waited
# up to a whole interval each time (bench/classroom.py, 8 robots: real-time factors 0.79-0.82
# at 5 ms, 0.96-0.99 at 0.5 ms, 0.92-0.95 at 1 ms, 0.89-0.95 at 0.1 ms)
SWITCH_INTERVAL_S = 0.0005


class Classroom:
    """The seats of a classroom and which browser sits where.

    Args:
        server: the viser server (its clients connect and leave here).
        cfg: the playground's options (``classroom``: the most robots; ``classroom_grace_s``).
        first: the first robot's seat (made by the playground: its Rerun stream).
        scene_path, model_dirs: what every other seat starts on and may load.
        stage: the shared floor and lights (the views read it).
    """

    def __init__(
        self,
        server: Any,
        cfg: Any,
        first: Seat,
        scene_path: Path,
        model_dirs: tuple[Path, ...],
        stage: Any,
    ) -> None:
        self.server, self.cfg, self.stage = server, cfg, stage
        self.capacity = int(cfg.classroom)
        self.grace_s = float(cfg.classroom_grace_s)
        self._scene_path, self._model_dirs = scene_path, model_dirs
        self.seats: list[Seat] = [first]
        self._owner: dict[int, Any] = {}  # seat index -> browser id (None: unknown) of its owner
        self._owner_client: dict[int, int] = {}  # seat index -> client id while connected
        self._client_seat: dict[int, tuple[int, bool]] = {}  # client id -> (seat, owner?)
        self._left_at: dict[int, float] = {}  # seat index -> [s, monotonic] its owner left
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._reaper: threading.Thread | None = None
        first.loop.pause()  # nobody's yet

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        # a page drawn just as its browser leaves: viser warns per message; nothing is lost
        warnings.filterwarnings(
            "ignore", message=r"Queued a \w+ on a closed connection", category=UserWarning
        )
        self._switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self.seats[0].start()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._reaper = threading.Thread(target=self._reap, name="wbmc-classroom", daemon=True)
        self._reaper.start()

    def stop(self) -> None:
        self._stop.set()
        for seat in self.seats[1:]:  # the first is the playground's
            seat.stop()
        sys.setswitchinterval(getattr(self, "_switch_interval", sys.getswitchinterval()))

    # ------------------------------------------------------------------ who sits where
    def seat_of(self, client_id: int) -> tuple[Seat, bool] | None:
        """(the seat, whether the browser owns it) of a connected browser."""
        with self._lock:
            found = self._client_seat.get(client_id)
            if found is None or found[0] >= len(self.seats):  # (its seat is being made)
                return None
            return self.seats[found[0]], found[1]

    def occupied(self) -> int:
        """How many seats have their browser connected."""
        with self._lock:
            return len(self._owner_client)

    def reserved(self) -> int:
        """How many seats are taken: their browser connected, or away within the grace."""
        with self._lock:
            return len(self._owner)

    def _choose(self, client_id: int, browser: Any, view_token: bool) -> tuple[int, bool]:
        """(seat index, owner?) for a browser arriving (under the lock): its own seat back,
        a free one, a new one, or a view-only copy of the first robot."""
        if view_token:
            return 0, False
        if browser is not None:
            for i, owner in self._owner.items():
                if owner == browser and i not in self._owner_client:
                    return i, True  # a reload: its robot, as it was
        for i in range(len(self.seats)):
            if i not in self._owner:
                return i, True  # free (never taken, or reset after its grace)
        if len(self.seats) < self.capacity:
            return len(self.seats), True
        return 0, False

    def _connect(self, client: Any) -> None:
        """viser's thread pool: seat the browser and build its page."""
        cid = client.client_id
        browser = browser_id(self.server, cid)
        view_token = client_role(self.server, cid) == VIEW
        with self._lock:
            index, owner = self._choose(cid, browser, view_token)
            if owner:
                self._owner[index] = browser
                self._owner_client[index] = cid
                self._left_at.pop(index, None)
            self._client_seat[cid] = (index, owner)
            new = index == len(self.seats)
        if not owner and not view_token:
            self.server_gate_view_only(cid, True)
        try:
            if new:
                seat = Seat(
                    self.cfg, self._scene_path, self.cfg.scenes_dir, self._model_dirs,
                    label=f"robot {index + 1}",
                )  # fmt: skip
                seat.loop.pause()
                with self._lock:
                    self.seats.append(seat)
                seat.start()
            seat = self.seats[index]
            if owner:
                heading = f"**Your robot: {seat.label}** (yours alone)"
            else:
                why = "a view-only link" if view_token else "the classroom is full"
                heading = f"**{seat.label}, view-only** ({why})"
            surface = ClientSurface(self.server, client)
            seat.add_page(cid, surface, stage=self.stage, owner=owner, heading=heading)
        except Exception as exc:
            log.exception("classroom: seating client %s: %s", cid, exc)
            self._release(cid)
            client.add_notification(
                "No robot", f"could not start a robot for this browser: {exc}", color="red"
            )
            return
        if owner:
            seat.loop.resume()
            client.add_notification(
                f"Your robot: {seat.label}",
                f"yours alone (a classroom of up to {self.capacity}); a reload within "
                f"{self.grace_s:g} s gets it back",
                auto_close_seconds=8.0,
            )
        elif view_token:
            client.add_notification(
                "View-only", f"this link shows {seat.label}; changes are not applied"
            )
        else:
            client.add_notification(
                "The classroom is full",
                f"all {self.capacity} robots are taken: you see {seat.label}, view-only "
                "(reload when a seat frees up)",
                auto_close_seconds=None,
                color="yellow",
            )
        log.info("classroom: client %s at %s%s", cid, seat.label, "" if owner else " (view-only)")

    def _disconnect(self, client: Any) -> None:
        cid = client.client_id
        found = self._release(cid)
        if found is None:
            return
        index, owner = found
        seat = self.seats[index]
        seat.remove_page(cid)
        if owner:
            seat.loop.pause()  # waits for its browser: a reload gets it as it was

    def _release(self, cid: int) -> tuple[int, bool] | None:
        self.server_gate_view_only(cid, False)
        with self._lock:
            found = self._client_seat.pop(cid, None)
            if found is not None and found[1] and self._owner_client.get(found[0]) == cid:
                del self._owner_client[found[0]]
                self._left_at[found[0]] = time.monotonic()
            return found

    def server_gate_view_only(self, cid: int, on: bool) -> None:
        """Mark a browser view-only in the server's gate (its changes refused there)."""
        gate = gate_of(self.server)
        if gate is None:
            return
        if on:
            gate.view_only_clients.add(cid)
        else:
            gate.view_only_clients.discard(cid)

    def _reap(self) -> None:
        """Seats whose browser left more than the grace period ago: reset, free for anyone."""
        while not self._stop.wait(REAP_PERIOD_S):
            now = time.monotonic()
            with self._lock:
                due = [
                    i for i, since in self._left_at.items()
                    if i in self._owner and i not in self._owner_client
                    and now - since >= self.grace_s
                ]  # fmt: skip
                for i in due:
                    del self._owner[i], self._left_at[i]
            for i in due:
                seat = self.seats[i]
                seat.loop.reset()
                seat.loop.pause()
                log.info(
                    "classroom: %s freed (its browser left %.0f s ago)", seat.label, self.grace_s
                )
