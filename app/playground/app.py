"""``wbmc playground``: COMAN live under the attractors, in the browser.

Lifecycle and threads. Three kinds of thread, following :mod:`wbmc.loop`'s contract:

- the loop thread (:class:`~wbmc.loop.SimLoop`) owns the simulation and streams ticks to Rerun
  (:class:`~wbmc.app.playground.stream.RerunStream`: the recorder copies rows, its own thread sends
  them);
- viser's callback threads run :class:`~wbmc.app.playground.commands.Commands`: validate, queue,
  return;
- the render thread (:meth:`~wbmc.app.playground.seat.Seat._render`, one per robot) reads
  snapshots and alone writes the scene, the status line, notices and GUI values the app sets
  itself, through the page's views (:mod:`wbmc.app.playground.views`: one file each, discovered),
  which it builds, draws and tells of resets and robot switches.

GUI handles are shared by every connected browser, so a control changed in one shows in all;
in a classroom (``--classroom N``) each browser has a robot and a page of its own.
"""

from __future__ import annotations

import logging
import socket
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import viser
from wbmc.app.playground.commands import Commands, Notices
from wbmc.app.playground.handles import GuiHandles
from wbmc.app.playground.page import Page
from wbmc.app.playground.panels import GuiSync
from wbmc.app.playground.robot_scene import TempFolder, write_model_scene
from wbmc.app.playground.seat import Seat
from wbmc.app.playground.security import Access, check_port_free, is_wildcard, serve_viser
from wbmc.app.playground.stream import RerunStream
from wbmc.app.playground.views.simulation import Simulation
from wbmc.app.playground.views.targets import Targets
from wbmc.app.scene_view import setup_stage

from wbmc.attractors import site_attractor_name
from wbmc.loop import SimLoop
from wbmc.scene import SCENES_DIR, resolve_scene

log = logging.getLogger(__name__)

RerunMode = Literal["embedded", "external", "off"]
RECORDER_CLOSE_S = 1.5  # [s] at most, to send the rows still queued to Rerun when stopping


@dataclass
class PlaygroundConfig:
    """Command-line options of the playground."""

    host: str = "127.0.0.1"
    port: int = 8080
    scene: str = "stand"
    rerun: RerunMode = "embedded"
    rerun_url: str = "rerun+http://127.0.0.1:9876/proxy"  # for rerun = "external"
    rerun_grpc_port: int | None = 9876
    rerun_web_port: int | None = 9090
    save_rrd: Path | None = None
    rerun_memory_limit: str = "256MiB"  # the Rerun server's buffer for late viewers
    log_rate_hz: float = 50.0
    render_hz: float = 40.0
    pacing: Literal["realtime", "fast"] = "realtime"
    scenes_dir: Path = SCENES_DIR
    allowed_origins: tuple[
        str, ...
    ] = ()  # besides the page's own (see wbmc.app.playground.security)
    token: str | None = None  # required from every client (generated beyond loopback)
    view_token: str | None = None  # a view-only link (generated with a token)
    rerun_host: str = "127.0.0.1"  # where the embedded Rerun server listens
    model_dirs: tuple[Path, ...] = ()  # besides assets/: the models an uploaded scene may name
    model: Path | None = None  # a robot's MJCF: start on the scene `wbmc init` writes for it
    servos_as_motors: bool = False  # with ``model``: its servos driven as torque motors
    classroom: int = 0  # > 0: a robot for each browser, up to this many (0: one for all)
    classroom_grace_s: float = 60.0  # [s] a robot whose browser left waits this long for it


