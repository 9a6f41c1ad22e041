"""Stepping: the *stepping* switch and, on the floor, what the stepping attractor
(``swing_foot``) sees: the instantaneous capture point (purple), the feet-in-place region (the
support polygon shrunk by its margin, cyan) and, while a step is chosen, the planned footstep
(an orange sole outline), with a readout of the steps taken and the foot swinging.

The switch turns the attractor of the robot the board edits on and off through the board's
command path (checked, then queued: :meth:`~wbmc.app.playground.commands.Commands.set_attractor`)
and shows that robot's value; the board's own switch follows. The drawing reads
``Snapshot.stepping`` (:func:`wbmc.snapshot.stepping_overlay`, taken in the loop thread only
while the attractor is on): a scene without the attractor (a robot without two soles cannot
have one) shows a disabled switch and draws nothing."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
import viser
from wbmc.app.overlay_nodes import Overlays as OverlayNodes
from wbmc.app.playground.board import edited
from wbmc.app.playground.commands import gui_refusal
from wbmc.app.playground.page import RobotInfo
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.board import Board

from wbmc.attractors import Param
from wbmc.attractors.swing_foot import SwingFoot
from wbmc.contacts import foot_geom
from wbmc.loop import AttractorView, Snapshot, Ticket

STEPPING_FOLDER = "Push the torso"  # beside the pushes it answers
CAPTURE_COLOR = (150, 40, 190)  # the capture point
REGION_COLOR = (23, 190, 207)  # the feet-in-place region (the attractor's colour)
FOOTSTEP_COLOR = (245, 140, 20)  # the planned footstep
CAPTURE_Z_M, REGION_Z_M, FOOTSTEP_Z_M = 0.002, 0.0015, 0.0018  # [m] just above the floor
CAPTURE_RADIUS_M = 0.013  # [m]
FOOTSTEP_RADIUS_M = 0.05  # [m] the footstep's circle when the sole is not a box
ABSENT_TEXT = "stepping: not in this scene (no swing_foot attractor)"
OFF_TEXT = "stepping off"
REFUSED_ABSENT = "stepping: this scene has no stepping attractor (swing_foot)"


def _enabled_param() -> Param:
    return next(p for p in SwingFoot.params() if p.name == "enabled")


def stepping_view(attractors: tuple[AttractorView, ...]) -> AttractorView | None:
    """The stepping attractor among ``attractors`` (by its kind), or None."""
    return next((v for v in attractors if v.kind == SwingFoot.kind), None)


def readout(snap: Snapshot) -> str:
    """The readout's text (markdown) for the robot the board edits."""
    shown = edited(snap)
    view = stepping_view(shown.attractors)
    if view is None:
        return ABSENT_TEXT
    ov = shown.stepping
    if ov is None:
        return OFF_TEXT
    lines = [f"steps taken: {int(ov['steps'])}"]
    if ov["swing"] is not None and shown.status.ok:  # (a fall ends the step)
        lines.append(f"stepping: swing {ov['swing']}")
    return "  \n".join(lines)


def _circle(centre: np.ndarray, radius: float, n: int = 24) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])


class SoleOutlines:
    """A sole's outline on the floor: its box's bottom rectangle (half sizes from the model),
    turned by the sole's current heading, centred anywhere (the render thread; the model is
    read, never stepped)."""

    def __init__(self) -> None:
        self._model: Any = None
        self._soles: dict[str, tuple[int, np.ndarray, float, float] | None] = {}

    def set_model(self, model: Any) -> None:
        self._model, self._soles = model, {}

    def _sole(self, site: str) -> tuple[int, np.ndarray, float, float] | None:
        """(body id, geom rotation in the body (3 x 3), half length, half width) [m], or None
        when the site has no box foot."""
        if site in self._soles:
            return self._soles[site]
        found = None
        try:
            geom = self._model.geom(foot_geom(self._model, site))
            if int(geom.type[0]) == int(mujoco.mjtGeom.mjGEOM_BOX):
                rot = np.zeros(9)
                mujoco.mju_quat2Mat(rot, geom.quat)
                hx, hy = (float(x) for x in geom.size[:2])
                found = (int(geom.bodyid[0]), rot.reshape(3, 3), hx, hy)
        except (KeyError, ValueError, TypeError, AttributeError):
            found = None
        self._soles[site] = found
        return found

    def outline(self, site: str, centre_xy: np.ndarray, xquat: np.ndarray) -> np.ndarray:
        """The outline (k x 2, world x-y [m]) of sole ``site`` centred on ``centre_xy``, with
        the heading its foot has in ``xquat`` (the snapshot's body orientations); a circle
        of :data:`FOOTSTEP_RADIUS_M` for a foot that is not a box."""
        centre = np.asarray(centre_xy, dtype=float)[:2]
        sole = self._sole(site) if self._model is not None else None
        if sole is None or sole[0] >= len(xquat):
            return _circle(centre, FOOTSTEP_RADIUS_M)
        body, rot_geom, hx, hy = sole
        rot_body = np.zeros(9)
        mujoco.mju_quat2Mat(rot_body, np.asarray(xquat[body], dtype=float))
        x_axis = rot_body.reshape(3, 3) @ rot_geom[:, 0]
        yaw = math.atan2(x_axis[1], x_axis[0]) if np.linalg.norm(x_axis[:2]) > 1e-6 else 0.0
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return centre + local @ np.array([[c, s], [-s, c]])


