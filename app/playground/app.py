"""``wbmc playground``: COMAN live under the attractors, in the browser.

Lifecycle and threads. Three kinds of thread, following :mod:`wbmc.loop`'s contract:

- the loop thread (:class:`~wbmc.loop.SimLoop`) owns the simulation and streams ticks to Rerun
  (:class:`~app.recording.Recorder` copies rows; its own thread sends them);
- viser's callback threads run :class:`~app.playground.commands.Commands`: validate, queue,
  return;
- the render thread (:meth:`Playground._render`) reads snapshots and alone writes the scene,
  the status line, notices and GUI values the app sets itself; on a scene switch it rebuilds the
  attractor panels and gizmos for the new scene's attractors.

GUI handles are shared by every connected browser, so a control changed in one shows in all.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import viser

from app.playground.board import BOARD_TITLE
from app.playground.commands import PUSH_DIRECTIONS, Commands, Notices, in_range
from app.playground.explain import WHAT_AM_I_SEEING
from app.playground.panels import DETAILS_FOLDER, AttractorPanels, GuiSync
from app.playground.render import CLICK_MODES, TORQUE_MODES, Gizmos, Renderer
from app.playground.security import check_port_free, serve_viser
from app.scene_view import SHADOW_OPACITY, Overlays, RobotView, setup_stage
from wbmc.attractors import site_class
from wbmc.loop import SPEED_RANGE, SimLoop, Snapshot, attractor_views
from wbmc.scene import SCENES_DIR, list_presets, load_scene, resolve_scene, simulation_from_scene
from wbmc.sim import Simulation, StepResult

log = logging.getLogger(__name__)

RerunMode = Literal["embedded", "external", "off"]
PLOT_PERIOD_S = 0.045  # [s] the in-page plots and bars: every other 40 Hz frame (20 Hz)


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
    allowed_origins: tuple[str, ...] = ()  # besides the page's own (see app.playground.security)


class Playground:
    """The web app: a viser server, the simulation loop, Rerun, and the GUI between them."""

    def __init__(self, config: PlaygroundConfig | None = None) -> None:
        self.cfg = config or PlaygroundConfig()
        scene_path = resolve_scene(self.cfg.scene, self.cfg.scenes_dir)
        sim = simulation_from_scene(load_scene(scene_path))
        self.joint_names = sim.coman.joint_names
        self._robot_model = sim.model
        self._robot_path = str(sim.coman.xml_path)
        self._start_names = tuple(a.name for a in sim.attractors)
        self.recorder: Any = None
        self.rerun_urls: Any = None
        self.notices = Notices()
        self.sync = GuiSync()
        self._stop = threading.Event()
        self._render_thread: threading.Thread | None = None
        self._last_serial = -1
        self._last_resets = -1
        self._rerun_down = False
        self.server: viser.ViserServer | None = None
        self.loop = SimLoop(sim, pacing=self.cfg.pacing, on_step=self._on_step)
        self.commands = Commands(self.loop, self.notices, scene_path, self.cfg.scenes_dir)

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        """Start Rerun, the web server and the threads. A taken port raises ``PortInUse``
        naming the option (nothing is left running: call :meth:`stop` as usual)."""
        check_port_free(self.cfg.host, self.cfg.port, "--port")
        self._start_rerun()
        self.server = serve_viser(self.cfg.host, self.cfg.port, self.cfg.allowed_origins)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        self.stage = setup_stage(self.server)
        if not str(self._robot_path).endswith("coman.xml"):  # another robot: frame it
            look_at, position = camera_for(self.loop.snapshot().xpos)
            self.server.initial_camera.look_at = look_at
            self.server.initial_camera.position = position
        self.robot = RobotView(self.server, self._robot_model)
        self.overlays = Overlays(self.server)
        self._build_gui()
        self._connect_clicks()

        self.loop.start()
        self._render_thread = threading.Thread(target=self._render, name="wbmc-render", daemon=True)
        self._render_thread.start()

    def stop(self) -> None:
        self._stop.set()
        self.loop.stop()
        if self._render_thread is not None:
            self._render_thread.join(2.0)
        if self.recorder is not None:
            try:
                self.recorder.close()
            except Exception as exc:  # never hang the shutdown on the recorder
                log.warning("closing the recorder: %s", exc)
        if self.server is not None:
            self.server.stop()

    @property
    def url(self) -> str:
        assert self.server is not None
        return f"http://{self.cfg.host}:{self.server.get_port()}"

    @property
    def scene_path(self) -> Path:
        return self.commands.scene_path

    # ------------------------------------------------------------------ rerun
    def _start_rerun(self) -> None:
        if self.cfg.rerun == "off" and self.cfg.save_rrd is None:
            return
        from app.recording import Recorder

        self.recorder = Recorder(
            self.joint_names,
            self._start_names,
            rate_hz=self.cfg.log_rate_hz,
            max_wait_s=0.0,  # the loop never waits on Rerun: a full buffer drops the row
        )
        if self.cfg.save_rrd is not None:
            self.recorder.save(self.cfg.save_rrd)
        if self.cfg.rerun == "embedded":
            check_port_free(self.cfg.host, self.cfg.rerun_grpc_port, "--rerun-grpc-port")
            check_port_free(self.cfg.host, self.cfg.rerun_web_port, "--rerun-web-port")
            self.rerun_urls = self.recorder.serve(
                host=self.cfg.host,
                grpc_port=self.cfg.rerun_grpc_port,
                web_port=self.cfg.rerun_web_port,
                server_memory_limit=self.cfg.rerun_memory_limit,
            )
        elif self.cfg.rerun == "external":
            self.recorder.connect_grpc(self.cfg.rerun_url)

    def _on_step(self, sim: Simulation, res: StepResult) -> None:
        """In the loop thread: stream the tick to Rerun (decimated by the recorder). A scene
        with another attractor set gets the recorder's channels rebuilt first."""
        rec = self.recorder
        if rec is None:
            return
        joints = sim.coman.joint_names
        if tuple(res.out.tau_attractors) != rec.attractor_names or joints != rec.joint_names:
            rec.set_attractors(tuple(res.out.tau_attractors), joints)
        if rec.wants(res.state.time):
            from wbmc.measures import measures

            rec.log_tick(
                res.state.time, res.out, res.state.q_joints, measures(res.state), res.pushes
            )

    # ------------------------------------------------------------------ commands (any thread)
    def notify(self, title: str, body: str) -> None:
        """Tell every connected browser (and the status line) what happened."""
        self.notices.add(title, body)

    def set_attractor(self, name: str, field: str, value: Any, *, check=None) -> bool:
        return self.commands.set_attractor(name, field, value, check=check)

    def push(self, direction_deg: float, magnitude_n: float, duration_s: float) -> bool:
        return self.commands.push(direction_deg, magnitude_n, duration_s)

    def push_body(self, body: str, direction: Any, magnitude_n: float, duration_s: float) -> bool:
        return self.commands.push_body(body, direction, magnitude_n, duration_s)

    def set_target(self, site: str, position: Any) -> bool:
        """Move the target of the end effector on ``site`` (switched on); a refused one puts
        the gizmo back."""
        return self.gizmos.set_target(f"{site_class().kind}_{site}", position)

    def release_target(self, site: str) -> None:
        self.gizmos.release(f"{site_class().kind}_{site}")

    def load_scene(self, name: str) -> bool:
        if self.commands.load_scene(name):
            return True
        if self.server is not None:  # show the scene still running again
            self.sync.write(lambda: setattr(self.gui_scene, "value", self.scene_path.stem))
        return False

    def _push_settings(self) -> tuple[float, float] | None:
        """The push sliders' force [N] and duration [s], if within what the sliders offer
        (a raw client can send any value); else a notice and None."""
        out = []
        for handle in (self.gui_push_mag, self.gui_push_dur):
            problem = in_range(handle.value, handle.min, handle.max)
            if problem is not None:
                self.notify("Push refused", f"{handle.label}: {problem}, got {handle.value!r}")
                return None
            out.append(float(handle.value))
        return out[0], out[1]

    def _on_push_button(self, label: Any) -> None:
        if label not in PUSH_DIRECTIONS:
            self.notify(
                "Push refused", f"direction {label!r} is not one of {list(PUSH_DIRECTIONS)}"
            )
            return
        settings = self._push_settings()
        if settings is not None:
            self.push(PUSH_DIRECTIONS[label], *settings)

    def _on_robot_click(self, body: str, ray_direction: tuple[float, float, float]) -> None:
        """A click on the robot: pushes the clicked body away from the viewer, horizontally, or
        plots the joint that moves it (the click mode)."""
        mode = self.gui_click.value
        if mode == CLICK_MODES[1]:
            self.renderer.select_joint_of_body(body)
            return
        if mode != CLICK_MODES[0]:
            return
        settings = self._push_settings()
        if settings is None:
            return
        d = np.array(ray_direction, dtype=float)
        d[2] = 0.0
        self.push_body(body, d, *settings)

    def _on_preset(self, label: Any) -> None:
        presets = dict(list_presets(self.cfg.scenes_dir))
        if label not in presets:
            self.notify("Preset refused", f"{label!r} is not one of {list(presets)}")
            return
        self.load_scene(presets[label].stem)

    def _on_upload(self, handle: Any) -> None:
        uploaded = handle.value
        self.commands.load_scene_file(uploaded.name, uploaded.content)

    def _on_shadows(self, on: Any) -> None:
        on = bool(on)
        self.stage.sun.cast_shadow = on
        self.stage.floor.shadow_opacity = SHADOW_OPACITY if on else 0.0

    def _on_speed(self, value: Any) -> None:
        if not self.commands.set_speed(value):
            speed = self.loop.snapshot().speed
            self.sync.write(lambda: setattr(self.gui_speed, "value", speed))

    # ------------------------------------------------------------------ GUI
    @property
    def gui_weight(self) -> dict[str, Any]:
        return self.panels.weight

    @property
    def gui_enabled(self) -> dict[str, Any]:
        return self.panels.enabled

    @property
    def gui_params(self) -> dict[tuple[str, str], Any]:
        return self.panels.params

    def _build_gui(self) -> None:
        assert self.server is not None
        gui, on = self.server.gui, self.sync.on_update
        self.gui_status = gui.add_markdown("starting ...")
        loop = self.loop
        snap = self.loop.snapshot()
        board = gui.add_folder(BOARD_TITLE)
        with gui.add_folder("Presets and scene files"):
            labels = tuple(label for label, _ in list_presets(self.cfg.scenes_dir))
            if labels:
                self.gui_presets = gui.add_button_group("presets", labels)
                self.gui_presets.on_click(lambda _: self._on_preset(self.gui_presets.value))
            self.gui_save = gui.add_button(
                "Save as scene",
                icon=viser.Icon.DOWNLOAD,
                hint="the current weights, "
                "parameters and targets as a scene file (for wbmc run and the scene list)",
            )
            self.gui_save.on_click(lambda event: self.commands.save_scene(event.client))
            self.gui_upload = gui.add_upload_button(
                "Load scene file", icon=viser.Icon.UPLOAD, mime_type=".toml"
            )
            self.gui_upload.on_upload(lambda _: self._on_upload(self.gui_upload))
        with gui.add_folder("Simulation"):
            names = self.commands.scene_names()
            self.gui_scene = gui.add_dropdown("scene", names, initial_value=self.scene_path.stem)
            on(self.gui_scene, self.load_scene)
            lo, hi = SPEED_RANGE
            self.gui_speed = gui.add_slider(
                "speed [x real time]", lo, hi, 0.05, 1.0,
                marks=((lo, f"{lo:g}"), (0.25, "0.25"), (0.5, "0.5"), (hi, f"{hi:g}")),
                hint="slow motion: the control still runs every 1 ms of simulated time",
            )  # fmt: skip
            on(self.gui_speed, self._on_speed)
            self.gui_pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.gui_resume = gui.add_button("Resume", icon=viser.Icon.PLAYER_PLAY)
            self.gui_step1 = gui.add_button("Step 1 ms", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.gui_step = gui.add_button("Step 10 ms", icon=viser.Icon.PLAYER_SKIP_FORWARD)
            self.gui_reset = gui.add_button("Reset scene", icon=viser.Icon.REFRESH, color="red")
            self.gui_pause.on_click(lambda _: loop.pause())
            self.gui_resume.on_click(lambda _: loop.resume())
            self.gui_step1.on_click(lambda _: loop.step_once(1))
            self.gui_step.on_click(lambda _: loop.step_once(10))
            self.gui_reset.on_click(lambda _: loop.reset())
        with gui.add_folder("Push the torso"):
            self.gui_push_mag = gui.add_slider("force [N]", 0.0, 200.0, 1.0, 40.0)
            self.gui_push_dur = gui.add_slider("duration [s]", 0.01, 1.0, 0.01, 0.1)
            self.gui_push = gui.add_button_group("push", tuple(PUSH_DIRECTIONS))
            self.gui_push.on_click(lambda _: self._on_push_button(self.gui_push.value))
            self.gui_click = gui.add_dropdown(
                "clicking the robot", CLICK_MODES, initial_value=CLICK_MODES[0]
            )
        with gui.add_folder("Torque view") as torque_folder:
            self.gui_torque = gui.add_dropdown(
                "torque on the body", TORQUE_MODES, initial_value="dominant",
                hint="a ring at each joint: its size and arrow show the torque; 'dominant' "
                "colours each joint by the attractor acting most there",
            )  # fmt: skip
            self.gui_contact_forces = gui.add_checkbox("contact forces", True)
            self.gui_legend = gui.add_html("")
        with gui.add_folder("Plots") as plots_folder:
            first = "RKneeSag" if "RKneeSag" in self.joint_names else self.joint_names[0]
            self.gui_joint = gui.add_dropdown(
                "joint", self.joint_names, initial_value=first,
                hint="its torque contributions below; or click the robot with "
                "'clicking the robot: plots its joint'",
            )  # fmt: skip
            self.gui_measures_plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    {"label": "t [s]"},
                    {"label": "E/100", "stroke": "#1f77b4"},
                    {"label": "|Mv|", "stroke": "#2ca02c"},
                    {"label": "|h_lin|", "stroke": "#d4a017"},
                    {"label": "|h_ang|", "stroke": "#ff7f0e"},
                ),
                title="effort and momenta (last 10 s)",
                scales={"x": {"time": False}},  # sim time [s], not a date
                aspect=1.6,
                order=100.0,
            )
            self.gui_projection_of = gui.add_dropdown(
                "projection of", ("none",), initial_value="none", order=101.0,
                hint="an attractor's request f beside the torque P f it becomes",
            )  # fmt: skip
            self.gui_projection = gui.add_html("", order=102.0)
        details = gui.add_folder(DETAILS_FOLDER, expand_by_default=False)
        self.panels = AttractorPanels(
            self.server, self.loop, self.commands, self.sync, board, details
        )
        self.panels.build(snap.attractors)
        with gui.add_folder("Hand targets") as targets:
            gui.add_markdown("Drag a gizmo to switch that hand's EEff on; release it here.")
        self.gizmos = Gizmos(self.server, self.commands, self.panels, self.sync, targets)
        if snap.overlay is not None:
            self.gizmos.build(snap.attractors, snap.overlay.sites)
        self.renderer = Renderer(self.server, self.robot, self.overlays, self.gizmos, self.commands)
        self.renderer.status = self.gui_status
        self.renderer.status_extra = self._recorder_status  # type: ignore[method-assign]
        self.renderer.setup_teaching(
            panels=self.panels,
            joint_names=self.joint_names,
            model=self._robot_model,
            torque_mode=self.gui_torque,
            contact_forces=self.gui_contact_forces,
            legend=self.gui_legend,
            plots_folder=plots_folder,
            joint=self.gui_joint,
            projection_of=self.gui_projection_of,
            projection=self.gui_projection,
            loop=self.loop,
        )
        self.renderer.plot = self.gui_measures_plot
        self.renderer.rebuild_for(snap.attractors)
        del torque_folder
        with gui.add_folder("Overlays"):
            self.renderer.show_overlays = gui.add_checkbox("CoM, support polygon, CoP", True)
            self.renderer.show_contacts = gui.add_checkbox("contact points", True)
            self.gui_shadows = gui.add_checkbox(
                "shadows", True, hint="off: about twice the frame rate in a browser without a GPU"
            )
            self.sync.on_update(self.gui_shadows, self._on_shadows)
        with gui.add_folder("Rerun: the full history", expand_by_default=False):
            if self.rerun_urls is not None:
                gui.add_markdown(
                    f"Every torque of every joint since the start: [open full size]"
                    f"({self.rerun_urls.web})"
                )
                self.gui_rerun = gui.add_html(
                    f'<iframe src="{self.rerun_urls.web}" '
                    'style="width:100%;height:460px;border:0" title="Rerun"></iframe>'
                )
            elif self.cfg.rerun == "external":
                gui.add_markdown(f"Streaming to the Rerun viewer at `{self.cfg.rerun_url}`.")
            else:
                gui.add_markdown("Rerun is off (`--rerun off`).")
        with gui.add_folder("What am I seeing?", expand_by_default=False):
            gui.add_markdown(WHAT_AM_I_SEEING)
        self._last_resets = snap.resets

    # ------------------------------------------------------------------ the render thread
    def _render(self) -> None:
        """The render thread: frames on a fixed schedule of ``render_hz`` (deadlines, so the
        views drawn every other frame really update at half of it)."""
        period = 1.0 / self.cfg.render_hz
        last_plot = 0.0
        next_frame = time.perf_counter()
        while not self._stop.is_set():
            t0 = time.perf_counter()
            next_frame += period
            try:
                self._deliver_notices()
                self._deliver_downloads()
                snap = self.loop.snapshot()
                if snap.resets != self._last_resets:
                    self._after_reset(snap)
                    self._last_resets = snap.resets  # after the GUI shows the new scene
                if snap.serial != self._last_serial:
                    self._last_serial = snap.serial
                    self.renderer.draw(snap)
                    if t0 - last_plot >= PLOT_PERIOD_S:
                        self.renderer.update_plots(snap)
                        last_plot = t0
            except Exception as exc:  # the page must keep updating
                log.exception("render: %s", exc)
            delay = next_frame - time.perf_counter()
            if delay < -period:  # fell behind (a slow frame): start the schedule again
                next_frame = time.perf_counter()
            time.sleep(max(0.0, delay))

    def _after_reset(self, snap: Snapshot) -> None:
        """A reset or a scene switch: rebuild the panels and gizmos when the attractor set
        changed, else show the scene's values again.

        The values are read from the loop after every request queued so far (the render
        thread may wait for that, briefly; UI callbacks never do): the snapshot published at
        the reset would miss a change a user made just after it."""
        try:
            views = self.loop.submit(attractor_views, wait=True, timeout=2.0)
        except Exception:  # the loop did not answer: the snapshot's values
            views = snap.attractors
        assert isinstance(views, tuple)
        if snap.robot != self._robot_path:  # another robot: its view, joints and clicks
            self._switch_robot(snap)
        names = tuple(a.name for a in views)
        if names != self.panels.names:
            self.panels.build(views)
            self.renderer.rebuild_for(views)
            if snap.overlay is not None:
                self.gizmos.build(views, snap.overlay.sites)
        else:
            self.panels.refresh(views)
        self.gizmos.put_all_back()
        self.renderer.clear_plot()
        stem = self.scene_path.stem
        names = tuple(self.commands.scene_names())  # with the scenes loaded from the page
        if tuple(self.gui_scene.options) != names:
            self.sync.write(lambda: setattr(self.gui_scene, "options", names))
        if self.gui_scene.value != stem:
            self.sync.write(lambda: setattr(self.gui_scene, "value", stem))

    def _switch_robot(self, snap: Snapshot) -> None:
        """Draw the robot of a new scene (another MJCF model): the 3D view, its click
        handlers, the joint list, the torque view's joints (render thread)."""
        try:
            robot = self.loop.submit(lambda sim: sim.coman, wait=True, timeout=2.0)
        except Exception as exc:  # the loop did not answer: try again at the next reset
            log.warning("robot switch: %s", exc)
            return
        self.robot.root.remove()
        self.robot = RobotView(self.server, robot.mj)  # (the model is read-only data)
        self.renderer.robot = self.robot
        self._robot_model = robot.mj
        self._robot_path = snap.robot
        self.joint_names = robot.joint_names
        self._connect_clicks()
        self.renderer.set_robot(robot.mj, robot.joint_names)
        self._frame_cameras(snap)

    def _frame_cameras(self, snap: Snapshot) -> None:
        """Point every browser's camera, and the one new browsers start with, at the robot (a
        new robot may be elsewhere, smaller or larger than COMAN)."""
        if self.server is None or not len(snap.xpos):
            return
        look_at, position = camera_for(snap.xpos)
        self.server.initial_camera.look_at = look_at
        self.server.initial_camera.position = position
        for client in self.server.get_clients().values():
            client.camera.look_at = look_at
            client.camera.position = position

    def _connect_clicks(self) -> None:
        for info in self.robot.geom_info:  # click a link to push it (or plot its joint)

            @self.robot.geoms[info.node].on_click
            def _(event: Any, body: str = info.body) -> None:
                self._on_robot_click(body, event.ray_direction)

    def _recorder_status(self) -> list[str]:
        """The Rerun stream's health for the status line; a notice when it goes down."""
        rec = self.recorder
        if rec is None:
            return []
        dropped, stalled = rec.rows_dropped, rec.stalled
        if stalled and not self._rerun_down:
            self.notify(
                "Rerun stream down",
                "the viewer does not take the data; rows are dropped, the simulation runs on",
            )
        self._rerun_down = stalled
        if not (dropped or stalled):
            return []
        state = "down or behind" if stalled else "catching up"
        return [f"⚠ Rerun stream {state}: {dropped} rows dropped (the simulation runs on)"]

    def _deliver_downloads(self) -> None:
        """Send the files the loop wrote for a browser (Save as scene) to that browser."""
        while True:
            try:
                client, name, content = self.commands.downloads.get_nowait()
            except Exception:  # queue.Empty
                return
            try:
                client.send_file_download(name, content, save_immediately=True)
            except Exception as exc:  # a client that just left
                log.warning("download %s: %s", name, exc)

    def _deliver_notices(self) -> None:
        pending = self.notices.take()
        if not pending or self.server is None:
            return
        for client in self.server.get_clients().values():
            for title, body in pending:
                try:
                    client.add_notification(title, body, auto_close_seconds=6.0, color="red")
                except Exception:  # a client that just left
                    pass


def camera_for(xpos: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(look_at, position) of a camera framing the bodies at ``xpos`` (world body 0 left out)
    from the front right, as the default view frames COMAN."""
    pts = xpos[1:]
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    size = max(0.6, float(np.ptp(pts, axis=0).max()))
    position = centre + size * np.array([1.7, -1.3, 0.5])
    return tuple(float(x) for x in centre), tuple(float(x) for x in position)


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
            _say(f"wbmc playground: open {app.url}  (scene {app.scene_path.stem}; Ctrl-C to stop)")
            if app.rerun_urls is not None:
                _say(f"  Rerun viewer: {app.rerun_urls.web}")
        while not stop.wait(0.5):
            pass
    finally:
        if app is not None:
            app.stop()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return 0
