"""The robot in the 3D view: drawn from each snapshot's body poses, clickable (a click goes to
every view's ``on_click``: push the link, plot its joint), and the cameras framing it when a
scene brings another robot. While a comparison runs, robot B beside it: see-through
and tinted (:data:`B_OPACITY`, :data:`B_COLOR`) under ``/robot_b``, from ``snap.b``'s poses;
made at the first comparison, hidden when it ends, made again for another robot."""

from __future__ import annotations

from typing import Any

import numpy as np
from wbmc.app.playground.page import RobotInfo
from wbmc.app.playground.views.base import View
from wbmc.app.scene_view import RobotView

from wbmc.loop import Snapshot
from wbmc.model import COMAN_XML as DEFAULT_MODEL_XML  # the stage's default camera frames it

B_ROOT = "/robot_b"  # robot B's scene node
B_OPACITY = 0.35  # robot B is see-through: A stays visible through it
B_COLOR = (70, 130, 230)  # and tinted blue, one colour for every geom (8-bit RGB)


def camera_for(xpos: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(look_at, position) of a camera framing the bodies at ``xpos`` (world body 0 left out)
    from the front right, as the default view frames the default robot."""
    pts = xpos[1:]
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
    size = max(0.6, float(np.ptp(pts, axis=0).max()))
    position = centre + size * np.array([1.7, -1.3, 0.5])
    return tuple(float(x) for x in centre), tuple(float(x) for x in position)


class Robot(View):
    """The robot in the 3D view. Offers ``view`` (robot A's nodes, made at the first robot)
    and ``view_b`` (robot B's, made at the first comparison)."""

    name = "robot"
    order = -10.0

    view: RobotView | None
    view_b: RobotView | None

    def build(self) -> None:
        self.view: RobotView | None = None
        self.view_b: RobotView | None = None  # robot B of a comparison (made when needed)
        self._shown_path = ""

    def on_robot(self, robot: RobotInfo) -> None:
        first = self.view is None
        if self.view is not None:
            self.view.root.remove()
        if self.view_b is not None:  # B is made again, of the new robot, when needed
            self.view_b.root.remove()
            self.view_b = None
        self.view = RobotView(self.page.server, robot.model)
        for info in self.view.geom_info:

            @self.view.geoms[info.node].on_click
            def _(event: Any, body: str = info.body) -> None:
                self.page.click(body, event.ray_direction)

        snap = self.page.loop.snapshot()
        if not first or robot.path != str(DEFAULT_MODEL_XML):
            self._frame_cameras(snap.xpos, every_client=not first)

    def _frame_cameras(self, xpos: np.ndarray, *, every_client: bool) -> None:
        """Point the camera new browsers start with (and every connected one) at the robot:
        another robot may be elsewhere, smaller or larger."""
        server = self.page.server
        if not len(xpos):
            return
        look_at, position = camera_for(xpos)
        server.initial_camera.look_at = look_at
        server.initial_camera.position = position
        if every_client:
            for client in server.get_clients().values():
                client.camera.look_at = look_at
                client.camera.position = position

    def draw(self, snap: Snapshot) -> None:
        if self.view is not None and snap.xpos.shape[0]:
            self.view.update(snap.xpos, snap.xquat)
        self._draw_b(snap.b)

    def _draw_b(self, b: Snapshot | None) -> None:
        """Robot B: posed from ``b`` and shown, or hidden without a comparison (clicks on it
        do nothing: A's handlers only)."""
        if b is None or not b.xpos.shape[0]:
            if self.view_b is not None and self.view_b.visible:
                self.view_b.visible = False
            return
        if self.view_b is None:
            self.view_b = RobotView(
                self.page.server, self.page.robot.model, B_ROOT,
                cast_shadow=False, opacity=B_OPACITY, color=B_COLOR,
            )  # fmt: skip
        self.view_b.update(b.xpos, b.xquat)
        if not self.view_b.visible:
            self.view_b.visible = True
