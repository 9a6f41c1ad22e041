"""What every view of the page shares: the server, the loop, the commands, the GUI handles by
name, the robot shown, and the other views (see :mod:`wbmc.app.playground.views.base`)."""

from __future__ import annotations

import logging
import math
import time
from collections import Counter
from dataclasses import dataclass
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Iterable

    import viser
    from wbmc.app.playground.app import PlaygroundConfig
    from wbmc.app.playground.commands import Commands, Notices
    from wbmc.app.playground.panels import GuiSync
    from wbmc.app.playground.views.base import View

    from wbmc.loop import AttractorView, SimLoop, Snapshot

log = logging.getLogger(__name__)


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
    """The views' shared context. ``gui`` holds the handles tests and benchmarks reach by name
    (``page.gui.push_mag``); ``updates`` counts what was sent to the browser (benchmarks)."""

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
        self.gui = SimpleNamespace()
        self.updates: Counter[str] = Counter()
        self.views: dict[str, View] = {}
        self._folders: dict[str, Any] = {}
        self._last_draw: dict[str, float] = {}
        self._failed: set[tuple[str, str]] = set()  # (view, error) already logged
        self.robot_view: Any = None  # the 3D robot (the robot view sets it)
        self.overlays: Any = None  # the overlay nodes (the overlays view sets it)

    # --- the views' life ---------------------------------------------------------------
    def build(self, classes: Iterable[type[View]], *, producers: bool = True) -> None:
        """Make and build every view (in ``order``: their controls top to bottom), and
        register the producers they declare with the loop (``producers``: a view-only copy
        of a page reads what the owner's views asked for)."""
        for cls in classes:
            self.views[cls.name] = cls(self)
        for view in self.views.values():
            view.build()
        for view in self.views.values() if producers else ():
            for name, producer in view.producers().items():
                self.loop.set_producer(name, producer)

    def set_robot(self, robot: RobotInfo) -> None:
        """Show another robot (at start, and when a scene brings one)."""
        self.robot = robot
        for view in self.views.values():
            self._call(view, "on_robot", robot)

    def reset(self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool) -> None:
        """After a reset or scene switch (and at start): every view's ``on_reset``."""
        for view in self.views.values():
            self._call(view, "on_reset", snap, attractors, changed)
            self._last_draw[view.name] = -math.inf

    def draw(self, snap: Snapshot) -> None:
        """A new snapshot: every view observes it, and draws it when its period has passed
        (one ``server.atomic()`` for the frame)."""
        now = time.monotonic()
        with self.server.atomic():
            for view in self.views.values():
                self._call(view, "observe", snap)
                if now - self._last_draw.get(view.name, -math.inf) >= view.period_s:
                    self._last_draw[view.name] = now
                    self._call(view, "draw", snap)

    def redraw(self, view: View) -> None:
        """Draw ``view`` at the next frame, whatever its period (any thread)."""
        self._last_draw[view.name] = -math.inf

    def _call(self, view: View, hook: str, *args: Any) -> None:
        """One view's hook; an error is logged once per view and message, and the other views
        go on (the page must keep updating)."""
        try:
            getattr(view, hook)(*args)
        except Exception as exc:
            key = (view.name, f"{hook}: {type(exc).__name__}: {exc}")
            if key not in self._failed and len(self._failed) < 100:
                self._failed.add(key)
                log.exception("view %s, %s", *key)

    def view(self, name: str) -> Any:
        """The view registered as ``name`` (KeyError if the page has none)."""
        return self.views[name]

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
        for view in self.views.values():
            handler = getattr(view, "on_click", None)
            if handler is not None:
                handler(body, np.asarray(ray_direction, dtype=float))

    def status_lines(self) -> list[str]:
        lines: list[str] = []
        for view in self.views.values():
            try:
                lines += view.status_lines()
            except Exception as exc:  # one view must not blank the status line
                log.warning("status of %s: %s", view.name, exc)
        return lines
