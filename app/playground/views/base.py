"""The page's views: one file each, behind :class:`View`.

A view is one thing in the playground's page: its controls (``build``), what it draws from each
snapshot (``draw``, at most every ``period_s`` of wall time; ``observe`` sees every new
snapshot), what it does when the scene is reset or switched (``on_reset``), the robot changes
(``on_robot``) or the robot is clicked (``on_click``), lines it adds to the status line
(``status_lines``), and the data it needs beyond the common :class:`~wbmc.loop.Snapshot`:
``producers()``, computed in the loop thread (:class:`wbmc.loop.Producer`) and read back as
``snap.extra[name]``.

Defining a subclass with a ``name`` registers it (:func:`view_classes`); the package imports
every module of its folder, so a new view is one new file. Views are built, drawn and told of
resets in ``order``: the page's panel shows their controls top to bottom in that order.

Every hook is declared here with a default that does nothing: the page calls each directly.

What a view offers the others (its GUI handles, a method such as the board's ``show_enabled``)
are typed attributes and methods of its class; another view reaches it by class,
``page.view(Board).show_enabled(...)``, never by a name or through a shared namespace.

Threads: ``build``, ``draw``, ``observe``, ``on_reset``, ``on_robot`` and ``status_lines`` run
in the render thread (which alone writes the 3D scene and the GUI values the app sets); control
callbacks and ``on_click`` run on viser's threads and only queue commands (``page.commands``,
``page.loop``) or leave a note for the render thread.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, ClassVar

if TYPE_CHECKING:
    from collections.abc import Iterator

    import numpy as np
    from wbmc.app.playground.page import Page, RobotInfo

    from wbmc.loop import AttractorView, Producer, Snapshot

_REGISTRY: dict[str, type[View]] = {}


class View:
    """One view of the page (see the module docstring)."""

    name: ClassVar[str] = ""  # unique; "" for an abstract base
    order: ClassVar[float] = 100.0  # position in the page (controls and drawing)
    period_s: ClassVar[float] = 0.0  # [s] wall time between two draws (0: every snapshot)

    def __init__(self, page: Page) -> None:
        self.page = page

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.name:
            known = _REGISTRY.get(cls.name)
            if known is not None and known.__qualname__ != cls.__qualname__:
                raise ValueError(f"view name {cls.name!r} is taken by {known.__qualname__}")
            _REGISTRY[cls.name] = cls

    # --- the hooks (each optional) -------------------------------------------------------
    def build(self) -> None:
        """Add the view's controls (once, at start, in ``order``)."""

    def producers(self) -> dict[str, Producer]:
        """Data computed in the loop thread for this view, by name (``snap.extra[name]``)."""
        return {}

    def on_robot(self, robot: RobotInfo) -> None:
        """The robot was (re)loaded: at start and when a scene brings another robot."""

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        """At start and after a reset or scene switch: ``attractors`` are the values in use,
        ``changed`` whether the attractor set differs from the last one (rebuild controls)."""

    def observe(self, snap: Snapshot) -> None:
        """Every new snapshot (keep a history; cheap)."""

    def draw(self, snap: Snapshot) -> None:
        """Draw the snapshot (inside ``server.atomic()``), at most every ``period_s``."""

    def on_click(self, body: str, ray_direction: np.ndarray) -> None:
        """The robot's ``body`` was clicked, seen along ``ray_direction`` (world; viser's
        thread: queue a command or note it for the render thread)."""

    def status_lines(self) -> list[str]:
        """Lines added to the status line (markdown)."""
        return []


def view_classes() -> tuple[type[View], ...]:
    """Every registered view class, in page order."""
    return tuple(sorted(_REGISTRY.values(), key=lambda c: (c.order, c.name)))


@contextmanager
def registered() -> Iterator[None]:
    """Restore the registry afterwards (tests defining views)."""
    saved = dict(_REGISTRY)
    try:
        yield
    finally:
        _REGISTRY.clear()
        _REGISTRY.update(saved)
