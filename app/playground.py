"""``wbmc playground``: COMAN live under the attractors, in the browser.

Threads: the :class:`~wbmc.loop.SimLoop` thread owns the simulation; viser's callbacks only
``submit`` requests to it; a render thread reads the loop's snapshots (copies) and sends
scene updates grouped in ``server.atomic()``. GUI handles are shared by every connected
browser, so a control changed in one shows in all.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import viser

from app.scene_view import Overlays, RobotView, setup_stage
from wbmc.attractors import (
    AngularMomentum,
    EndEffector,
    JointLimits,
    JointMomentum,
    LinearMomentum,
    MinEffort,
)
from wbmc.attractors.base import Attractor
from wbmc.attractors.min_effort import MIN_EFF_READINGS
from wbmc.loop import SimLoop, Snapshot
from wbmc.measures import measures
from wbmc.scenario import simulation_from_scene
from wbmc.scene import SceneError, list_scenes, load_scene, resolve_scene
from wbmc.sim import Simulation, StepResult

log = logging.getLogger(__name__)

RerunMode = Literal["embedded", "external", "off"]
PUSH_DIRECTIONS = {  # label -> angle from +x (front) toward +y (left) [deg]
    "front": 0,
    "front-left": 45,
    "left": 90,
    "back-left": 135,
    "back": 180,
    "back-right": 225,
    "right": 270,
    "front-right": 315,
}
PUSH_BODY = "DWYTorso"
LABELS = {
    "min_eff": "MinEff: minimum effort (Eqs. 4-6)",
    "mom_j": "MomJ: joint momentum (Eq. 8)",
    "lin_mom_com": "LMomCOM: linear CoM momentum (Eq. 11)",
    "ang_mom_com": "AMomCOM: angular CoM momentum (Eq. 12)",
    "jlim": "JLim: joint-limit repulsion (Eqs. 13-15)",
    "foot_land": "FootLanding: a lifted sole back to its place",
    "ee_l_wrist": "EEff: left hand (Eq. 16)",
    "ee_r_wrist": "EEff: right hand (Eq. 16)",
}
WEIGHT_LOG10_RANGE = (-3.0, 1.0)  # weights 0.001 .. 10 on a log scale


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


def weight_to_log10(weight: float) -> float:
    lo, hi = WEIGHT_LOG10_RANGE
    return float(np.clip(math.log10(weight), lo, hi)) if weight > 0 else lo


def in_range(value: Any, lo: float, hi: float) -> str | None:
    """None if ``lo <= value <= hi`` (finite), else what is wrong."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "must be a number"
    return None if math.isfinite(v) and lo <= v <= hi else f"must be in [{lo}, {hi}]"


def finite_or_text(value: Any) -> bool:
    """Strings (dropdowns) pass; numbers and vectors must be finite."""
    return isinstance(value, str) or finite(value)


def finite(value: Any) -> bool:
    try:
        return bool(np.all(np.isfinite(np.asarray(value, dtype=float))))
    except (TypeError, ValueError):
        return False


