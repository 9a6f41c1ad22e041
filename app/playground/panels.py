"""The attractor controls' parts shared by the weights board and the details views, generated
from each attractor class's parameter metadata (:class:`wbmc.attractors.Param`).

A changed value is checked against what the control offers, then queued for the loop
(:class:`~wbmc.app.playground.commands.Commands`); a refused one gets a notice and the control shows
the value in use again, read from the latest snapshot (never by waiting on the loop).
"""

from __future__ import annotations

import logging
import math
import queue
import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any

from wbmc.app.playground.board import site_name
from wbmc.app.playground.commands import from_gui, gui_refusal, to_gui
from wbmc.app.viser_internals import watch_sent_values

from wbmc.attractors import Param, attractor_class
from wbmc.loop import AttractorView

if TYPE_CHECKING:
    from wbmc.app.playground.page import Page

log = logging.getLogger(__name__)


class GuiSync:
    """Marks the app's own writes to GUI values, per thread, so their callbacks skip: a
    browser's change arriving on viser's thread while the render thread writes still counts.

    A browser's change is the value its message set: viser hands it over on its event loop
    as it stores it (:func:`~wbmc.app.viser_internals.watch_sent_values`), before any other
    thread can write the handle (the render thread showing a snapshot's value, say, before the
    click reached the loop; reading ``handle.value`` in the callback could then see that value
    and lose the click), and the callback runs with it in this object's worker thread, the
    browsers' changes in the order they came (:meth:`later`). Writes from the server's side
    run the callback at once."""

    def __init__(self, sender: Callable[[Any], AbstractContextManager[None]] | None = None) -> None:
        self._tls = threading.local()
        self._sender = sender  # the notices' context: a browser's change, its refusals its own
        self._work: queue.SimpleQueue[tuple[Callable[..., None], tuple]] = queue.SimpleQueue()
        self._worker: threading.Thread | None = None
        self._worker_lock = threading.Lock()

    @property
    def active(self) -> bool:
        return bool(getattr(self._tls, "on", False))

    def write(self, fn: Callable[[], None]) -> None:
        self._tls.on = True
        try:
            fn()
        finally:
            self._tls.on = False

    def later(self, fn: Callable[..., None], *args: Any) -> None:
        """Run ``fn(*args)`` in the worker thread (in the order asked; never on viser's event
        loop, which a callback must not hold up)."""
        with self._worker_lock:
            if self._worker is None:
                self._worker = threading.Thread(target=self._serve, name="wbmc-gui", daemon=True)
                self._worker.start()
        self._work.put((fn, args))

    def _serve(self) -> None:
        while True:
            fn, args = self._work.get()
            try:
                fn(*args)
            except Exception:  # one callback must not end the others
                log.exception("GUI callback %s", getattr(fn, "__name__", fn))

    def on_update(self, handle: Any, fn: Callable[[Any], None]) -> None:
        """Register ``fn(value)`` for a handle, with the value the update carried (a browser's:
        its message's), skipped while the app itself writes."""

        @handle.on_update
        def _(event: Any) -> None:  # the server's side (a browser's: below)
            if event.client_id is None and not self.active:
                fn(handle.value)

        sent: dict[str, Any] = {}  # the value a browser's message set (viser's loop only)
        watch_sent_values(handle, lambda value: sent.__setitem__("value", value))

        @handle.on_update
        async def _browser(event: Any) -> None:  # viser's loop, right after the message
            if event.client_id is not None:  # (a button's message sets no value)
                value = sent.pop("value", handle.value)
                self.later(self.from_client, event.client_id, fn, value)

    def from_client(self, client_id: Any, fn: Callable[..., None], *args: Any) -> None:
        """``fn(*args)`` for browser ``client_id``'s change: the notices it makes go there."""
        if self._sender is None:
            fn(*args)
            return
        with self._sender(client_id):
            fn(*args)


def panel_title(view: AttractorView) -> str:
    """The folder title: the class's label (per-site attractors: with their site)."""
    cls = attractor_class(view.kind)
    label = cls.label or view.kind
    site = view.values.get("site")
    return f"{label}, {site_name(view)}" if cls.per_site and site else label


def add_control(gui: Any, p: Param, value: Any) -> Any:
    """The control a parameter's metadata asks for: checkbox, dropdown, 3-vector, (log)
    slider or number box."""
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


def bind(page: Page, handle: Any, name: str, p: Param) -> None:
    """Send a browser's change of ``handle`` to attractor ``name``'s parameter ``p`` (checked
    first: a refused value gets a notice and the control shows the value in use again)."""

    def changed(raw: Any) -> None:
        refusal = gui_refusal(name, p, raw)
        if refusal is None:
            page.commands.set_attractor(name, p.name, from_gui(p, raw))
            return
        page.notify("Value refused", refusal)
        revert(page, handle, name, p)

    page.sync.on_update(handle, changed)


def revert(page: Page, handle: Any, name: str, p: Param) -> None:
    """Show the value in use again (from the latest snapshot)."""
    view = page.loop.snapshot().attractor(name)
    if view is None:
        return
    value = view.values[p.name]
    page.sync.write(lambda: setattr(handle, "value", to_gui(p, value)))


def show_values(page: Page, views: tuple[AttractorView, ...], handles: Callable) -> None:
    """Write a snapshot's values on existing controls (``handles(name, field)``: the control
    or None)."""

    def write() -> None:
        for view in views:
            for p in attractor_class(view.kind).params():
                handle = handles(view.name, p.name)
                if handle is not None:
                    handle.value = to_gui(p, view.values[p.name])

    page.sync.write(write)


def offered(handle: Any, value: Any) -> str | None:
    """None if ``value`` is one the control offers (a raw client can send any), else what is
    wrong: a dropdown's value not among its options, a slider's or number's not a finite number
    within its range, a checkbox's not true or false."""
    from wbmc.app.playground.commands import in_range

    kind = type(handle).__name__  # viser's GuiDropdownHandle, GuiSliderHandle, ...
    if "Dropdown" in kind:
        options = tuple(handle.options)
        return None if value in options else f"must be one of {list(options)}"
    if "Checkbox" in kind:
        return None if isinstance(value, bool) else "must be true or false"
    if "Slider" in kind or "Number" in kind:
        lo = -math.inf if handle.min is None else handle.min
        hi = math.inf if handle.max is None else handle.max
        return in_range(value, lo, hi)
    return None


def guard(page: Page, handle: Any, label: str) -> None:
    """Revert a value ``handle`` does not offer (:func:`offered`) to the last one it did, with
    one notice (the browsers then show the value in use, not the refused one)."""
    last = [handle.value]

    @handle.on_update
    def _(_event: Any) -> None:
        if page.sync.active:
            return
        value = handle.value
        problem = offered(handle, value)
        if problem is None:
            last[0] = value
            return
        page.notify("Value refused", f"{label}: {problem}")
        page.sync.write(lambda: setattr(handle, "value", last[0]))
