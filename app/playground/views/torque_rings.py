"""Torque view, the rings: a ring at each joint, in the plane the joint turns in and beside its
limb; the arc's length is the torque (a full turn = :data:`RING_FULL_TURN_NM`), the arrowhead
its sense. Shows the total, GC, one attractor's weighted torque, or *dominant*: each joint in
the colour of the attractor with the largest weighted torque there, with a legend."""

from __future__ import annotations

import html
from typing import Any

import numpy as np
import viser
from wbmc.app.playground.board import row_name
from wbmc.app.playground.page import RobotInfo
from wbmc.app.playground.panels import guard
from wbmc.app.playground.plots import group_color, group_label
from wbmc.app.playground.torque_view import TorqueView, dominant, hex_to_rgb, torque_arcs
from wbmc.app.playground.views.base import View

from wbmc.loop import AttractorView, Snapshot

TORQUE_FOLDER = "Torque view"
TORQUE_MODES = ("off", "total", "GC", "dominant")  # and each attractor, per scene
RING_FULL_TURN_NM = 20.0  # [N m] a torque ring's full turn
RING_RADIUS_M = 0.085  # [m] (outside the limbs, ~0.04 m thick)
RING_OFFSET_M = 0.06  # [m] along the joint axis, out of the limb (the ring stays in a plane of
# the joint's rotation)


class TorqueRings(View):
    """The torque rings. Offers ``mode`` (what the rings show) and ``legend``."""

    name = "torque_rings"
    order = 50.0
    period_s = 0.045  # every other 40 Hz frame (20 Hz)

    mode: viser.GuiDropdownHandle[str]
    legend: viser.GuiHtmlHandle

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        with page.folder(TORQUE_FOLDER):
            self.mode = gui.add_dropdown(
                "torque on the body", TORQUE_MODES, initial_value="dominant",
                hint="a ring at each joint: its size and arrow show the torque; 'dominant' "
                "colours each joint by the attractor acting most there",
            )  # fmt: skip
            self.legend = gui.add_html("", order=self.mode.order + 0.5)
        guard(page, self.mode, "torque on the body")
        self.torque_view = TorqueView(page.server, thickness=0.011, arrow_thickness=0.012)
        self._views: tuple[AttractorView, ...] = ()
        self._mode_keys: dict[str, str] = {}
        self.joint_ids = np.zeros(0, dtype=int)

        @self.mode.on_update
        def _(_event: Any) -> None:
            self.page.redraw(self)  # now, with the new legend

    def on_robot(self, robot: RobotInfo) -> None:
        self.joint_ids = np.array([robot.model.joint(n).id for n in robot.joint_names])

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        if not changed:
            return
        self._views = attractors
        labels = {row_name(v): v.name for v in attractors}
        self._mode_keys = {"total": "total", "GC": "gc", "dominant": "dominant", **labels}
        modes = ("off", "total", "GC", *labels, "dominant")
        mode = self.mode.value if self.mode.value in modes else "dominant"
        self.mode.options = modes
        self.mode.value = mode
        self.page.redraw(self)

    def draw(self, snap: Snapshot) -> None:
        last, mode = snap.last, self.mode.value
        key = self._mode_keys.get(mode)
        if last is None or key is None or not len(snap.joint_anchor):
            self.torque_view.hide_arcs()
            self.legend.content = ""
            return
        by_name = {v.name: v for v in self._views}
        names = [v.name for v in self._views if v.name in last.tau_attractors]
        if key == "dominant":
            winner = dominant(last.tau_attractors, names)
            tau = np.array(
                [last.tau_attractors[names[w]][j] if w >= 0 else 0.0 for j, w in enumerate(winner)]
            )
            palette = np.array(
                [hex_to_rgb(group_color(by_name[n], n)) for n in names] or [[0, 0, 0]]
            )
            colors = palette[np.maximum(winner, 0)]
            chips = "".join(
                f'<span style="color:{group_color(by_name[n], n)}">&#9632;</span> '
                f"{html.escape(group_label(by_name[n], n))} &nbsp;"
                for n in names
            )
            legend = f"each joint in the colour of the attractor acting most there:<br>{chips}"
        else:
            if key == "total":
                tau, color, what = last.tau_total, "#444444", "the total torque (Eq. 1)"
            elif key == "gc":
                tau, color, what = last.tau_gc, "#000000", "gravity compensation"
            else:
                tau = last.tau_attractors.get(key, np.zeros_like(last.tau_gc))
                color = group_color(by_name.get(key), key)
                what = f"{html.escape(mode)}'s weighted torque"
            colors = np.tile(np.array(hex_to_rgb(color)), (len(tau), 1))
            legend = f'<span style="color:{color}">&#9632;</span> {what}'
        if len(self.joint_ids) != len(tau):  # a robot switch in between: the next draw
            return
        axes = snap.joint_axis[self.joint_ids]
        anchors = snap.joint_anchor[self.joint_ids]
        if snap.overlay is not None:  # each ring beside its limb, on the side away from the CoM
            side = np.einsum("ij,ij->i", anchors - snap.overlay.com_world, axes)
            anchors = anchors + (np.where(side < -0.01, -1.0, 1.0) * RING_OFFSET_M)[:, None] * axes
        segments, joint = torque_arcs(
            anchors, axes, np.asarray(tau), tau_full_circle=RING_FULL_TURN_NM, radius=RING_RADIUS_M
        )
        self.torque_view.draw(segments, colors[joint].astype(np.uint8))
        self.page.updates["rings"] += 1
        content = (
            f'<div style="font-size:0.75em">{legend}<br>a full turn = {RING_FULL_TURN_NM:g} N m; '
            "the arrow shows the sense (right-hand rule)</div>"
        )
        if self.legend.content != content:
            self.legend.content = content
