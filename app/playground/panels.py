"""The attractor controls, generated from each attractor class's parameter metadata.

For each attractor of the running scene: a row of the weights board (its enable switch, its
weight on a log slider, its share bar; see :mod:`app.playground.board`) and a folder of
details titled with the class's ``label``: its equation and one plain sentence of what it does,
then a control per other GUI parameter (slider, number, dropdown, checkbox or 3-vector, from
:class:`wbmc.attractors.Param`). A changed value is checked against what the control offers,
then queued for the loop (:class:`~app.playground.commands.Commands`); a refused one gets a
notice and the control shows the value in use again, read from the latest snapshot (never by
waiting on the loop). A scene switch rebuilds the rows and folders for the new scene's
attractors.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import viser

from app.playground.board import (
    BOARD_TITLE,
    ShareBars,
    enable_label,
    hide_number_boxes_css,
    rgb,
    site_name,
    weight_label,
    weight_marks,
)
from app.playground.commands import Commands, from_gui, gui_problem, to_gui
from wbmc.attractors import Param, attractor_class
from wbmc.loop import AttractorView, SimLoop

DETAILS_FOLDER = "Attractor details: equations and parameters"

__all__ = ["BOARD_TITLE", "DETAILS_FOLDER", "AttractorPanels", "GuiSync", "site_name"]


class GuiSync:
    """Marks the app's own writes to GUI values, per thread, so their callbacks skip: a
    browser's change arriving on viser's thread while the render thread writes still counts."""

    def __init__(self) -> None:
        self._tls = threading.local()

    @property
    def active(self) -> bool:
        return bool(getattr(self._tls, "on", False))

    def write(self, fn: Callable[[], None]) -> None:
        self._tls.on = True
        try:
            fn()
        finally:
            self._tls.on = False

    def on_update(self, handle: Any, fn: Callable[[Any], None]) -> None:
        """Register ``fn(value)`` for a handle, skipped while the app itself writes."""

        @handle.on_update
        def _(_event: Any) -> None:
            if not self.active:
                fn(handle.value)


def panel_title(view: AttractorView) -> str:
    """The folder title: the class's label (per-site attractors: with their site)."""
    cls = attractor_class(view.kind)
    label = cls.label or view.kind
    site = view.values.get("site")
    return f"{label}, {site_name(site)}" if cls.per_site and site else label


