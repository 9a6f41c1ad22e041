"""Rendering from snapshots: the robot, overlays, target gizmos, status line and live plot.

Everything here runs in the render thread and reads only :class:`~wbmc.loop.Snapshot` copies;
scene updates of one frame are grouped in ``server.atomic()``. The gizmos' drag callbacks run
on viser's threads: they queue commands and share two small tables with the render thread
(which gizmo to put back, when it was last dragged) under :class:`Gizmos`' lock.
"""

from __future__ import annotations

import html
import re
import threading
import time
from collections import Counter, deque
from typing import Any

import numpy as np
import viser

from app.playground.board import row_name
from app.playground.commands import Commands
from app.playground.panels import AttractorPanels, GuiSync, site_name
from app.playground.plots import TorqueHistory, group_color, group_label, projection_svg
from app.playground.torque_view import (
    TorqueView,
    arrow_segments,
    dominant,
    hex_to_rgb,
    sole_forces,
    torque_arcs,
)
from app.scene_view import Overlays, RobotView
from wbmc.loop import AttractorView, SimLoop, Snapshot

DRAG_HOLD_S = 1.0  # a gizmo dragged this recently is the user's, not the scene's
CLICK_MODES = ("pushes the link", "plots its joint", "nothing")
TORQUE_MODES = ("off", "total", "GC", "dominant")  # and each attractor, per scene
RING_FULL_TURN_NM = 20.0  # [N m] a torque ring's full turn
RING_RADIUS_M = 0.085  # [m] (outside the limbs, ~0.04 m thick)
RING_OFFSET_M = 0.06  # [m] along the joint axis, out of the limb (the ring stays in a plane of
# the joint's rotation)
RING_PERIOD_S = 0.045  # [s] the rings and contact arrows: every other 40 Hz frame (20 Hz)
CONTACT_M_PER_N = 0.0015  # [m/N] contact-force arrow length
CONTACT_OFFSET_M = 0.1  # [m] each sole's arrow stands this far outside its foot (else hidden
# in the leg), joined to its centre of pressure by a line on the floor


_MARKDOWN = re.compile(r"([\\`*_{}\[\]()#+\-.!|<>~$])")


def plain(text: str) -> str:
    """``text`` escaped for the markdown status line: shown as it is, never as markup."""
    return _MARKDOWN.sub(r"\\\1", str(text))


class Gizmos:
    """One drag gizmo per end effector with a position target (its target, or at its site
    while off), and its "Release" button in ``folder``; rebuilt with the panels on a scene
    switch."""

    def __init__(
        self,
        server: viser.ViserServer,
        commands: Commands,
        panels: AttractorPanels,
        sync: GuiSync,
        folder: Any,
    ) -> None:
        self.server = server
        self.folder = folder
        self._buttons: list[Any] = []
        self.commands = commands
        self.panels = panels
        self.sync = sync
        self.handles: dict[str, Any] = {}  # attractor name -> transform controls
        self.sites: dict[str, str] = {}  # attractor name -> site
        self._lock = threading.Lock()
        self._snap: dict[str, bool] = {}
        self._dragged_at: dict[str, float] = {}

    def build(self, views: tuple[AttractorView, ...], sites: dict[str, np.ndarray]) -> None:
        for name in list(self.handles):
            self.handles.pop(name).remove()
            self.server.scene.remove_by_name(f"/targets/{self.sites[name]}/ball")
        for button in self._buttons:
            button.remove()
        self._buttons.clear()
        self.sites.clear()
        for view in views:
            site = view.values.get("site")
            if not site or "target" not in view.values or site not in sites:
                continue
            self._add(view, site, sites[site])
            with self.folder:
                button = self.server.gui.add_button(f"Release {site_name(site)}")
            button.on_click(lambda _, n=view.name: self.release(n))
            self._buttons.append(button)

    def _add(self, view: AttractorView, site: str, site_pos: np.ndarray) -> None:
        enabled = bool(view.values["enabled"])
        start = np.asarray(view.values["target"], dtype=float) if enabled else site_pos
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
        name = view.name

        @gizmo.on_update
        def _(_event: Any) -> None:
            if not self.sync.active:
                with self._lock:
                    self._dragged_at[name] = time.monotonic()
                self.set_target(name, np.array(gizmo.position))

        with self._lock:
            self._snap[name] = not enabled
            self._dragged_at[name] = -np.inf
        self.handles[name] = gizmo
        self.sites[name] = site

    def set_target(self, name: str, position: np.ndarray) -> bool:
        """Move an end effector's target (switching it on); a refused target puts the gizmo
        back where the target in use is."""
        if not self.commands.set_target(name, position):
            self.put_back(name)
            return False
        self.panels.show_enabled(name, True)
        return True

    def release(self, name: str) -> None:
        self.commands.release_target(name)
        self.panels.show_enabled(name, False)
        self.put_back(name)

    def put_back(self, name: str) -> None:
        with self._lock:
            self._snap[name] = True

    def put_all_back(self) -> None:
        with self._lock:
            for name in self._snap:
                self._snap[name] = True

    def draw(self, snap: Snapshot, overlays: Overlays) -> None:
        ov = snap.overlay
        if ov is None:
            return
        now = time.monotonic()
        for name, gizmo in self.handles.items():
            view = snap.attractor(name)
            site_pos = ov.sites[self.sites[name]]
            if view is None:
                continue
            enabled = bool(view.values["enabled"])
            target = np.asarray(view.values["target"], dtype=float)
            with self._lock:
                snap_back = self._snap.get(name, False)
                self._snap[name] = False
                dragging = now - self._dragged_at.get(name, -np.inf) < DRAG_HOLD_S
            if snap_back:  # released, refused or reset: to the target or the hand
                place = target if enabled else site_pos
                self.sync.write(lambda g=gizmo, p=place: setattr(g, "position", tuple(p)))
            elif enabled and not dragging:  # a scene event or another tab moved it
                off = np.linalg.norm(np.array(gizmo.position) - target)
                if not off <= 1e-3:  # also when the gizmo holds a non-finite value
                    self.sync.write(lambda g=gizmo, p=target: setattr(g, "position", tuple(p)))
            line = np.array([site_pos, np.array(gizmo.position)]) if enabled else None
            overlays.set_line_loop(f"err_{self.sites[name]}", line, (230, 60, 60))


