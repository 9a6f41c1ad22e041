"""Attractor details (closed on load): per attractor of the running scene a folder titled with
its class's ``label``: its equation, one plain sentence of what it does, and a control per
other GUI parameter (slider, number, dropdown, checkbox or 3-vector), from the class's field
metadata."""

from __future__ import annotations

import threading
from typing import Any

from wbmc.app.playground.board import EditedRobot
from wbmc.app.playground.panels import add_control, bind, panel_title, show_values
from wbmc.app.playground.views.base import View

from wbmc.attractors import attractor_class
from wbmc.loop import AttractorView, Snapshot

DETAILS_FOLDER = "Attractor details: equations and parameters"


class Details(View):
    """The attractor details. Offers ``params``: each control by (attractor, parameter) (a
    new dict on a new attractor set)."""

    name = "details"
    order = 70.0

    params: dict[tuple[str, str], Any]  # viser input handles of several kinds

    def build(self) -> None:
        self.folder = self.page.folder(DETAILS_FOLDER, expand=False)
        self._built: list[Any] = []
        self._lock = threading.Lock()
        self.params = {}
        self._edited = EditedRobot()  # the values of the robot the board edits

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        if changed:
            self._rebuild(attractors)
        else:
            show_values(self.page, attractors, self.handle)

    def observe(self, snap: Snapshot) -> None:
        """After an A/B switch, a comparison's start or end, or a scrub: the edited robot's
        values."""
        views = self._edited.rewrite(snap)
        if views is not None:
            show_values(self.page, views, self.handle)

    def _rebuild(self, views: tuple[AttractorView, ...]) -> None:
        for handle in self._built:
            handle.remove()
        self._built.clear()
        gui = self.page.server.gui
        params: dict[tuple[str, str], Any] = {}
        with self.folder:
            for view in views:
                cls = attractor_class(view.kind)
                folder = gui.add_folder(panel_title(view), expand_by_default=False)
                self._built.append(folder)
                with folder:
                    if cls.equation or cls.summary:
                        gui.add_markdown(f"{cls.summary}  \n`{cls.equation}`".strip())
                    for p in cls.params():
                        if not p.gui or p.kind in ("joint_map", "string"):
                            continue
                        if p.name in ("weight", "enabled"):
                            continue
                        handle = add_control(gui, p, view.values[p.name])
                        bind(self.page, handle, view.name, p)
                        params[(view.name, p.name)] = handle
        with self._lock:
            self.params = params

    def handle(self, name: str, field: str) -> Any:
        with self._lock:
            return self.params.get((name, field))
