"""Plots, the measures: the effort E (Eq. 4, / 100) and the momenta |M v|, |h_lin|, |h_ang|
over the last 10 s of sim time; while comparing, robot B's effort dashed beside A's.

Like the joint plot, it keeps its samples while the timeline shows the past and draws a cursor
at the moment shown; stepping on from there drops the samples after it (a branch)."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser
from wbmc.app.playground.plots import CURSOR_SERIES, PlotPool, TimedRows, plot_window, with_cursor
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.joint_plot import PLOT_PERIOD_S, PLOTS_FOLDER, b_series, cursor_time
from wbmc.app.viser_internals import set_uplot_data

from wbmc.loop import AttractorView, Snapshot

SERIES = (
    {"label": "t [s]"},
    {"label": "E/100", "stroke": "#1f77b4"},
    {"label": "|Mv|", "stroke": "#2ca02c"},
    {"label": "|h_lin|", "stroke": "#d4a017"},
    {"label": "|h_ang|", "stroke": "#ff7f0e"},
)
B_EFFORT_COLOR = "#7fb2e5"  # A's effort blue, lighter


class MeasuresPlot(View):
    """The measures plot. Offers ``plot``, the plot shown."""

    name = "measures_plot"
    order = 61.0
    period_s = PLOT_PERIOD_S

    plot: viser.GuiUplotHandle

    def build(self) -> None:
        self.history = TimedRows(maxlen=400)  # rows: E/100, |Mv|, |h_lin|, |h_ang|, B's E/100
        self.plots = PlotPool(self._make_plot)  # by (comparing, cursor shown)
        self.plot = self.plots.show((False, False))
        self._sent: tuple = ()

    def _make_plot(self, key: Any) -> Any:
        """The plot for ``key`` = (comparing, cursor shown)."""
        comparing, cursor = key
        series: list[dict[str, Any]] = [dict(s) for s in SERIES]
        if comparing:
            series.append(b_series("E/100", B_EFFORT_COLOR))
        if cursor:
            series.append(dict(CURSOR_SERIES))
        both = ", A (solid) and B (dashed)" if comparing else ""
        with self.page.folder(PLOTS_FOLDER):
            return self.page.server.gui.add_uplot(
                data=tuple(np.zeros(2) for _ in series),
                series=tuple(series),
                title=f"effort and momenta (last 10 s){both}",
                scales={"x": {"time": False}},  # sim time [s], not a date
                aspect=1.6,
                order=100.0,
            )

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        self.history.clear()

    def observe(self, snap: Snapshot) -> None:
        if snap.last is None or snap.overlay is None:
            return
        if not self.history.admit(snap.last.time, snap.in_past):
            return
        m = snap.last.measures
        b = snap.b.last if snap.b is not None else None
        if b is None or b.time != snap.last.time:
            b = snap.last  # no B: A's (B is a copy of A sharing its past; uPlot needs no NaN)
        effort_b = b.measures.effort / 100.0
        row = (m.effort / 100.0, m.momentum_joint, m.momentum_linear, m.momentum_angular)
        self.history.add(snap.last.time, (*row, effort_b))

    def draw(self, snap: Snapshot) -> None:
        comparing, cursor = snap.b is not None, cursor_time(snap)
        self.plot = self.plots.show((comparing, cursor is not None))
        if len(self.history) < 2:
            return
        sent = (len(self.history), self.history.newest, cursor, id(self.plot))
        if sent == self._sent:
            return  # paused: the same data again
        self._sent = sent
        t = self.history.times()
        keep = plot_window(t, cursor)
        rows = np.array(self.history.rows())[keep]
        columns = rows.shape[1] if comparing else rows.shape[1] - 1
        data = (t[keep], *(rows[:, c] for c in range(columns)))
        set_uplot_data(self.plot, data if cursor is None else with_cursor(data, cursor))
        self.page.updates["measures_plot"] += 1
