"""Hand targets: one drag gizmo per end effector with a position target (at its target, or at
its site while off) and a *Release* button; dragging switches that EEff on, the red line from
hand to target shows the error. A drag's position is read on viser's event loop as its message
set it, and the target is set from the GUI's worker thread (:meth:`GuiSync.later`); the
callbacks share two small tables with the render thread (which gizmo to put back, when it was
last dragged) under one lock."""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import viser
from wbmc.app.playground.board import edited, site_name
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.board import Board
from wbmc.app.playground.views.overlays import Overlays

from wbmc.loop import AttractorView, Snapshot

DRAG_HOLD_S = 1.0  # a gizmo dragged this recently is the user's, not the scene's


class Targets(View):
    """The hand targets. Offers ``handles`` (each gizmo by attractor name), ``sites`` (each
    one's site), :meth:`set_target` and :meth:`release`."""

    name = "targets"
    order = 80.0

    handles: dict[str, viser.TransformControlsHandle]
    sites: dict[str, str]

    def build(self) -> None:
        with self.page.folder("Hand targets"):
            self.page.server.gui.add_markdown(
                "Drag a gizmo to switch that hand's EEff on; release it here."
            )
        self._buttons: list[Any] = []
        self.handles = {}  # attractor name -> transform controls
        self.sites = {}  # attractor name -> site
        self._lock = threading.Lock()
        self._snap: dict[str, bool] = {}
        self._dragged_at: dict[str, float] = {}

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        if changed and snap.overlay is not None:
            self._rebuild(attractors, snap.overlay.sites)
        self.put_all_back()

    def _rebuild(self, views: tuple[AttractorView, ...], sites: dict[str, np.ndarray]) -> None:
        server = self.page.server
        for name in list(self.handles):
            self.handles.pop(name).remove()
            server.scene.remove_by_name(f"/targets/{self.sites[name]}/ball")
        for button in self._buttons:
            button.remove()
        self._buttons.clear()
        self.sites.clear()
        for view in views:
            site = view.values.get("site")
            if not site or "target" not in view.values or site not in sites:
                continue
            self._add(view, site, sites[site])
            with self.page.folder("Hand targets"):
                button = server.gui.add_button(f"Release {site_name(view)}")
            button.on_click(lambda _, n=view.name: self.release(n))
            self._buttons.append(button)

    def _add(self, view: AttractorView, site: str, site_pos: np.ndarray) -> None:
        enabled = bool(view.values["enabled"])
        start = np.asarray(view.values["target"], dtype=float) if enabled else site_pos
        scene = self.page.server.scene
        gizmo = scene.add_transform_controls(
            f"/targets/{site}", scale=0.12, disable_rotations=True, position=tuple(start),
            depth_test=False,
        )  # fmt: skip
        scene.add_icosphere(f"/targets/{site}/ball", radius=0.02, color=(230, 60, 60), opacity=0.8)
        name = view.name

        @gizmo.on_update
        async def _(event: Any) -> None:
            # viser's loop, right after it stored the drag message's position: read it now
            # (the render thread may put the gizmo back at the hand a moment later)
            if event.phase == "update":
                with self._lock:
                    self._dragged_at[name] = time.monotonic()
                pos, sync = np.array(event.target.position), self.page.sync
                sync.later(sync.from_client, event.client_id, self.set_target, name, pos)

        with self._lock:
            self._snap[name] = not enabled
            self._dragged_at[name] = -np.inf
        self.handles[name] = gizmo
        self.sites[name] = site

    def set_target(self, name: str, position: np.ndarray) -> bool:
        """Move an end effector's target (switching it on); a refused target puts the gizmo
        back where the target in use is."""
        board = self.page.view(Board)
        if self.page.commands.target_problem(position) is None:
            board.show_enabled(name, True)  # shown before the loop can take it
        if not self.page.commands.set_target(name, position):
            self.put_back(name)
            return False
        return True

    def release(self, name: str) -> None:
        self.page.view(Board).show_enabled(name, False)  # shown before the loop takes it
        self.page.commands.release_target(name)
        self.put_back(name)

    def put_back(self, name: str) -> None:
        with self._lock:
            self._snap[name] = True

    def put_all_back(self) -> None:
        with self._lock:
            for name in self._snap:
                self._snap[name] = True

    def draw(self, snap: Snapshot) -> None:
        shown = edited(snap)  # the robot the board edits (A, or B while comparing)
        ov = shown.overlay
        if ov is None:
            return
        now = time.monotonic()
        sync, overlays = self.page.sync, self.page.view(Overlays).nodes
        for name, gizmo in self.handles.items():
            view = shown.attractor(name)
            site_pos = ov.sites.get(self.sites[name])
            if view is None or site_pos is None:
                continue
            enabled = bool(view.values["enabled"])
            target = np.asarray(view.values["target"], dtype=float)
            with self._lock:
                snap_back = self._snap.get(name, False)
                self._snap[name] = False
                dragging = now - self._dragged_at.get(name, -np.inf) < DRAG_HOLD_S
            if snap_back:  # released, refused or reset: to the target or the hand
                place = target if enabled else site_pos
                sync.write(lambda g=gizmo, p=place: setattr(g, "position", tuple(p)))
            elif enabled and not dragging:  # a scene event or another tab moved it
                off = np.linalg.norm(np.array(gizmo.position) - target)
                if not off <= 1e-3:  # also when the gizmo holds a non-finite value
                    sync.write(lambda g=gizmo, p=target: setattr(g, "position", tuple(p)))
            line = np.array([site_pos, np.array(gizmo.position)]) if enabled else None
            overlays.set_line_loop(f"err_{self.sites[name]}", line, (230, 60, 60))
