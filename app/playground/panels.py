"""The attractor panels, generated from each attractor class's parameter metadata.

One folder per attractor of the running scene, titled with the class's ``label``: its enable
switch, its weight (a log10 slider) and a control per GUI parameter (slider, number, dropdown,
checkbox or 3-vector, from :class:`wbmc.attractors.Param`). A changed value is checked against
what the control offers, then queued for the loop (:class:`~app.playground.commands.Commands`);
a refused one gets a notice and the control shows the value in use again, read from the latest
snapshot (never by waiting on the loop). A scene switch rebuilds the panels for the new scene's
attractors.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Any

import viser

from app.playground.commands import Commands, from_gui, gui_problem, to_gui
from wbmc.attractors import Param, attractor_class
from wbmc.loop import AttractorView, SimLoop

ATTRACTORS_FOLDER = "Attractors (Eq. 1: tau = tau_GC + sum w_k tau_k)"
SITE_NAMES = {"l_wrist": "left hand", "r_wrist": "right hand"}  # how the GUI names a site


def site_name(site: str) -> str:
    return SITE_NAMES.get(site, site)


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
    """The attractor folders (see the module docstring); built and rebuilt by the render thread."""

    def __init__(
        self, server: viser.ViserServer, loop: SimLoop, commands: Commands, sync: GuiSync
    ) -> None:
        self.server = server
        self.loop = loop
        self.commands = commands
        self.sync = sync
        self.weight: dict[str, Any] = {}
        self.enabled: dict[str, Any] = {}
        self.params: dict[tuple[str, str], Any] = {}
        self._folders: list[Any] = []
        self._names: tuple[str, ...] = ()
        self._lock = threading.Lock()
        self.root = server.gui.add_folder(ATTRACTORS_FOLDER)

    @property
    def names(self) -> tuple[str, ...]:
        return self._names

    def build(self, views: tuple[AttractorView, ...]) -> None:
        """(Re)build one folder per attractor of ``views`` (a snapshot's attractors)."""
        for folder in self._folders:
            folder.remove()
        self._folders.clear()
        weight: dict[str, Any] = {}
        enabled: dict[str, Any] = {}
        params: dict[tuple[str, str], Any] = {}
        with self.root:
            for view in views:
                cls = attractor_class(view.kind)
                folder = self.server.gui.add_folder(panel_title(view), expand_by_default=False)
                self._folders.append(folder)
                with folder:
                    for p in cls.params():
                        if not p.gui or p.kind in ("joint_map", "string"):
                            continue
                        handle = self._control(p, view.values[p.name])
                        self._bind(handle, view.name, p)
                        if p.name == "weight":
                            weight[view.name] = handle
                        elif p.name == "enabled":
                            enabled[view.name] = handle
                        else:
                            params[(view.name, p.name)] = handle
        with self._lock:  # callbacks on viser's threads look handles up
            self.weight, self.enabled, self.params = weight, enabled, params
            self._names = tuple(v.name for v in views)

    def _control(self, p: Param, value: Any) -> Any:
        gui = self.server.gui
        label = "weight (log10)" if p.name == "weight" else p.gui_label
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