class Stepping(View):
    """Stepping. Offers ``switch`` (the stepping attractor on or off) and ``text`` (its
    readout)."""

    name = "stepping"
    order = 41.0  # under the push controls, in their folder
    period_s = 0.045  # every other 40 Hz frame (20 Hz)

    switch: viser.GuiCheckboxHandle
    text: viser.GuiMarkdownHandle

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        with page.folder(STEPPING_FOLDER):
            self.switch = gui.add_checkbox(
                "stepping", False, disabled=True,
                hint="take a step when a push carries the capture point out of the region "
                "the feet in place recover (the swing_foot attractor of the robot the board "
                "edits)",
            )  # fmt: skip
            self.text = gui.add_markdown(ABSENT_TEXT)
        self.nodes = OverlayNodes(page.server, "/stepping")
        self.outlines = SoleOutlines()
        self._param = _enabled_param()
        self._name: str | None = None  # the attractor's name in this scene (None: absent)
        # a click's request: the switch shows the value in use again once a snapshot shows
        # the loop applied it (None: nothing on its way)
        self._ticket: Ticket | None = None
        self.footstep_drawn_at: float | None = None  # [s] sim time of the last drawn footstep
        page.sync.on_update(self.switch, self._switched)

    # --- the switch (viser's threads: check, queue, never wait) ---------------------------
    def _switched(self, raw: Any) -> None:
        name = self._name
        if name is None:
            self.page.notify("Value refused", REFUSED_ABSENT)
            self._revert(None)
            return
        refusal = gui_refusal(name, self._param, raw)
        ticket = None
        if refusal is None:
            ticket = self.page.commands.set_attractor(name, "enabled", bool(raw))
        if ticket is not None:
            self._ticket = ticket
            self.page.view(Board).show_enabled(name, bool(raw))
            return
        if refusal is not None:
            self.page.notify("Value refused", refusal)
        self._revert(name)

    def _revert(self, name: str | None) -> None:
        """Show the value in use again (the latest snapshot's, of the robot the board edits)."""
        view = edited(self.page.loop.snapshot()).attractor(name) if name else None
        on = bool(view.values["enabled"]) if view is not None else False
        self.page.sync.write(lambda: setattr(self.switch, "value", on))

    # --- the render thread ----------------------------------------------------------------
    def on_robot(self, robot: RobotInfo) -> None:
        self.outlines.set_model(robot.model)

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        view = stepping_view(attractors)
        self._name = view.name if view is not None else None
        self.switch.disabled = view is None
        self._ticket = None  # show the value in use from the next snapshot
        self.footstep_drawn_at = None
        self._hide()

    def observe(self, snap: Snapshot) -> None:
        view = stepping_view(edited(snap).attractors)
        on = bool(view.values["enabled"]) if view is not None else False
        # the value in use: after the scene, the board's switch, a scrub, the A/B switch
        if self._shows_in_use(snap) and self.switch.value is not on:
            self.page.sync.write(lambda: setattr(self.switch, "value", on))
        text = readout(snap)
        if self.text.content != text:
            self.text.content = text

    def _shows_in_use(self, snap: Snapshot) -> bool:
        """Whether ``snap`` shows the last click's outcome (the loop applied its request)."""
        ticket = self._ticket
        return ticket is None or ticket.shown_in(snap)

    def _hide(self) -> None:
        for n in ("capture_point", "region", "footstep"):
            self.nodes.hide(n)

    def draw(self, snap: Snapshot) -> None:
        shown = edited(snap)
        ov = shown.stepping
        if ov is None:
            self._hide()
            return
        xi = ov["capture_point"]
        point = None if xi is None else (float(xi[0]), float(xi[1]), CAPTURE_Z_M)
        self.nodes.set_point("capture_point", point, CAPTURE_COLOR, radius=CAPTURE_RADIUS_M)
        region = np.asarray(ov["region"], dtype=float).reshape(-1, 2)
        self.nodes.set_line_loop("region", _at(region, REGION_Z_M) if len(region) >= 3 else None,
                                 REGION_COLOR, thickness=0.005)  # fmt: skip
        step, site = ov["footstep"], ov["swing"]
        if step is None or site is None or not shown.status.ok:  # none planned, or it fell
            self.nodes.hide("footstep")
            return
        outline = self.outlines.outline(str(site), np.asarray(step), shown.xquat)
        self.nodes.set_line_loop("footstep", _at(outline, FOOTSTEP_Z_M), FOOTSTEP_COLOR,
                                 thickness=0.008)  # fmt: skip
        self.footstep_drawn_at = shown.sim_time
        self.page.updates["stepping_footstep"] += 1


def _at(xy: np.ndarray, z: float) -> np.ndarray:
    """k x 2 floor points lifted to height ``z`` [m] (k x 3)."""
    return np.column_stack([xy, np.full(len(xy), z)])
