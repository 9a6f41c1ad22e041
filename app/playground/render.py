"""Rendering from snapshots: the robot, overlays, target gizmos, status line and live plot.

Everything here runs in the render thread and reads only :class:`~wbmc.loop.Snapshot` copies;
scene updates of one frame are grouped in ``server.atomic()``. The gizmos' drag callbacks run
on viser's threads: they queue commands and share two small tables with the render thread
(which gizmo to put back, when it was last dragged) under :class:`Gizmos`' lock.
"""

from __future__ import annotations

import re
import threading
import time
from collections import deque
from typing import Any

import numpy as np
import viser

from app.playground.commands import Commands
from app.playground.panels import AttractorPanels, GuiSync, site_name
from app.scene_view import Overlays, RobotView
from wbmc.loop import AttractorView, Snapshot

DRAG_HOLD_S = 1.0  # a gizmo dragged this recently is the user's, not the scene's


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

    def draw(self, snap: Snapshot) -> None:
        with self.server.atomic():
            if snap.xpos.shape[0]:
                self.robot.update(snap.xpos, snap.xquat)
            self._overlays(snap)
            self.gizmos.draw(snap, self.overlays)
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
        contacts = " ".join("L" if c == "l_sole" else "R" for c in snap.contacts) or "none"
        state = "paused" if snap.paused else "running"
        wbmc = "WBMC on" if snap.wbmc_on else "held (WBMC not started)"
        parts = [
            f"**{plain(self.commands.scene_path.stem)}** {state}, {wbmc}  \n"
            f"t = {snap.sim_time:6.2f} s, real-time factor {snap.realtime_factor:4.2f}, "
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
