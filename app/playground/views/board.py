"""The weights board (open on load): Eq. 1's weights, every one visible at once. One row per
attractor of the running scene: its enable switch (labelled with its share of the attractors'
torque right now), a log-scale weight slider whose label shows the weight, and a share bar in
the attractor's colour (looks and live update: :mod:`wbmc.app.playground.board`).

While a comparison runs the board edits robot A or B (the switch in the view
``compare``): a line above the rows says which, the rows show that robot's values (written
when the switch changes, the comparison starts or ends, or a scrub shows another moment:
:class:`~wbmc.app.playground.board.EditedRobot`) and its shares, and changes go to it
(``commands.submit`` defaults to the robot edited)."""

from __future__ import annotations

import math
import threading
from typing import Any

import viser
from wbmc.app.playground.board import (
    BOARD_TITLE,
    EditedRobot,
    ShareBars,
    edited,
    editing_text,
    enable_label,
    hide_number_boxes_css,
    rgb,
    weight_label,
    weight_marks,
)
from wbmc.app.playground.commands import to_gui
from wbmc.app.playground.panels import bind, show_values
from wbmc.app.playground.views.base import View
from wbmc.app.viser_internals import handle_uuid

from wbmc.attractors import attractor_class
from wbmc.loop import AttractorView, Snapshot


class Board(View):
    """The weights board. Offers: ``editing_line`` (which robot it edits), the rows' ``weight``
    sliders and ``enabled`` switches by attractor name (new dicts on a new attractor set), and
    :meth:`show_enabled`."""

    name = "board"
    order = 10.0

    editing_line: viser.GuiMarkdownHandle
    weight: dict[str, viser.GuiSliderHandle[float]]  # log10 of the weight
    enabled: dict[str, viser.GuiCheckboxHandle]

    def build(self) -> None:
        self.folder = self.page.folder(BOARD_TITLE)
        with self.folder:  # first in the folder: above the rows (made again on a new set)
            self.editing_line = self.page.server.gui.add_markdown("", visible=False)
        self.edited_robot = EditedRobot()
        self.shares = ShareBars()
        self._built: list[Any] = []
        self._lock = threading.Lock()  # viser's callback threads look handles up
        self.weight = {}
        self.enabled = {}

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        if changed:
            self._rebuild(attractors)
        else:
            show_values(self.page, attractors, self.handle)

    def _rebuild(self, views: tuple[AttractorView, ...]) -> None:
        for handle in self._built:
            handle.remove()
        self._built.clear()
        gui = self.page.server.gui
        weight: dict[str, viser.GuiSliderHandle[float]] = {}
        enabled: dict[str, viser.GuiCheckboxHandle] = {}
        rows: dict[str, tuple[Any, Any, Any]] = {}
        with self.folder:
            for view in views:
                cls = attractor_class(view.kind)
                by_name = {p.name: p for p in cls.params()}
                hint = f"{cls.summary} {cls.equation}".strip() or None
                switch = gui.add_checkbox(
                    enable_label(view, None), bool(view.values["enabled"]), hint=hint
                )
                bind(self.page, switch, view.name, by_name["enabled"])
                p_w = by_name["weight"]
                slider = gui.add_slider(
                    weight_label(float(view.values["weight"])),
                    *[math.log10(x) for x in p_w.gui_range or (1e-3, 10.0)],
                    p_w.step or 0.05,
                    to_gui(p_w, view.values["weight"]),
                    marks=weight_marks(p_w),
                    hint=f"the weight w of {view.name} in Eq. 1 (log scale)",
                )
                bind(self.page, slider, view.name, p_w)
                bar = gui.add_progress_bar(0.0, animated=False, color=rgb(cls.color or "#777777"))
                self._built += [switch, slider, bar]
                weight[view.name], enabled[view.name] = slider, switch
                rows[view.name] = (switch, slider, bar)
            style = gui.add_html(hide_number_boxes_css([handle_uuid(s) for s in weight.values()]))
            self._built.append(style)
        self.shares.set_rows(rows)
        with self._lock:
            self.weight, self.enabled = weight, enabled

    def handle(self, name: str, field: str) -> Any:
        with self._lock:
            if field == "weight":
                return self.weight.get(name)
            if field == "enabled":
                return self.enabled.get(name)
        return None

    def show_enabled(self, name: str, on: bool) -> None:
        """Show an attractor switched on or off (any thread)."""
        handle = self.handle(name, "enabled")
        if handle is not None:
            self.page.sync.write(lambda: setattr(handle, "value", bool(on)))

    def observe(self, snap: Snapshot) -> None:
        views = self.edited_robot.rewrite(snap)
        if views is not None:  # the A/B switch, a comparison started or ended, a scrub
            show_values(self.page, views, self.handle)
        text = editing_text(snap)
        line = self.editing_line
        if line.content != text:
            line.content = text
            line.visible = bool(text)
        self.shares.update(edited(snap))