class Playground:
    """The web app: a viser server, the simulation loop, Rerun, and the GUI between them."""

    def __init__(self, config: PlaygroundConfig | None = None) -> None:
        self.cfg = config or PlaygroundConfig()
        self.scene_path = resolve_scene(self.cfg.scene)
        scene = load_scene(self.scene_path)
        self.sim = simulation_from_scene(scene)
        self.recorder = None
        self.rerun_urls = None
        self.notices: deque[str] = deque(maxlen=20)
        self._tls = threading.local()  # .syncing: this thread is writing GUI values itself
        self._last_status = 0.0
        self._stop = threading.Event()
        self._render_thread: threading.Thread | None = None
        self._last_serial = -1
        self._last_resets = -1
        self._plot = {k: deque(maxlen=400) for k in ("t", "effort", "mom_j", "lin", "ang")}
        self.server: viser.ViserServer | None = None
        self.loop = SimLoop(
            self.sim, pacing=self.cfg.pacing, on_step=self._on_step, on_reset=self._on_reset
        )

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self._start_rerun()
        self.server = viser.ViserServer(host=self.cfg.host, port=self.cfg.port, verbose=False)
        self.server.gui.configure_theme(control_width="large", dark_mode=False)
        setup_stage(self.server)
        self.robot = RobotView(self.server, self.sim.model)
        self.overlays = Overlays(self.server)
        self._build_gui()
        for info in self.robot.geom_info:  # click a link to push it

            @self.robot.geoms[info.node].on_click
            def _(event: Any, body: str = info.body) -> None:
                self._on_robot_click(body, event.ray_direction)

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

    # ------------------------------------------------------------------ rerun
    def _start_rerun(self) -> None:
        if self.cfg.rerun == "off" and self.cfg.save_rrd is None:
            return
        from app.recording import Recorder

        names = [a.name for a in self.sim.attractors]
        self.recorder = Recorder(self.sim.coman.joint_names, names, rate_hz=self.cfg.log_rate_hz)
        if self.cfg.save_rrd is not None:
            self.recorder.save(self.cfg.save_rrd)
        if self.cfg.rerun == "embedded":
            self.rerun_urls = self.recorder.serve(
                host=self.cfg.host,
                grpc_port=self.cfg.rerun_grpc_port,
                web_port=self.cfg.rerun_web_port,
                server_memory_limit=self.cfg.rerun_memory_limit,
            )
        elif self.cfg.rerun == "external":
            self.recorder.connect_grpc(self.cfg.rerun_url)

    def _on_step(self, sim: Simulation, res: StepResult) -> None:
        """In the loop thread: stream the tick to Rerun (decimated by the recorder)."""
        rec = self.recorder
        if rec is not None and rec.wants(res.state.time):
            rec.log_tick(
                res.state.time, res.out, res.state.q_joints, measures(res.state), res.pushes
            )

    def _on_reset(self, sim: Simulation) -> None:
        self.sim = sim

    # ------------------------------------------------------------------ requests
    def notify(self, title: str, body: str, color: str = "red") -> None:
        """Tell every connected browser (and the status line) what happened."""
        self.notices.append(f"{title}: {body}")
        log.info("%s: %s", title, body)
        if self.server is None:
            return
        for client in self.server.get_clients().values():
            try:
                client.add_notification(title, body, auto_close_seconds=6.0, color=color)
            except Exception:  # a client that just left
                pass

    def submit(self, fn: Callable[[Simulation], object], what: str) -> None:
        """Queue a change for the loop; report a failure to the user without stopping."""

        def guarded(sim: Simulation) -> object:
            try:
                return fn(sim)
            except Exception as exc:
                self.notify(f"{what} refused", str(exc))
                raise

        self.loop.submit(guarded)

    def set_attractor(self, name: str, field: str, value: Any, *, check=None) -> bool:
        """Validate, then queue ``attractor.field = value`` for the next control tick."""
        if check is not None:
            problem = check(value)
            if problem:
                self.notify("Value refused", f"{name}.{field}: {problem}, got {value!r}")
                return False

        def apply(sim: Simulation) -> None:
            setattr(sim.attractor(name), field, value)

        self.submit(apply, f"{name}.{field}")
        return True

    def push(self, direction_deg: float, magnitude_n: float, duration_s: float) -> bool:
        """Push the torso horizontally, ``direction_deg`` from the front (+x) toward the left."""
        if not finite(direction_deg):
            self.notify("Push refused", "the direction must be finite")
            return False
        a = math.radians(direction_deg)
        return self.push_body(
            PUSH_BODY, np.array([math.cos(a), math.sin(a), 0.0]), magnitude_n, duration_s
        )

    def push_body(
        self, body: str, direction: np.ndarray, magnitude_n: float, duration_s: float
    ) -> bool:
        """Push ``body`` (at its CoM) along ``direction`` (world) with ``magnitude_n`` [N]."""
        d = np.asarray(direction, dtype=float).reshape(3)
        if not (finite(d) and finite(magnitude_n) and finite(duration_s)):
            self.notify("Push refused", "direction, magnitude and duration must be finite")
            return False
        if not (0 < duration_s <= 5.0 and 0 <= magnitude_n <= 500.0):
            self.notify("Push refused", "duration in (0, 5] s and magnitude in [0, 500] N")
            return False
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            self.notify("Push refused", "the direction must not be zero")
            return False
        force = magnitude_n * d / norm
        self.submit(lambda sim: sim.add_push(body, force, duration_s), f"push {body}")
        return True

    def _on_robot_click(self, body: str, ray_direction: tuple[float, float, float]) -> None:
        """A click on the robot pushes the clicked body away from the viewer, horizontally."""
        if not self.gui_click_push.value:
            return
        d = np.array(ray_direction, dtype=float)
        d[2] = 0.0
        self.push_body(body, d, self.gui_push_mag.value, self.gui_push_dur.value)

    def set_target(self, site: str, position: np.ndarray) -> bool:
        """Move a hand target and switch that hand's EEff attractor on."""
        pos = np.asarray(position, dtype=float)
        problem = None
        if pos.shape != (3,) or not finite(pos):
            problem = "target must be 3 finite numbers"
        elif np.linalg.norm(pos - np.array([0.0, 0.0, 0.5])) > 3.0:
            problem = "target must lie within 3 m of the robot"
        if problem is not None:
            self.notify("Target refused", f"{site}: {problem}")
            if hasattr(self, "_snap_gizmo"):
                self._snap_gizmo[site] = True  # the gizmo goes back to the target in use
            return False

        def apply(sim: Simulation) -> None:
            ee = sim.attractor(f"ee_{site}")
            ee.target = pos.copy()
            ee.enabled = True

        self.submit(apply, f"{site} target")
        self._sync(lambda: setattr(self.gui_enabled[f"ee_{site}"], "value", True))
        return True

    def release_target(self, site: str) -> None:
        self.submit(lambda sim: setattr(sim.attractor(f"ee_{site}"), "enabled", False), "release")
        self._sync(lambda: setattr(self.gui_enabled[f"ee_{site}"], "value", False))
        self._snap_gizmo[site] = True

    def load_scene(self, name: str) -> bool:
        try:
            path = resolve_scene(name)
            sim = simulation_from_scene(load_scene(path))
        except (SceneError, FileNotFoundError, ValueError) as exc:
            self.notify("Scene refused", str(exc))
            if self.server is not None:  # show the scene still running again
                self._sync(lambda: setattr(self.gui_scene, "value", self.scene_path.stem))
            return False
        self.scene_path = path
        self.loop.replace_simulation(sim)
        return True

    # ------------------------------------------------------------------ GUI
    @property
    def _syncing(self) -> bool:
        """Whether the current thread is the app writing GUI values (callbacks then skip).

        Per thread: a browser's change arriving on viser's thread while the render thread
        writes must still reach the simulation."""
        return bool(getattr(self._tls, "syncing", False))

    def _sync(self, fn: Callable[[], None]) -> None:
        self._tls.syncing = True
        try:
            fn()
        finally:
            self._tls.syncing = False

    def _on(self, handle: Any, fn: Callable[[Any], None]) -> None:
        """Register ``fn(value)`` on a GUI handle, skipped while the app itself writes."""

        @handle.on_update
        def _(_event: Any) -> None:
            if not self._syncing:
                fn(handle.value)

    def _build_gui(self) -> None:
        assert self.server is not None
        gui = self.server.gui
        self.gui_status = gui.add_markdown("starting ...")
        with gui.add_folder("Simulation"):
            names = [p.stem for p in list_scenes()]
            self.gui_scene = gui.add_dropdown("scene", names, initial_value=self.scene_path.stem)
            self._on(self.gui_scene, self.load_scene)
            self.gui_pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.gui_resume = gui.add_button("Resume", icon=viser.Icon.PLAYER_PLAY)
            self.gui_step = gui.add_button("Step 10 ms", icon=viser.Icon.PLAYER_SKIP_FORWARD)
            self.gui_reset = gui.add_button("Reset scene", icon=viser.Icon.REFRESH, color="red")
            self.gui_pause.on_click(lambda _: self.loop.pause())
            self.gui_resume.on_click(lambda _: self.loop.resume())
            self.gui_step.on_click(lambda _: self.loop.step_once(10))
            self.gui_reset.on_click(lambda _: self.loop.reset())
        with gui.add_folder("Push the torso"):
            self.gui_push_mag = gui.add_slider("force [N]", 0.0, 200.0, 1.0, 40.0)
            self.gui_push_dur = gui.add_slider("duration [s]", 0.01, 1.0, 0.01, 0.1)
            self.gui_push = gui.add_button_group("push", tuple(PUSH_DIRECTIONS))

            @self.gui_push.on_click
            def _(_event: Any) -> None:
                label = self.gui_push.value
                self.push(PUSH_DIRECTIONS[label], self.gui_push_mag.value, self.gui_push_dur.value)

            self.gui_click_push = gui.add_checkbox(
                "click the robot to push it", True, hint="pushes the clicked link, away from you"
            )

        self.gui_weight: dict[str, Any] = {}
        self.gui_enabled: dict[str, Any] = {}
        self.gui_params: dict[tuple[str, str], Any] = {}
        with gui.add_folder("Attractors (Eq. 1: tau = tau_GC + sum w_k tau_k)"):
            for a in self.sim.attractors:
                with gui.add_folder(LABELS.get(a.name, a.name), expand_by_default=False):
                    self._attractor_controls(a)
        with gui.add_folder("Hand targets"):
            gui.add_markdown("Drag a gizmo to switch that hand's EEff on; release it here.")
            self._gizmos: dict[str, Any] = {}
            self._snap_gizmo: dict[str, bool] = {}
            self._dragged_at: dict[str, float] = {}
            for site in ("l_wrist", "r_wrist"):
                self._add_gizmo(site)
                button = gui.add_button(f"Release {'left' if site[0] == 'l' else 'right'} hand")
                button.on_click(lambda _, s=site: self.release_target(s))
        with gui.add_folder("Live plots"):
            self.gui_plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    {"label": "t [s]"},
                    {"label": "E/100", "stroke": "#1f77b4"},
                    {"label": "|Mv|", "stroke": "#2ca02c"},
                    {"label": "|h_lin|", "stroke": "#d4a017"},
                    {"label": "|h_ang|", "stroke": "#ff7f0e"},
                ),
                title="effort and momenta (last 10 s)",
                aspect=1.6,
            )
            if self.rerun_urls is not None:
                gui.add_markdown(
                    f"Per-attractor torques in Rerun: [open full size]({self.rerun_urls.web})"
                )
                self.gui_rerun = gui.add_html(
                    f'<iframe src="{self.rerun_urls.web}" '
                    'style="width:100%;height:460px;border:0" title="Rerun"></iframe>'
                )
            elif self.cfg.rerun == "external":
                gui.add_markdown(f"Streaming to the Rerun viewer at `{self.cfg.rerun_url}`.")
        with gui.add_folder("Overlays"):
            self.gui_show_overlays = gui.add_checkbox("CoM, support polygon, CoP", True)
            self.gui_show_contacts = gui.add_checkbox("contact points", True)

    def _bind(
        self,
        handle: Any,
        name: str,
        field: str,
        convert: Callable[[Any], Any],
        check: Callable[[Any], str | None],
        to_gui: Callable[[Any], Any],
    ) -> None:
        """Wire a GUI handle to ``attractor.field``: the GUI value is checked (``check`` on the
        raw value), converted and queued; a refused value gets a notice and the handle shows
        the value the simulation still uses again."""

        def changed(value: Any) -> None:
            problem = check(value) if finite_or_text(value) else "must be finite"
            if problem is None:
                self.set_attractor(name, field, convert(value))
                return
            self.notify("Value refused", f"{name}.{field}: {problem}, got {value!r}")
            self._revert(handle, name, field, to_gui)

        self._on(handle, changed)

    def _revert(self, handle: Any, name: str, field: str, to_gui: Callable[[Any], Any]) -> None:
        try:
            current = self.loop.submit(lambda sim: getattr(sim.attractor(name), field), wait=True)
        except Exception:  # the loop did not answer: leave the GUI as it is
            return
        self._sync(lambda: setattr(handle, "value", to_gui(current)))

    def _attractor_controls(self, a: Attractor) -> None:
        gui = self.server.gui  # type: ignore[union-attr]
        name = a.name
        enabled = gui.add_checkbox("enabled", bool(a.enabled))
        self._on(enabled, lambda v, n=name: self.set_attractor(n, "enabled", bool(v)))
        self.gui_enabled[name] = enabled
        lo, hi = WEIGHT_LOG10_RANGE
        weight = gui.add_slider(
            "weight (log10)",
            lo,
            hi,
            0.05,
            weight_to_log10(a.weight),
            marks=((-3, "0.001"), (-2, "0.01"), (-1, "0.1"), (0, "1"), (1, "10")),
        )
        self._bind(
            weight,
            name,
            "weight",
            convert=lambda v: 10.0 ** float(v),
            check=lambda v: in_range(v, lo, hi),
            to_gui=weight_to_log10,
        )
        self.gui_weight[name] = weight

        def number(field: str, label: str, lo: float, hi: float, step: float) -> None:
            handle = gui.add_slider(label, lo, hi, step, float(np.clip(getattr(a, field), lo, hi)))
            self.gui_params[(name, field)] = handle
            self._bind(handle, name, field, float, lambda v: in_range(v, lo, hi), float)

        def choice(field: str, label: str, options: tuple[str, ...]) -> None:
            handle = gui.add_dropdown(label, options, initial_value=getattr(a, field))
            self.gui_params[(name, field)] = handle

            def check(v: Any) -> str | None:
                return None if v in options else f"must be one of {options}"

            self._bind(handle, name, field, str, check, str)

        def vector(field: str, label: str, bound: float, unit: str) -> None:
            handle = gui.add_vector3(label, tuple(getattr(a, field)), step=0.01)
            self.gui_params[(name, field)] = handle

            def check(v: Any) -> str | None:
                arr = np.asarray(v, dtype=float)
                ok = arr.shape == (3,) and finite(arr) and np.all(np.abs(arr) <= bound)
                return None if ok else f"each component must be finite, within +-{bound} {unit}"

            self._bind(
                handle,
                name,
                field,
                lambda v: np.asarray(v, dtype=float),
                check,
                lambda v: tuple(float(x) for x in v),
            )

        if isinstance(a, MinEffort):
            choice("reading", "Eq. 6 reading", MIN_EFF_READINGS)
            number("gain", "gain k_ME", 0.0, 1.0, 0.005)
            number("tau_max", "torque bound [N m]", 0.0, 30.0, 0.5)
        elif isinstance(a, JointMomentum):
            number("gain", "gain k_MJ [1/s]", 0.0, 50.0, 0.5)
        elif isinstance(a, LinearMomentum):
            number("gain", "gain k_LMC", 0.0, 10.0, 0.1)
            choice("form", "form", ("smooth_norm", "squared"))
            vector("v_ref", "v_ref [m/s]", 1.0, "m/s")
        elif isinstance(a, AngularMomentum):
            number("gain", "gain k_AMC", 0.0, 10.0, 0.1)
            choice("form", "form", ("smooth_norm", "squared"))
            vector("l_ref", "l_ref [kg m^2/s]", 5.0, "kg m^2/s")
        elif isinstance(a, JointLimits):
            number("margin", "margin Delta", 0.0, 0.5, 0.005)
            number("k_spring", "k_JL,S [N m]", 0.0, 6000.0, 50.0)
            number("k_damper", "k_JL,D [N m s/rad]", 0.0, 20.0, 0.5)
        elif isinstance(a, EndEffector):
            number("k_spring", "k_EE,S [N/m]", 0.0, 1000.0, 10.0)
            number("k_damper", "k_EE,D [N s/m]", 0.0, 100.0, 1.0)
            number("max_force", "force bound [N]", 0.0, 100.0, 1.0)

    def _add_gizmo(self, site: str) -> None:
        assert self.server is not None
        ee = self.sim.attractor(f"ee_{site}")
        start = np.asarray(ee.target, dtype=float)
        if not ee.enabled:
            start = self.sim.data.site(site).xpos.copy()
        gizmo = self.server.scene.add_transform_controls(
            f"/targets/{site}",
            scale=0.12,
            disable_rotations=True,
            position=tuple(start),
            depth_test=False,
        )
        self.server.scene.add_icosphere(
            f"/targets/{site}/ball", radius=0.02, color=(230, 60, 60), opacity=0.8
        )

        @gizmo.on_update
        def _(_event: Any) -> None:
            if not self._syncing:
                self._dragged_at[site] = time.monotonic()
                self.set_target(site, np.array(gizmo.position))

        self._gizmos[site] = gizmo
        self._snap_gizmo[site] = not ee.enabled
        self._dragged_at[site] = -np.inf

    def _refresh_gui_from_sim(self) -> None:
        """After a reset or scene switch: show the (new) scene's attractor settings."""
        attractors = self.loop.submit(lambda sim: [(a.name, a) for a in sim.attractors], wait=True)
        assert isinstance(attractors, list)
        lo, hi = WEIGHT_LOG10_RANGE

        def write() -> None:
            for name, a in attractors:
                if name in self.gui_enabled:
                    self.gui_enabled[name].value = bool(a.enabled)
                    w = math.log10(a.weight) if a.weight > 0 else lo
                    self.gui_weight[name].value = float(np.clip(w, lo, hi))
                for (n, field), handle in self.gui_params.items():
                    if n == name:
                        value = getattr(a, field)
                        handle.value = tuple(value) if isinstance(value, np.ndarray) else value
            for site in self._gizmos:
                self._snap_gizmo[site] = True

        self._sync(write)

    # ------------------------------------------------------------------ rendering
    def _render(self) -> None:
        period = 1.0 / self.cfg.render_hz
        last_plot = 0.0
        while not self._stop.is_set():
            t0 = time.perf_counter()
            try:
                snap = self.loop.snapshot()
                if snap.resets != self._last_resets:
                    if snap.resets > 0:
                        self._refresh_gui_from_sim()
                        for k in self._plot:
                            self._plot[k].clear()
                    self._last_resets = snap.resets  # after the GUI shows the new scene
                if snap.serial != self._last_serial:
                    self._last_serial = snap.serial
                    self._draw(snap)
                    if t0 - last_plot > 0.2:
                        self._update_plot()
                        last_plot = t0
            except Exception as exc:  # the page must keep updating
                log.exception("render: %s", exc)
            time.sleep(max(0.0, period - (time.perf_counter() - t0)))

    def _draw(self, snap: Snapshot) -> None:
        assert self.server is not None
        with self.server.atomic():
            if snap.xpos.shape[0]:
                self.robot.update(snap.xpos, snap.xquat)
            ov = snap.overlay
            show = self.gui_show_overlays.value and ov is not None
            if show and ov is not None:
                com = ov.com_world
                self.overlays.set_point("com", (com[0], com[1], 0.002), (20, 160, 60), radius=0.015)
                self.overlays.set_line_loop(
                    "support",
                    ov.support_polygon if len(ov.support_polygon) >= 3 else None,
                    (30, 90, 200),
                )
                self.overlays.set_point(
                    "cop",
                    None if ov.cop is None else (ov.cop[0], ov.cop[1], 0.003),
                    (220, 40, 40),
                    radius=0.012,
                )
            else:
                for n in ("com", "support", "cop"):
                    self.overlays.hide(n)
            if ov is not None and self.gui_show_contacts.value and len(ov.contact_points):
                self.overlays.set_points("contacts", ov.contact_points, (250, 200, 0))
            else:
                self.overlays.hide("contacts")
            pushes = snap.last.pushes if snap.last is not None else []
            if pushes:  # the arrow points at the torso and ends outside it
                point, force = pushes[0]
                mag = float(np.linalg.norm(force))
                u = force / mag if mag > 0 else np.zeros(3)
                length = max(0.2, 0.008 * mag)  # [m], 8 mm per N
                tip = point - 0.25 * u  # clear of the trunk and the arms
                tail = tip - length * u
                red = (230, 50, 50)
                self.overlays.set_line_loop("push", np.array([tail, tip]), red, thickness=0.012)
                self.overlays.set_point("push_head", tip, red, radius=0.022)
            else:
                self.overlays.hide("push")
                self.overlays.hide("push_head")
            if ov is not None:
                for site, gizmo in self._gizmos.items():
                    enabled, target = ov.targets.get(site, (False, ov.hands[site]))
                    dragging = time.monotonic() - self._dragged_at[site] < 1.0
                    if self._snap_gizmo.get(site):  # released or reset: to the target or hand
                        self._snap_gizmo[site] = False
                        place = target if enabled else ov.hands[site]
                        self._sync(lambda g=gizmo, p=place: setattr(g, "position", tuple(p)))
                    elif enabled and not dragging:  # a scene event or another tab moved it
                        off = np.linalg.norm(np.array(gizmo.position) - target)
                        if not off <= 1e-3:  # also when the gizmo holds a non-finite value
                            self._sync(lambda g=gizmo, p=target: setattr(g, "position", tuple(p)))
                for site in self._gizmos:
                    ee_on = self.gui_enabled[f"ee_{site}"].value
                    hand = ov.hands[site]
                    target = np.array(self._gizmos[site].position)
                    line = np.array([hand, target]) if ee_on else None
                    self.overlays.set_line_loop(f"err_{site}", line, (230, 60, 60))
            now = time.monotonic()
            if now - self._last_status > 0.25 or not snap.status.ok or snap.paused:
                self._last_status = now
                self.gui_status.content = self._status_text(snap)
        if snap.last is not None and snap.overlay is not None:
            m = measures(snap.last.state)
            self._plot["t"].append(snap.sim_time)
            self._plot["effort"].append(m.effort / 100.0)
            self._plot["mom_j"].append(m.momentum_joint)
            self._plot["lin"].append(m.momentum_linear)
            self._plot["ang"].append(m.momentum_angular)

    def _update_plot(self) -> None:
        if len(self._plot["t"]) < 2:
            return
        t = np.array(self._plot["t"])
        keep = t >= t[-1] - 10.0
        self.gui_plot.data = tuple(
            np.array(self._plot[k])[keep] for k in ("t", "effort", "mom_j", "lin", "ang")
        )

    def _status_text(self, snap: Snapshot) -> str:
        contacts = " ".join("L" if c == "l_sole" else "R" for c in snap.contacts) or "none"
        state = "paused" if snap.paused else "running"
        wbmc = "WBMC on" if snap.wbmc_on else "held (WBMC not started)"
        parts = [
            f"**{self.scene_path.stem}** {state}, {wbmc}  \n"
            f"t = {snap.sim_time:6.2f} s, real-time factor {snap.realtime_factor:4.2f}, "
            f"tick {snap.tick_us:5.0f} us, step {snap.step_us:5.0f} us, contacts: {contacts}"
        ]
        if snap.last is not None and snap.last.out.n_saturated:
            parts.append(f"  \n{snap.last.out.n_saturated} joints at their torque limit")
        if not snap.status.ok:
            parts.append(f"  \n**⚠ {snap.status.message}: press Reset scene.**")
        if snap.error:
            parts.append(f"  \n⚠ {snap.error}")
        return "".join(parts)


def main_playground(cfg: PlaygroundConfig) -> int:
    app = Playground(cfg)
    app.start()
    print(f"wbmc playground: open {app.url}  (scene {app.scene_path.stem}; Ctrl-C to stop)")
    if app.rerun_urls is not None:
        print(f"  Rerun viewer: {app.rerun_urls.web}")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
    return 0