class Playground:
    """The web app: a viser server, the simulation loop, Rerun, and the page's views between
    them. ``page.views`` holds the views by name, ``page.view(cls)`` one by class (typed), and
    ``page.gui`` their GUI handles by the names tests and benchmarks use.

    With ``classroom`` > 0 every browser gets its own robot (:mod:`wbmc.app.playground.classroom`);
    ``loop``, ``page`` and the rest then name the first robot's."""

    def __init__(self, config: PlaygroundConfig | None = None) -> None:
        self.cfg = config or PlaygroundConfig()
        self.access = Access.resolve(self.cfg.host, self.cfg.token, self.cfg.view_token)
        self._temp: TempFolder | None = None  # the app's own files (a --model's scene)
        model_dirs = self.cfg.model_dirs
        self.stream = RerunStream(self.cfg)
        try:
            if self.cfg.model is not None:  # its scene, in the dropdown; its folder offered
                self._temp = TempFolder()
                scene_path = write_model_scene(
                    self.cfg.model, self._temp.path, self.cfg.servos_as_motors
                )
                model_dirs = (*model_dirs, Path(self.cfg.model).resolve().parent)
            else:
                scene_path = resolve_scene(self.cfg.scene, self.cfg.scenes_dir)
            self._scene_path, self._model_dirs = scene_path, model_dirs
            self.seat = Seat(
                self.cfg, scene_path, self.cfg.scenes_dir, model_dirs,
                on_step=self.stream, label="robot 1",
            )  # fmt: skip
        except BaseException:
            if self._temp is not None:
                self._temp.remove()
            raise
        self.server: viser.ViserServer | None = None
        self.classroom: Any = None  # the seats of a classroom (None: one robot for all)

    # the first robot's parts, by the names tests and benchmarks use
    @property
    def loop(self) -> SimLoop:
        return self.seat.loop

    @property
    def commands(self) -> Commands:
        return self.seat.commands

    @property
    def notices(self) -> Notices:
        return self.seat.notices

    @property
    def sync(self) -> GuiSync:
        return self.seat.sync

    @property
    def page(self) -> Page | None:
        return self.seat.first_page

    @property
    def _last_resets(self) -> int:  # the resets the page shows
        return self.seat._last_resets  # noqa: SLF001

    @property
    def _last_serial(self) -> int:  # the snapshot the page drew last
        return self.seat.drawn_serial

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start Rerun, the web server, the page and the threads. A taken port raises
        ``PortInUse`` naming the option (nothing is left running: call :meth:`stop` as usual)."""
        check_port_free(self.cfg.host, self.cfg.port, "--port")
        robot = self.seat.robot
        self.stream.start(robot.joint_names, self.seat.start_names, robot.studied_joint)
        self.seat.recorder, self.seat.rerun_urls = self.stream.recorder, self.stream.urls
        self.server = serve_viser(
            self.cfg.host, self.cfg.port, self.cfg.allowed_origins, access=self.access,
            browser_cookie=self.cfg.classroom > 0,
        )  # fmt: skip
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        stage = setup_stage(self.server)
        if self.cfg.classroom > 0:
            from wbmc.app.playground.classroom import Classroom

            self.classroom = Classroom(
                self.server, self.cfg, self.seat, self._scene_path, self._model_dirs, stage
            )
            self.classroom.start()
            return
        self.seat.add_page(None, self.server, stage=stage)
        self.seat.start()

    def stop(self) -> bool:
        """Stop the threads, the recorder (its Rerun server child and temp folder) and the web
        server. Returns whether the Rerun stream took every row: False when it is down or
        stuck (its rows are dropped after :data:`RECORDER_CLOSE_S`; the process should then
        end without waiting on the Rerun SDK's own flush at exit)."""
        if self.classroom is not None:
            self.classroom.stop()
        self.seat.stop()
        clean = True
        if self.recorder is not None:
            try:
                clean = bool(self.recorder.close(timeout=RECORDER_CLOSE_S))
            except Exception as exc:  # never hang the shutdown on the recorder
                log.warning("closing the recorder: %s", exc)
                clean = False
        if self.server is not None:
            self.server.stop()
        if self._temp is not None:
            self._temp.remove()
        return clean

    @property
    def url(self) -> str:
        assert self.server is not None
        return f"http://{self.cfg.host}:{self.server.get_port()}"

    def links(self) -> list[tuple[str, str]]:
        """(what, URL) to print: the page (with its token), and the view-only link."""
        assert self.server is not None
        host = socket.gethostname() if is_wildcard(self.cfg.host) else self.cfg.host
        base = f"http://{f'[{host}]' if ':' in host else host}:{self.server.get_port()}"
        if self.access.token is None:
            return [("open", base)]
        out = [("open", f"{base}/?token={self.access.token}")]
        return out + [("view-only link", f"{base}/?token={self.access.view_token}")]

    @property
    def scene_path(self) -> Path:
        return self.commands.scene_path

    @property
    def recorder(self) -> Any:
        return self.stream.recorder

    @property
    def rerun_urls(self) -> Any:
        return self.stream.urls

    @property
    def gui(self) -> GuiHandles:
        """The GUI handles by name (``app.gui.push_mag``), read from the views that declare
        them (:class:`~wbmc.app.playground.handles.GuiHandles`)."""
        assert self.page is not None
        return self.page.gui

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.seat.robot.joint_names  # (the robot shown now)

    def view(self, name: str) -> Any:
        """The page's view registered as ``name`` (e.g. ``"joint_plot"``; tests and
        benchmarks: the views reach each other by class, ``page.view(JointPlot)``)."""
        assert self.page is not None
        return self.page.views[name]

    # ------------------------------------------------------------------ commands (any thread)
    def notify(self, title: str, body: str) -> None:
        """Tell every connected browser (and the status line) what happened."""
        self.notices.add(title, body)

    def set_attractor(self, name: str, field: str, value: Any, *, check=None) -> bool:
        return self.commands.set_attractor(name, field, value, check=check) is not None

    def push(self, direction_deg: float, magnitude_n: float, duration_s: float) -> bool:
        return self.commands.push(direction_deg, magnitude_n, duration_s)

    def set_target(self, site: str, position: Any) -> bool:
        """Move the target of the end effector on ``site`` (switched on); a refused one puts
        the gizmo back."""
        return self._targets().set_target(site_attractor_name(site), position)

    def release_target(self, site: str) -> None:
        self._targets().release(site_attractor_name(site))

    def load_scene(self, name: str) -> bool:
        assert self.page is not None
        return bool(self.page.view(Simulation).load_scene(name))

    def _targets(self) -> Targets:
        assert self.page is not None
        return self.page.view(Targets)


def _say(text: str) -> None:
    """Print, unless the terminal is gone (after SIGHUP)."""
    try:
        print(text, flush=True)
    except OSError:
        pass


def main_playground(cfg: PlaygroundConfig) -> int:
    """Run the playground until Ctrl-C, SIGTERM or SIGHUP (a closed terminal); every child
    process and temp folder ends with it (a SIGKILL is covered by the children's parent-death
    signal and the next start's clean-up).

    The signal handlers only set a flag (raising from a handler could leave a lock held by
    whatever the main thread was doing); the main thread then stops the app."""
    import signal

    stop = threading.Event()

    def request_stop(_signum: int, _frame: Any) -> None:
        stop.set()

    # SIGINT too: a process started with SIGINT ignored (by a shell's background job, a test
    # runner) would otherwise not stop on Ctrl-C / kill -INT
    wanted = (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None))
    previous = {s: signal.signal(s, request_stop) for s in wanted if s is not None}
    app: Playground | None = None
    try:
        app = Playground(cfg)
        if not stop.is_set():
            app.start()
            (what, url), *more = app.links()
            room = f", a robot per browser for up to {cfg.classroom}" if cfg.classroom else ""
            _say(
                f"wbmc playground: {what} {url}  (scene {app.scene_path.stem}{room}; "
                "Ctrl-C to stop)"
            )
            for what, url in more:
                _say(f"  {what}: {url}")
            if app.rerun_urls is not None:
                _say(f"  Rerun viewer: {app.rerun_urls.web}")
        while not stop.wait(0.5):
            pass
    finally:
        clean = app.stop() if app is not None else True
        for s, handler in previous.items():
            signal.signal(s, handler)
    if not clean:  # a Rerun stream down: its SDK would wait for it at exit (and abort)
        _end_now(0)
    return 0


def _end_now(code: int) -> None:
    """End the process at once (everything of ours is stopped and removed already), skipping
    the interpreter's exit handlers: the Rerun SDK's flush of a dead gRPC stream waits 5 s and
    then aborts the process."""
    import os
    import sys

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)
