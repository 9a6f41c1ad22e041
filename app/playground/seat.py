"""A seat: one robot and the pages that show it. Its simulation loop, its commands, its
notices, and a render thread that draws its pages (:mod:`wbmc.app.playground.app` has one seat on
the server's shared GUI; a classroom, :mod:`wbmc.app.playground.classroom`, a seat per browser).

A page is built on a *surface*: the server itself (every browser sees the same GUI handles)
or one browser's own GUI and scene (:class:`ClientSurface`: what viser calls per-client
state). The views use the same few names on both."""

from __future__ import annotations

import logging
import queue
import threading
import time
from pathlib import Path
from typing import Any

from wbmc.app.playground.commands import Commands, Notices
from wbmc.app.playground.page import Page, RobotInfo
from wbmc.app.playground.panels import GuiSync
from wbmc.app.playground.views import view_classes

from wbmc.history import EVERY_TICKS
from wbmc.loop import SimLoop, Snapshot, attractor_views
from wbmc.scene import load_scene, simulation_from_scene

log = logging.getLogger(__name__)

# [Hz] a classroom page's frame rate and its robot's snapshot rate: N robots share the cores
CLASSROOM_RENDER_HZ = 20.0
# ticks between two history moments of a classroom robot (50 ms): a fifth of the moments (and
# of their memory) of a single robot's, its ticks in longer C++ calls; showing a past tick
# replays at most 49
CLASSROOM_HISTORY_EVERY = 50


class _ClientCamera:
    """One browser's camera under the names of viser's ``initial_camera``."""

    def __init__(self, client: Any) -> None:
        self._camera = client.camera

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "_camera":
            object.__setattr__(self, name, value)
            return
        target = {"up": "up_direction"}.get(name, name)
        try:
            setattr(self._camera, target, value)
        except Exception as exc:  # a browser that just left
            log.debug("camera %s: %s", name, exc)


class ClientSurface:
    """One browser's GUI and scene, with the names the views use on the server (``gui``,
    ``scene``, ``atomic``, ``initial_camera``, ``get_clients``, ``on_client_connect``)."""

    def __init__(self, server: Any, client: Any) -> None:
        self.server, self.client = server, client
        self.gui, self.scene = client.gui, client.scene
        self.client_id = client.client_id
        self.initial_camera = _ClientCamera(client)
        self._websock_server = server._websock_server  # noqa: SLF001 - browser_host reads it

    def atomic(self) -> Any:
        return self.client.atomic()

    def get_clients(self) -> dict[int, Any]:
        return {self.client_id: self.client}

    def on_client_connect(self, cb: Any) -> None:
        cb(self.client)  # this surface's browser is connected already

    def get_port(self) -> int:
        return self.server.get_port()


