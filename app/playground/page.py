"""What every view of the page shares: the server, the loop, the commands, the robot shown, and
the other views, each reached by its class (``page.view(Push).mag``: the typed handles it
declares; see :mod:`wbmc.app.playground.views.base`)."""

from __future__ import annotations

import logging
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Iterable

    import viser
    from wbmc.app.playground.app import PlaygroundConfig
    from wbmc.app.playground.commands import Commands, Notices
    from wbmc.app.playground.handles import GuiHandles
    from wbmc.app.playground.panels import GuiSync
    from wbmc.app.playground.views.base import View

    from wbmc.loop import AttractorView, SimLoop, Snapshot

log = logging.getLogger(__name__)

V = TypeVar("V", bound="View")


@dataclass(frozen=True)
class RobotInfo:
    """The robot the page shows (read-only data: the model is never stepped outside the loop)."""

    model: Any  # mujoco.MjModel
    joint_names: tuple[str, ...]
    path: str  # its MJCF file
    studied_joint: str  # the joint the plots show first (the model's data)

    @classmethod
    def of(cls, robot: Any) -> RobotInfo:
        names = tuple(robot.joint_names)
        studied = getattr(robot, "studied_joint", None) or names[0]
        return cls(robot.mj, names, str(robot.xml_path), studied)


class Page:
    """The views' shared context. A view reaches another by its class (:meth:`view`) and reads
    what that one declares it offers (typed attributes); ``gui`` reads the same handles under
    the names tests and benchmarks use (``page.gui.push_mag``); ``updates`` counts what was
    sent to the browser (benchmarks)."""

    def __init__(
        self,
        server: viser.ViserServer,
        loop: SimLoop,
        commands: Commands,
        notices: Notices,
        sync: GuiSync,
        cfg: PlaygroundConfig,
        robot: RobotInfo,
        *,
        recorder: Any = None,
        rerun_urls: Any = None,
        stage: Any = None,
    ) -> None:
        self.server, self.loop, self.commands = server, loop, commands
        self.notices, self.sync, self.cfg = notices, sync, cfg
        self.robot = robot
        self.recorder, self.rerun_urls, self.stage = recorder, rerun_urls, stage
        self.updates: Counter[str] = Counter()
        self.views: dict[str, View] = {}  # by name, in page order
        self._by_class: dict[type[View], View] = {}
        self._folders: dict[str, Any] = {}
        self._last_draw: dict[str, float] = {}
        self._failed: set[tuple[str, str]] = set()  # (view, error) already logged

    # --- the views' life ---------------------------------------------------------------
    def build(self, classes: Iterable[type[View]], *, producers: bool = True) -> None:
        """Make and build every view (in ``order``: their controls top to bottom), and
        register the producers they declare with the loop (``producers``: a view-only copy
        of a page reads what the owner's views asked for)."""
        for cls in classes:
            view = cls(self)
            self.views[cls.name] = view
            self._by_class[cls] = view
        for view in self.views.values():
            view.build()
        for view in self.views.values() if producers else ():
            for name, producer in view.producers().items():
                self.loop.set_producer(name, producer)

    def set_robot(self, robot: RobotInfo) -> None:
        """Show another robot (at start, and when a scene brings one)."""
        self.robot = robot
        for view in self.views.values():
            self._call(view, view.on_robot, robot)

    def reset(self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool) -> None:
        """After a reset or scene switch (and at start): every view's ``on_reset``."""
        for view in self.views.values():
            self._call(view, view.on_reset, snap, attractors, changed)
            self._last_draw[view.name] = -math.inf

    def draw(self, snap: Snapshot) -> None:
        """A new snapshot: every view observes it, and draws it when its period has passed
        (one ``server.atomic()`` for the frame)."""
        now = time.monotonic()
        with self.server.atomic():
            for view in self.views.values():
                self._call(view, view.observe, snap)
                if now - self._last_draw.get(view.name, -math.inf) >= view.period_s:
                    self._last_draw[view.name] = now
                    self._call(view, view.draw, snap)

    def redraw(self, view: View) -> None:
        """Draw ``view`` at the next frame, whatever its period (any thread)."""
        self._last_draw[view.name] = -math.inf

    def _call(self, view: View, hook: Callable[..., None], *args: Any) -> None:
        """One view's hook (a method of :class:`~wbmc.app.playground.views.base.View`); an
        error is logged once per view and message, and the other views go on (the page must
        keep updating)."""
        try:
            hook(*args)
        except Exception as exc:
            key = (view.name, f"{hook.__name__}: {type(exc).__name__}: {exc}")
            if key not in self._failed and len(self._failed) < 100:
                self._failed.add(key)
                log.exception("view %s, %s", *key)

    def view(self, cls: type[V]) -> V:
        """The page's view of class ``cls``, typed: what it offers is what the class declares
        (KeyError naming the class if the page has none)."""
        try:
            view = self._by_class[cls]
        except KeyError:
            raise KeyError(f"the page has no view {cls.__qualname__} ({cls.name!r})") from None
        assert isinstance(view, cls)
        return view

    @property
    def gui(self) -> GuiHandles:
        """The views' GUI handles by the names tests and benchmarks use (read-only, typed:
        :class:`~wbmc.app.playground.handles.GuiHandles`)."""
        from wbmc.app.playground.handles import GuiHandles

        return GuiHandles(self)

    def folder(self, title: str, *, expand: bool = True) -> Any:
        """The page folder ``title``, created by the first view that asks (views sharing a
        folder add to it in their order)."""
        if title not in self._folders:
            self._folders[title] = self.server.gui.add_folder(title, expand_by_default=expand)
        return self._folders[title]

    def notify(self, title: str, body: str) -> None:
        self.notices.add(title, body)

    def click(self, body: str, ray_direction: tuple[float, float, float]) -> None:
        """A click on the robot's ``body``: every view's ``on_click`` (viser's thread)."""
        ray = np.asarray(ray_direction, dtype=float)
        for view in self.views.values():
            view.on_click(body, ray)

    def status_lines(self) -> list[str]:
        lines: list[str] = []
        for view in self.views.values():
            try:
                lines += view.status_lines()
            except Exception as exc:  # one view must not blank the status line
                log.warning("status of %s: %s", view.name, exc)
        return lines
