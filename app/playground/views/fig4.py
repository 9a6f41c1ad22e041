"""Plots, Fig. 4 live (the 1-link robot only): MinEff's torque of the ``gradient`` and the
``effort_direction`` readings against the link angle (normalised, :mod:`wbmc.app.fig4`), with the
angle now marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from wbmc.app.fig4 import ONE_LINK_XML, fig4_data
from wbmc.app.playground.page import RobotInfo
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.joint_plot import PLOT_PERIOD_S, PLOTS_FOLDER

from wbmc.loop import Snapshot


class Fig4(View):
    name = "fig4"
    order = 63.0
    period_s = PLOT_PERIOD_S

    def build(self) -> None:
        self.plot = None
        self._data: dict[str, np.ndarray] = {}

    def on_robot(self, robot: RobotInfo) -> None:
        if self.plot is not None:
            self.plot.remove()
            self.plot = None
        if Path(robot.path).resolve() != ONE_LINK_XML.resolve():
            return
        self._data = {k: np.array(v) for k, v in fig4_data(361).items()}
        d = self._data
        with self.page.folder(PLOTS_FOLDER):
            self.plot = self.page.server.gui.add_uplot(
                data=(d["theta_rad"], d["tau_gradient"], d["tau_effort_direction"],
                      np.full_like(d["theta_rad"], np.nan)),
                series=(
                    {"label": "q [rad]"},
                    {"label": "gradient", "stroke": "#1f77b4"},
                    {"label": "effort_direction", "stroke": "#d62728"},
                    {"label": "now", "stroke": "#000000", "width": 0,
                     "points": {"show": True, "size": 9, "fill": "#000000"}},
                ),
                title="Fig. 4: MinEff's torque (normalised) against the link angle",
                scales={"x": {"time": False}},
                aspect=1.4,
                order=60.0,
            )  # fmt: skip

    def draw(self, snap: Snapshot) -> None:
        if self.plot is None or snap.last is None or not len(snap.last.q_joints):
            return
        theta = self._data["theta_rad"]
        q = float((snap.last.q_joints[0] + np.pi) % (2 * np.pi) - np.pi)
        i = int(np.argmin(np.abs(theta - q)))
        marker = np.full_like(theta, np.nan)
        marker[i] = self._data["tau_gradient"][i]
        self.plot.data = (theta, self._data["tau_gradient"],
                          self._data["tau_effort_direction"], marker)  # fmt: skip
        self.page.updates["fig4"] += 1