class Seat:
    """One robot (its simulation from ``scene_path``) and its pages.

    Args:
        cfg: the playground's options (pacing, render rate, Rerun).
        scene_path, scenes_dir, model_dirs: the scene it starts on and what it may load.
        on_step: the loop's logger (the Rerun stream's), or None.
        recorder, rerun_urls: what the Rerun view shows (None: no stream for this robot).
        label: how the seat is named in the log and on its page ("robot 3").
    """

    def __init__(
        self,
        cfg: Any,
        scene_path: Path,
        scenes_dir: Path,
        model_dirs: tuple[Path, ...],
        *,
        on_step: Any = None,
        recorder: Any = None,
        rerun_urls: Any = None,
        label: str = "",
    ) -> None:
        self.cfg, self.label = cfg, label
        sim = simulation_from_scene(load_scene(scene_path))
        self.robot = RobotInfo.of(sim.robot)
        self.start_names = tuple(a.name for a in sim.attractors)
        self.recorder, self.rerun_urls = recorder, rerun_urls
        self.notices = Notices()
        self.sync = GuiSync(self.notices.sender)
        classroom = getattr(cfg, "classroom", 0) > 0
        every = CLASSROOM_HISTORY_EVERY if classroom else EVERY_TICKS
        self.loop = SimLoop(sim, pacing=cfg.pacing, on_step=on_step, history_every=every)
        self.render_hz = float(cfg.render_hz)
        if classroom:  # (a snapshot no page draws is time lost)
            self.render_hz = min(self.render_hz, CLASSROOM_RENDER_HZ)
            self.loop.publish_period = max(self.loop.publish_period, 1.0 / self.render_hz)
        self.commands = Commands(self.loop, self.notices, scene_path, scenes_dir, model_dirs)
        self._pages: dict[Any, tuple[Page, Any]] = {}  # key -> (page, its surface)
        self._pages_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._names: tuple[str, ...] = self.start_names
        self._last_resets = -1
        self._last_serial: dict[Any, int] = {}

    # ------------------------------------------------------------------ pages
    def add_page(
        self,
        key: Any,
        surface: Any,
        *,
        stage: Any = None,
        owner: bool = True,
        heading: str | None = None,
    ) -> Page:
        """Build the page for ``surface`` (a browser's, or the server's shared one) and draw
        it from the next frame. ``owner``: its views set what the loop computes for them
        (a view-only copy's do not). ``heading``: a line of markdown above the controls."""
        if heading is not None:
            surface.gui.add_markdown(heading)
        page = Page(
            surface, self.loop, self.commands, self.notices, self.sync, self.cfg, self.robot,
            recorder=self.recorder, rerun_urls=self.rerun_urls, stage=stage,
        )  # fmt: skip
        page.build(view_classes(), producers=owner)
        page.set_robot(self.robot)
        snap = self.loop.snapshot()
        page.reset(snap, snap.attractors, changed=True)
        with self._pages_lock:
            self._pages[key] = (page, surface)
        return page

    def remove_page(self, key: Any) -> None:
        with self._pages_lock:
            self._pages.pop(key, None)
            self._last_serial.pop(key, None)

    def pages(self) -> list[tuple[Any, Page, Any]]:
        with self._pages_lock:
            return [(k, p, s) for k, (p, s) in self._pages.items()]

    @property
    def drawn_serial(self) -> int:
        """The newest snapshot every page has drawn (-1: none yet)."""
        with self._pages_lock:
            drawn = [self._last_serial.get(k, -1) for k in self._pages]
        return min(drawn, default=-1)

    @property
    def first_page(self) -> Page | None:
        pages = self.pages()
        return pages[0][1] if pages else None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        snap = self.loop.snapshot()
        self._last_resets = snap.resets
        self.loop.start()
        self._thread = threading.Thread(target=self._render, name="wbmc-render", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        self._stop.set()
        self.loop.stop()
        if self._thread is not None:
            self._thread.join(timeout)

    # ------------------------------------------------------------------ the render thread
    def _render(self) -> None:
        """Frames on a fixed schedule of ``render_hz`` (deadlines, so the views drawn every
        other frame really update at half of it)."""
        period = 1.0 / self.render_hz
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            next_frame += period
            try:
                self.frame()
            except Exception as exc:  # the page must keep updating
                log.exception("render: %s", exc)
            delay = next_frame - time.perf_counter()
            if delay < -period:  # fell behind (a slow frame): start the schedule again
                next_frame = time.perf_counter()
            time.sleep(max(0.0, delay))

    def frame(self) -> None:
        """One frame: notices and downloads delivered, a reset shown, the new snapshot
        drawn on every page."""
        pages = self.pages()
        self._deliver_notices(pages)
        self._deliver_downloads()
        snap = self.loop.snapshot()
        if snap.resets != self._last_resets:
            self._after_reset(snap, pages)
            self._last_resets = snap.resets  # after the GUI shows the new scene
        for key, page, _ in pages:
            if self._last_serial.get(key) != snap.serial:
                self._last_serial[key] = snap.serial
                page.draw(snap)

    def _after_reset(self, snap: Snapshot, pages: list[tuple[Any, Page, Any]]) -> None:
        """A reset or a scene switch: the views rebuild what depends on the attractor set when
        it changed, else show the scene's values again; a new robot first.

        The values are read from the loop after every request queued so far (the render
        thread may wait for that, briefly; UI callbacks never do): the snapshot published at
        the reset would miss a change a user made just after it."""
        try:
            views = self.loop.submit(attractor_views, wait=True, timeout=2.0)
        except Exception:  # the loop did not answer: the snapshot's values
            views = snap.attractors
        assert isinstance(views, tuple)
        robot_changed = snap.robot != self.robot.path
        if robot_changed:  # another robot: its view, joints and clicks
            try:
                robot = self.loop.submit(lambda sim: sim.robot, wait=True, timeout=2.0)
            except Exception as exc:  # the loop did not answer: try again at the next reset
                log.warning("robot switch: %s", exc)
            else:
                self.robot = RobotInfo.of(robot)
                for _, page, _ in pages:
                    page.set_robot(self.robot)
        names = tuple(a.name for a in views)
        for _, page, _ in pages:
            page.reset(snap, views, changed=robot_changed or names != self._names)
        self._names = names

    def _deliver_downloads(self) -> None:
        """Send the files the loop wrote for a browser (Save as scene) to that browser."""
        while True:
            try:
                client, name, content = self.commands.downloads.get_nowait()
            except queue.Empty:
                return
            try:
                client.send_file_download(name, content, save_immediately=True)
            except Exception as exc:  # a client that just left
                log.warning("download %s: %s", name, exc)

    def _deliver_notices(self, pages: list[tuple[Any, Page, Any]]) -> None:
        pending = self.notices.take()
        if not pending:
            return
        for _, _, surface in pages:
            for client_id, client in surface.get_clients().items():
                for title, body, to in pending:
                    if to is not None and to != client_id:  # another browser's refusal
                        continue
                    try:
                        client.add_notification(title, body, auto_close_seconds=6.0, color="red")
                    except Exception:  # a client that just left
                        pass
