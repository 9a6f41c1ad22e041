"""Plots, the joint: the chosen joint's torque contributions over the last 10 s, every attractor,
GC and the total in their colours (the paper's Fig. 5a for any joint). Choose the joint in the
list, or click the robot with *clicking the robot: plots its joint*."""

from __future__ import annotations

import numpy as np

from app.playground.page import RobotInfo
from app.playground.panels import guard
from app.playground.plots import TorqueHistory, group_color, group_label
from app.playground.views.base import View
from app.playground.views.push import CLICK_MODES
from wbmc.loop import AttractorView, Snapshot

PLOTS_FOLDER = "Plots"
PLOT_PERIOD_S = 0.045  # [s] the in-page plots and bars: every other 40 Hz frame (20 Hz)


class JointPlot(View):
    name = "joint_plot"
    order = 60.0
    period_s = PLOT_PERIOD_S

    def build(self) -> None:
        page = self.page
        names = page.robot.joint_names
        with page.folder(PLOTS_FOLDER):
            self.joint = page.server.gui.add_dropdown(
                "joint", names, initial_value=page.robot.studied_joint,
                hint="its torque contributions below; or click the robot with "
                "'clicking the robot: plots its joint'",
            )  # fmt: skip
        page.gui.joint = self.joint
        guard(page, self.joint, "joint")
        self.history = TorqueHistory()
        self.plot = None
        self._plot_joint = ""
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
        if self.plot is not None:
            self.plot.remove()
        by_name = {v.name: v for v in attractors}
        series = [{"label": "t [s]"}] + [
            {"label": group_label(by_name.get(g), g), "stroke": group_color(by_name.get(g), g)}
            for g in self.history.groups
        ]
        with self.page.folder(PLOTS_FOLDER):
            self.plot = self.page.server.gui.add_uplot(
                data=tuple(np.zeros(2) for _ in series),
                series=tuple(series),
                title=f"{self.joint.value}: torque contributions [N m] (last 10 s)",
                scales={"x": {"time": False}},  # sim time [s], not a date
                aspect=1.4,
                order=50.0,
            )
        self._plot_joint = self.joint.value

    def on_click(self, body: str, ray_direction: np.ndarray) -> None:
        """*plots its joint* mode: show the joint that turns ``body`` (the render thread
        applies it)."""
        if self.page.gui.click.value == CLICK_MODES[1]:
            self._selected_body = body

    def observe(self, snap: Snapshot) -> None:
        body, self._selected_body = self._selected_body, None
        if body is not None and body in self.body_joint:
            self.joint.value = self.body_joint[body]
        self.history.append(snap)

    def draw(self, snap: Snapshot) -> None:
        if self.plot is None:
            return
        joint = self.joint.value
        if joint != self._plot_joint:
            self._plot_joint = joint
            self.plot.title = f"{joint}: torque contributions [N m] (last 10 s)"
        names = self.page.robot.joint_names
        if len(self.history) >= 2 and joint in names:
            self.plot.data = self.history.series(names.index(joint))
            self.page.updates["joint_plot"] += 1