class Renderer:
    """Draws a snapshot: robot, overlays, gizmos, status line and the live plot."""

    PLOT_KEYS = ("t", "effort", "momentum_joint", "momentum_linear", "momentum_angular")

    def __init__(
        self,
        server: viser.ViserServer,
        robot: RobotView,
        overlays: Overlays,
        gizmos: Gizmos,
        commands: Commands,
    ) -> None:
        self.server = server
        self.robot = robot
        self.overlays = overlays
        self.gizmos = gizmos
        self.commands = commands
        self.plot_rows: dict[str, deque[float]] = {k: deque(maxlen=400) for k in self.PLOT_KEYS}
        self._last_status = 0.0
        self.status: Any = None
        self.plot: Any = None
        self.show_overlays: Any = None
        self.show_contacts: Any = None
        self.history = TorqueHistory()
        self.fig4_plot: Any = None  # the 1-link robot's Fig. 4, live
        self._fig4: dict[str, np.ndarray] = {}
        self.updates: Counter[str] = Counter()  # what was sent to the page, for benchmarks
        self._teaching = False
        self._last_rings = 0.0
        self._selected_body: str | None = None
        self._views: tuple[AttractorView, ...] = ()
        self._mode_keys: dict[str, str] = {}

    # ---------------------------------------------------------------- the teaching views
    def setup_teaching(
        self,
        *,
        panels: AttractorPanels,
        joint_names: tuple[str, ...],
        model: Any,
        torque_mode: Any,
        contact_forces: Any,
        legend: Any,
        plots_folder: Any,
        joint: Any,
        projection_of: Any,
        projection: Any,
        loop: SimLoop,
    ) -> None:
        """The torque rings, contact arrows, share bars, joint plot and projection bars."""
        self.panels = panels
        self.joint_names = joint_names
        self.torque_mode, self.contact_forces, self.legend = torque_mode, contact_forces, legend
        self.plots_folder, self.joint, self.loop = plots_folder, joint, loop
        self.projection_of, self.projection = projection_of, projection
        self.torque_view = TorqueView(self.server, thickness=0.011, arrow_thickness=0.012)
        self.set_robot(model, joint_names)
        self.joint_plot: Any = None
        self._teaching = True

        @projection_of.on_update
        def _(_event: Any) -> None:
            name = projection_of.value
            keys = {v.name for v in self._views}
            self.loop.show_projection(name if name in keys else None)

        @torque_mode.on_update
        def _(_event: Any) -> None:
            self._last_rings = 0.0  # redraw now, with the new legend

    def set_robot(self, model: Any, joint_names: tuple[str, ...]) -> None:
        """The robot's joints: the torque rings' MuJoCo ids, the body -> joint map of clicks,
        the joint list (a scene switch to another robot calls it again)."""
        self.joint_names = joint_names
        self.joint_ids = np.array([model.joint(n).id for n in joint_names])
        index = {n: i for i, n in enumerate(joint_names)}
        self.body_joint: dict[str, str] = {}  # body -> the joint that turns it
        for b in range(model.nbody):
            j = int(model.body_jntadr[b])
            if j >= 0 and model.jnt_type[j] == 3 and model.joint(j).name in index:  # hinge
                self.body_joint[model.body(b).name] = model.joint(j).name
        if tuple(self.joint.options) != joint_names:
            self.joint.options = joint_names
            if self.joint.value not in joint_names:
                self.joint.value = "RKneeSag" if "RKneeSag" in joint_names else joint_names[0]
        self.history.clear()
        if self.fig4_plot is not None:
            self.fig4_plot.remove()
            self.fig4_plot = None
        if model.names.startswith(b"one_link"):  # Fig. 4 live: the curves, the angle now
            from app.fig4 import fig4_data

            data = fig4_data(361)
            self._fig4 = {k: np.array(v) for k, v in data.items()}
            with self.plots_folder:
                self.fig4_plot = self.server.gui.add_uplot(
                    data=(self._fig4["theta_rad"], self._fig4["tau_gradient"],
                          self._fig4["tau_effort_direction"],
                          np.full_like(self._fig4["theta_rad"], np.nan)),
                    series=(
                        {"label": "q [rad]"},
                        {"label": "gradient", "stroke": "#1f77b4"},
                        {"label": "effort_direction", "stroke": "#d62728"},
                        {"label": "now", "stroke": "#000000", "width": 0,
                         "points": {"show": True, "size": 9, "fill": "#000000"}},
                    ),
                    title="Fig. 4: MinEff's torque (normalised) against the link angle",
                    scales={"x": {"time": False}},
                    aspect=1.4,
                    order=60.0,
                )  # fmt: skip

    def rebuild_for(self, views: tuple[AttractorView, ...]) -> None:
        """A scene with another attractor set: the selectors' choices and the joint plot."""
        self._views = views
        names = [v.name for v in views]
        self.history.set_groups(names)
        labels = {row_name(v): v.name for v in views}
        self._mode_keys = {"total": "total", "GC": "gc", "dominant": "dominant", **labels}
        modes = ("off", "total", "GC", *labels, "dominant")
        mode = self.torque_mode.value if self.torque_mode.value in modes else "dominant"
        self.torque_mode.options = modes
        self.torque_mode.value = mode
        self.projection_of.options = ("none", *names)
        self.projection_of.value = "none"
        self.loop.show_projection(None)
        if self.joint_plot is not None:
            self.joint_plot.remove()
        by_name = {v.name: v for v in views}
        series = [{"label": "t [s]"}] + [
            {"label": group_label(by_name.get(g), g), "stroke": group_color(by_name.get(g), g)}
            for g in self.history.groups
        ]
        with self.plots_folder:
            self.joint_plot = self.server.gui.add_uplot(
                data=tuple(np.zeros(2) for _ in series),
                series=tuple(series),
                title=f"{self.joint.value}: torque contributions [N m] (last 10 s)",
                scales={"x": {"time": False}},  # sim time [s], not a date
                aspect=1.4,
                order=50.0,
            )
        self._plot_joint = self.joint.value
        self._last_rings = 0.0

    def select_joint_of_body(self, body: str) -> None:
        """Plot the joint that turns ``body`` (a click on the robot; any thread: the render
        thread applies it)."""
        self._selected_body = body

    def _draw_teaching(self, snap: Snapshot) -> None:
        if not self._teaching:
            return
        body, self._selected_body = self._selected_body, None
        if body is not None and body in self.body_joint:
            self.joint.value = self.body_joint[body]
        self.history.append(snap)
        self.panels.shares.update(snap)
        now = time.monotonic()
        if now - self._last_rings < RING_PERIOD_S:
            return
        self._last_rings = now
        self._rings(snap)
        self._contact_arrows(snap)

    def _rings(self, snap: Snapshot) -> None:
        last, mode = snap.last, self.torque_mode.value
        key = self._mode_keys.get(mode)
        if last is None or key is None or not len(snap.joint_anchor):
            self.torque_view.hide_arcs()
            self.legend.content = ""
            return
        by_name = {v.name: v for v in self._views}
        names = [v.name for v in self._views if v.name in last.tau_attractors]
        if key == "dominant":
            winner = dominant(last.tau_attractors, names)
            tau = np.array(
                [last.tau_attractors[names[w]][j] if w >= 0 else 0.0 for j, w in enumerate(winner)]
            )
            palette = np.array(
                [hex_to_rgb(group_color(by_name[n], n)) for n in names] or [[0, 0, 0]]
            )
            colors = palette[np.maximum(winner, 0)]
            chips = "".join(
                f'<span style="color:{group_color(by_name[n], n)}">&#9632;</span> '
                f"{html.escape(group_label(by_name[n], n))} &nbsp;"
                for n in names
            )
            legend = f"each joint in the colour of the attractor acting most there:<br>{chips}"
        else:
            if key == "total":
                tau, color, what = last.tau_total, "#444444", "the total torque (Eq. 1)"
            elif key == "gc":
                tau, color, what = last.tau_gc, "#000000", "gravity compensation"
            else:
                tau = last.tau_attractors.get(key, np.zeros_like(last.tau_gc))
                color = group_color(by_name.get(key), key)
                what = f"{html.escape(mode)}'s weighted torque"
            colors = np.tile(np.array(hex_to_rgb(color)), (len(tau), 1))
            legend = f'<span style="color:{color}">&#9632;</span> {what}'
        axes = snap.joint_axis[self.joint_ids]
        anchors = snap.joint_anchor[self.joint_ids]
        if snap.overlay is not None:  # each ring beside its limb, on the side away from the CoM
            side = np.einsum("ij,ij->i", anchors - snap.overlay.com_world, axes)
            anchors = anchors + (np.where(side < -0.01, -1.0, 1.0) * RING_OFFSET_M)[:, None] * axes
        segments, joint = torque_arcs(
            anchors, axes, np.asarray(tau), tau_full_circle=RING_FULL_TURN_NM, radius=RING_RADIUS_M
        )
        self.torque_view.draw(segments, colors[joint].astype(np.uint8))
        self.updates["rings"] += 1
        content = (
            f'<div style="font-size:0.75em">{legend}<br>a full turn = {RING_FULL_TURN_NM:g} N m; '
            "the arrow shows the sense (right-hand rule)</div>"
        )
        if self.legend.content != content:
            self.legend.content = content

    def _contact_arrows(self, snap: Snapshot) -> None:
        ov = snap.overlay
        if ov is None or not self.contact_forces.value or not len(ov.contact_points):
            self.torque_view.hide_arrows()
            return
        found = sole_forces(ov.contact_points, ov.contact_forces, ov.contact_feet)
        if not found:
            self.torque_view.hide_arrows()
            return
        cops = np.array([cop for _, cop, _ in found])
        forces = np.array([f for _, _, f in found])
        centre = cops.mean(axis=0)
        segments = []
        for (foot, cop, _), force in zip(found, forces, strict=True):
            out = cop - centre
            out[2] = 0.0
            norm = float(np.linalg.norm(out))
            out = out / norm if norm > 1e-3 else np.array([0.0, 1.0 if foot == 0 else -1.0, 0.0])
            base = cop + CONTACT_OFFSET_M * out
            segments.append(np.array([[cop, base]]))
            segments.append(arrow_segments(base[None], force[None] * CONTACT_M_PER_N))
        self.torque_view.draw_arrows(np.concatenate(segments), (220, 30, 30))
        self.updates["contact_arrows"] += 1

    def update_plots(self, snap: Snapshot) -> None:
        """The measures plot, the chosen joint's contributions and the projection bars."""
        self.update_plot()
        if not self._teaching or self.joint_plot is None:
            return
        joint = self.joint.value
        if joint != self._plot_joint:
            self._plot_joint = joint
            self.joint_plot.title = f"{joint}: torque contributions [N m] (last 10 s)"
        if len(self.history) >= 2 and joint in self.joint_names:
            self.joint_plot.data = self.history.series(self.joint_names.index(joint))
            self.updates["joint_plot"] += 1
        if self.fig4_plot is not None and snap.last is not None and len(snap.last.q_joints):
            theta = self._fig4["theta_rad"]
            q = float((snap.last.q_joints[0] + np.pi) % (2 * np.pi) - np.pi)
            i = int(np.argmin(np.abs(theta - q)))
            marker = np.full_like(theta, np.nan)
            marker[i] = self._fig4["tau_gradient"][i]
            self.fig4_plot.data = (theta, self._fig4["tau_gradient"],
                                   self._fig4["tau_effort_direction"], marker)  # fmt: skip
            self.updates["fig4"] += 1
        view = snap.projection
        name = self.projection_of.value
        if view is None or view.name != name:
            content = "" if name == "none" else "<i>waiting for the next tick ...</i>"
        else:
            v = snap.attractor(name)
            content = projection_svg(
                view, self.joint_names, group_color(v, name), group_label(v, name)
            )
        if self.projection.content != content:
            self.projection.content = content
            self.updates["projection"] += 1

    def draw(self, snap: Snapshot) -> None:
        with self.server.atomic():
            if snap.xpos.shape[0]:
                self.robot.update(snap.xpos, snap.xquat)
            self._overlays(snap)
            self.gizmos.draw(snap, self.overlays)
            self._draw_teaching(snap)
            now = time.monotonic()
            if now - self._last_status > 0.25 or not snap.status.ok or snap.paused:
                self._last_status = now
                self.status.content = self.status_text(snap)
        if snap.last is not None and snap.overlay is not None:
            m = snap.last.measures
            row = (snap.sim_time, m.effort / 100.0, m.momentum_joint)
            row += (m.momentum_linear, m.momentum_angular)
            for key, value in zip(self.PLOT_KEYS, row, strict=True):
                self.plot_rows[key].append(value)

    def _overlays(self, snap: Snapshot) -> None:
        ov, o = snap.overlay, self.overlays
        if self.show_overlays.value and ov is not None:
            com = ov.com_world
            o.set_point("com", (com[0], com[1], 0.002), (20, 160, 60), radius=0.015)
            polygon = ov.support_polygon if len(ov.support_polygon) >= 3 else None
            o.set_line_loop("support", polygon, (30, 90, 200))
            cop = None if ov.cop is None else (ov.cop[0], ov.cop[1], 0.003)
            o.set_point("cop", cop, (220, 40, 40), radius=0.012)
        else:
            for n in ("com", "support", "cop"):
                o.hide(n)
        if ov is not None and self.show_contacts.value and len(ov.contact_points):
            o.set_points("contacts", ov.contact_points, (250, 200, 0))
        else:
            o.hide("contacts")
        pushes = snap.last.pushes if snap.last is not None else ()
        if pushes:  # the arrow points at the body and ends outside it
            point, force = pushes[0]
            mag = float(np.linalg.norm(force))
            u = force / mag if mag > 0 else np.zeros(3)
            length = max(0.2, 0.008 * mag)  # [m], 8 mm per N
            tip = point - 0.25 * u  # clear of the trunk and the arms
            tail = tip - length * u
            red = (230, 50, 50)
            o.set_line_loop("push", np.array([tail, tip]), red, thickness=0.012)
            o.set_point("push_head", tip, red, radius=0.022)
        else:
            o.hide("push")
            o.hide("push_head")

    def clear_plot(self) -> None:
        for rows in self.plot_rows.values():
            rows.clear()

    def update_plot(self) -> None:
        if len(self.plot_rows["t"]) < 2:
            return
        t = np.array(self.plot_rows["t"])
        keep = t >= t[-1] - 10.0
        self.plot.data = tuple(np.array(self.plot_rows[k])[keep] for k in self.PLOT_KEYS)

    def status_text(self, snap: Snapshot) -> str:
        return self._status_text(snap) + "".join(f"  \n{line}" for line in self.status_extra())

    def status_extra(self) -> list[str]:
        """More status lines (set by the app: the Rerun stream's health)."""
        return []

    def _status_text(self, snap: Snapshot) -> str:
        short = {"l_sole": "L", "r_sole": "R"}
        contacts = " ".join(short.get(c, c) for c in snap.contacts) or "none"
        state = "paused" if snap.paused else "running"
        wbmc = "WBMC on" if snap.wbmc_on else "held (WBMC not started)"
        parts = [
            f"**{plain(self.commands.scene_path.stem)}** {state}, {wbmc}  \n"
            f"t = {snap.sim_time:6.2f} s, speed {snap.speed:g}x, "
            f"real-time factor {snap.realtime_factor:4.2f}, "
            f"tick {snap.tick_us:5.0f} us ({plain(snap.tick_name) or '?'}), "
            f"step {snap.step_us:5.0f} us, contacts: {contacts}"
        ]
        if snap.last is not None and snap.last.n_saturated:
            parts.append(f"  \n{snap.last.n_saturated} joints at their torque limit")
        if not snap.status.ok:
            parts.append(f"  \n**⚠ {plain(snap.status.message)}: press Reset scene.**")
        if snap.error:
            parts.append(f"  \n⚠ {plain(snap.error)}")
        return "".join(parts)
