"""Plots, the joint: the chosen joint's torque contributions over the last 10 s, every attractor,
GC and the total in their colours (the paper's Fig. 5a for any joint). Choose the joint in the
list, or click the robot with *clicking the robot: plots its joint*.

While the timeline shows the past the plot keeps its samples and draws a cursor at
the moment shown, its 10 s window around it. While comparing, robot B's total torque and GC are
drawn dashed beside A's (the same N m axis, so the effect of B's settings on the torque reads
directly against A's; GC shows how differently B's posture is loaded), and a second small plot
shows the joint's angle of A (solid) and B (dashed): the angle, in rad, would need its own axis
in the torque plot, and it is where B falling behind A shows first.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser
from wbmc.app.playground.page import RobotInfo
from wbmc.app.playground.panels import guard
from wbmc.app.playground.plots import (
    B_COLORS,
    B_DASH,
    B_GROUPS,
    CURSOR_SERIES,
    EXTRA_LABELS,
    PlotPool,
    TorqueHistory,
    group_color,
    group_label,
    with_cursor,
)
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.push import CLICK_MODES, Push
from wbmc.app.viser_internals import set_uplot_data

from wbmc.loop import AttractorView, Snapshot

PLOTS_FOLDER = "Plots"
PLOT_PERIOD_S = 0.045  # [s] the in-page plots and bars: every other 40 Hz frame (20 Hz)
ANGLE_TITLE = "joint angle [rad], A and B"


def cursor_time(snap: Snapshot) -> float | None:
    """The sim time [s] of the moment the timeline shows, or None while live."""
    if not snap.in_past:
        return None
    return float(snap.last.time) if snap.last is not None else float(snap.sim_time)


def b_series(label: str, color: str) -> dict[str, Any]:
    """A uPlot series of robot B: labelled "B: ...", dashed."""
    return {"label": f"B: {label}", "stroke": color, "dash": B_DASH, "width": 1.5}


class JointPlot(View):
    """The joint's torque plot. Offers ``joint`` (the joint list), ``plot`` (the torque plot
    shown) and ``angle_plot`` (the angle plot shown while comparing, else None)."""

    name = "joint_plot"
    order = 60.0
    period_s = PLOT_PERIOD_S

    joint: viser.GuiDropdownHandle[str]
    plot: viser.GuiUplotHandle | None  # (None until the first reset)
    angle_plot: viser.GuiUplotHandle | None

    def build(self) -> None:
        page = self.page
        names = page.robot.joint_names
        with page.folder(PLOTS_FOLDER):
            self.joint = page.server.gui.add_dropdown(
                "joint", names, initial_value=page.robot.studied_joint,
                hint="its torque contributions below; or click the robot with "
                "'clicking the robot: plots its joint'",
            )  # fmt: skip
        guard(page, self.joint, "joint")
        self.history = TorqueHistory()
        self.torques = PlotPool(self._make_torque_plot)  # by (comparing, cursor shown)
        self.angles = PlotPool(self._make_angle_plot)  # by cursor shown; while comparing
        self.plot = None  # the torque plot shown
        self.angle_plot = None  # the angle plot shown (comparing), else None
        self._by_name: dict[str, AttractorView] = {}
        self._sent: tuple = ()  # what the plots show (no resend of the same)
        self._selected_body: str | None = None
        self.body_joint: dict[str, str] = {}

    def on_robot(self, robot: RobotInfo) -> None:
        """The robot's joints: the joint list and the body -> joint map of clicks."""
        model, names = robot.model, robot.joint_names
        index = set(names)
        self.body_joint = {}  # body -> the hinge that turns it
        for b in range(model.nbody):
            j = int(model.body_jntadr[b])
            if j >= 0 and model.jnt_type[j] == 3 and model.joint(j).name in index:
                self.body_joint[model.body(b).name] = model.joint(j).name
        if tuple(self.joint.options) != names:
            self.joint.options = names
            if self.joint.value not in names:
                self.joint.value = robot.studied_joint
        self.history.clear()

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        if not changed:
            return
        self.history.set_groups([v.name for v in attractors])
        self._by_name = {v.name: v for v in attractors}
        self.torques.clear()  # other series: other plots
        self.plot = self.torques.show((False, False))
        self._sent = ()

    def title(self, joint: str, comparing: bool) -> str:
        both = ", A (solid) and B (dashed)" if comparing else ""
        return f"{joint}: torque contributions [N m] (last 10 s){both}"

    def _make_torque_plot(self, key: Any) -> Any:
        """The torque plot for ``key`` = (comparing, cursor shown): every group, B's total and
        GC (comparing), the cursor."""
        comparing, cursor = key
        series: list[dict[str, Any]] = [{"label": "t [s]"}] + [
            {
                "label": group_label(self._by_name.get(g), g),
                "stroke": group_color(self._by_name.get(g), g),
            }
            for g in self.history.groups
        ]
        if comparing:
            series += [b_series(EXTRA_LABELS[g], B_COLORS[g]) for g in B_GROUPS]
        if cursor:
            series.append(dict(CURSOR_SERIES))
        return self._add_plot(series, self.title(self.joint.value, comparing), 1.4, 50.0)

    def _make_angle_plot(self, key: Any) -> Any:
        """The joint angle of A and B (``key``: cursor shown)."""
        series = [{"label": "t [s]"}, {"label": "A: angle", "stroke": "#1f77b4"}]
        series.append(b_series("angle", "#7fb2e5"))
        if key:
            series.append(dict(CURSOR_SERIES))
        return self._add_plot(series, f"{self.joint.value}: {ANGLE_TITLE}", 2.4, 50.5)

    def _add_plot(
        self, series: list[dict[str, Any]], title: str, aspect: float, order: float
    ) -> Any:
        with self.page.folder(PLOTS_FOLDER):
            return self.page.server.gui.add_uplot(
                data=tuple(np.zeros(2) for _ in series),
                series=tuple(series),
                title=title,
                scales={"x": {"time": False}},  # sim time [s], not a date
                aspect=aspect,
                order=order,
            )

    def on_click(self, body: str, ray_direction: np.ndarray) -> None:
        """*plots its joint* mode: show the joint that turns ``body`` (the render thread
        applies it)."""
        if self.page.view(Push).click.value == CLICK_MODES[1]:
            self._selected_body = body

    def observe(self, snap: Snapshot) -> None:
        body, self._selected_body = self._selected_body, None
        if body is not None and body in self.body_joint:
            self.joint.value = self.body_joint[body]
        self.history.append(snap)

    def draw(self, snap: Snapshot) -> None:
        if self.plot is None:
            return
        comparing, cursor = snap.b is not None, cursor_time(snap)
        shown = cursor is not None
        self.plot = plot = self.torques.show((comparing, shown))
        angle = self.angles.show(shown) if comparing else None
        if not comparing:
            self.angles.hide()
        self.angle_plot = angle
        joint = self.joint.value
        for handle, title in (
            (plot, self.title(joint, comparing)),
            (angle, f"{joint}: {ANGLE_TITLE}"),
        ):
            if handle is not None and handle.title != title:
                handle.title = title
        names = self.page.robot.joint_names
        if len(self.history) < 2 or joint not in names:
            return
        sent = (joint, len(self.history), self.history.newest, cursor, id(plot), id(angle))
        if sent == self._sent:
            return  # paused: the same data again
        self._sent = sent
        i = names.index(joint)
        data = self.history.series(i, with_b=comparing, center=cursor)
        set_uplot_data(plot, data if cursor is None else with_cursor(data, cursor))
        if angle is not None:
            q = self.history.angles(i, center=cursor)
            set_uplot_data(angle, q if cursor is None else with_cursor(q, cursor))
        self.page.updates["joint_plot"] += 1
