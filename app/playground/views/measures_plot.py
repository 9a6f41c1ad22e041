"""Plots, the measures: the effort E (Eq. 4, / 100) and the momenta |M v|, |h_lin|, |h_ang|
over the last 10 s of sim time."""

from __future__ import annotations

from collections import deque

import numpy as np

from app.playground.views.base import View
from app.playground.views.joint_plot import PLOT_PERIOD_S, PLOTS_FOLDER
from wbmc.loop import AttractorView, Snapshot

KEYS = ("t", "effort", "momentum_joint", "momentum_linear", "momentum_angular")
WINDOW_S = 10.0  # [s] of sim time shown


class MeasuresPlot(View):
    name = "measures_plot"
    order = 61.0
    period_s = PLOT_PERIOD_S

    def build(self) -> None:
        with self.page.folder(PLOTS_FOLDER):
            self.plot = self.page.server.gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)),
                series=(
                    {"label": "t [s]"},
                    {"label": "E/100", "stroke": "#1f77b4"},
                    {"label": "|Mv|", "stroke": "#2ca02c"},
                    {"label": "|h_lin|", "stroke": "#d4a017"},
                    {"label": "|h_ang|", "stroke": "#ff7f0e"},
                ),
                title="effort and momenta (last 10 s)",
                scales={"x": {"time": False}},  # sim time [s], not a date
                aspect=1.6,
                order=100.0,
            )
        self.page.gui.measures_plot = self.plot
        self.rows: dict[str, deque[float]] = {k: deque(maxlen=400) for k in KEYS}

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        for rows in self.rows.values():
            rows.clear()

    def observe(self, snap: Snapshot) -> None:
        if snap.last is None or snap.overlay is None:
            return
        m = snap.last.measures
        row = (snap.sim_time, m.effort / 100.0, m.momentum_joint)
        row += (m.momentum_linear, m.momentum_angular)
        for key, value in zip(KEYS, row, strict=True):
            self.rows[key].append(value)

    def draw(self, snap: Snapshot) -> None:
        if len(self.rows["t"]) < 2:
            return
        t = np.array(self.rows["t"])
        keep = t >= t[-1] - WINDOW_S
        self.plot.data = tuple(np.array(self.rows[k])[keep] for k in KEYS)