class AttractorPanels:
    """The weights board's rows and the details folders (see the module docstring); built and
    rebuilt by the render thread. ``board`` and ``details`` are the GUI folders they go in."""

    def __init__(
        self,
        server: viser.ViserServer,
        loop: SimLoop,
        commands: Commands,
        sync: GuiSync,
        board: Any,
        details: Any,
    ) -> None:
        self.server = server
        self.loop = loop
        self.commands = commands
        self.sync = sync
        self.weight: dict[str, Any] = {}
        self.enabled: dict[str, Any] = {}
        self.params: dict[tuple[str, str], Any] = {}
        self.shares = ShareBars()
        self._built: list[Any] = []
        self._names: tuple[str, ...] = ()
        self._lock = threading.Lock()
        self.board = board
        self.details = details

    @property
    def names(self) -> tuple[str, ...]:
        return self._names

    def build(self, views: tuple[AttractorView, ...]) -> None:
        """(Re)build a board row and a details folder per attractor of ``views`` (a
        snapshot's attractors)."""
        for handle in self._built:
            handle.remove()
        self._built.clear()
        gui = self.server.gui
        weight: dict[str, Any] = {}
        enabled: dict[str, Any] = {}
        params: dict[tuple[str, str], Any] = {}
        rows: dict[str, tuple[Any, Any, Any]] = {}
        with self.board:
            for view in views:
                cls = attractor_class(view.kind)
                by_name = {p.name: p for p in cls.params()}
                hint = f"{cls.summary} {cls.equation}".strip() or None
                switch = gui.add_checkbox(
                    enable_label(view, None), bool(view.values["enabled"]), hint=hint
                )
                self._bind(switch, view.name, by_name["enabled"])
                p_w = by_name["weight"]
                slider = gui.add_slider(
                    weight_label(float(view.values["weight"])),
                    *[math.log10(x) for x in p_w.gui_range or (1e-3, 10.0)],
                    p_w.step or 0.05,
                    to_gui(p_w, view.values["weight"]),
                    marks=weight_marks(p_w),
                    hint=f"the weight w of {view.name} in Eq. 1 (log scale)",
                )
                self._bind(slider, view.name, p_w)
                bar = gui.add_progress_bar(0.0, animated=False, color=rgb(cls.color or "#777777"))
                self._built += [switch, slider, bar]
                weight[view.name], enabled[view.name] = slider, switch
                rows[view.name] = (switch, slider, bar)
            style = gui.add_html(hide_number_boxes_css([s._impl.uuid for s in weight.values()]))
            self._built.append(style)
        with self.details:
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
                        handle = self._control(p, view.values[p.name])
                        self._bind(handle, view.name, p)
                        params[(view.name, p.name)] = handle
        self.shares.set_rows(rows)
        with self._lock:  # callbacks on viser's threads look handles up
            self.weight, self.enabled, self.params = weight, enabled, params
            self._names = tuple(v.name for v in views)

    def _control(self, p: Param, value: Any) -> Any:
        gui = self.server.gui
        label = p.gui_label
        shown = to_gui(p, value)
        if p.kind == "bool":
            return gui.add_checkbox(label, bool(shown))
        if p.kind == "choice":
            return gui.add_dropdown(label, p.choices, initial_value=str(shown))
        if p.kind == "vector":
            return gui.add_vector3(label, shown, step=p.step or 0.01)
        rng = p.gui_range
        if p.log and rng is not None:
            lo, hi = math.log10(rng[0]), math.log10(rng[1])
            marks = tuple((float(e), f"{10.0**e:g}") for e in range(math.ceil(lo), int(hi) + 1))
            return gui.add_slider(label, lo, hi, p.step or 0.05, shown, marks=marks)
        if rng is not None:
            step = p.step or (rng[1] - rng[0]) / 100.0
            return gui.add_slider(label, rng[0], rng[1], step, shown)
        return gui.add_number(label, shown, min=p.lo, max=p.hi, step=p.step)

    def _bind(self, handle: Any, name: str, p: Param) -> None:
        def changed(raw: Any) -> None:
            problem = gui_problem(p, raw)
            if problem is None:
                self.commands.set_attractor(name, p.name, from_gui(p, raw))
                return
            self.commands.notify("Value refused", f"{name}.{p.name}: {problem}, got {raw!r}")
            self.revert(handle, name, p)

        self.sync.on_update(handle, changed)

    def revert(self, handle: Any, name: str, p: Param) -> None:
        """Show the value in use again (from the latest snapshot)."""
        view = self.loop.snapshot().attractor(name)
        if view is None:
            return
        value = view.values[p.name]
        self.sync.write(lambda: setattr(handle, "value", to_gui(p, value)))

    def refresh(self, views: tuple[AttractorView, ...]) -> None:
        """Show a snapshot's values on the existing controls (after a reset)."""

        def write() -> None:
            for view in views:
                cls = attractor_class(view.kind)
                for p in cls.params():
                    handle = self._handle(view.name, p.name)
                    if handle is not None:
                        handle.value = to_gui(p, view.values[p.name])

        self.sync.write(write)

    def _handle(self, name: str, field: str) -> Any:
        with self._lock:
            if field == "weight":
                return self.weight.get(name)
            if field == "enabled":
                return self.enabled.get(name)
            return self.params.get((name, field))

    def show_enabled(self, name: str, on: bool) -> None:
        """Show an attractor switched on or off (any thread)."""
        handle = self._handle(name, "enabled")
        if handle is not None:
            self.sync.write(lambda: setattr(handle, "value", bool(on)))
