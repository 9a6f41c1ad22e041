"""Plots, the projection of one attractor: per joint its request ``w S f`` (light bar) beside
the torque ``w P f`` it becomes (dark bar), and the base part of ``f`` no motor applies: what
keeping the feet planted changes (Eq. 3). Its data is computed in the loop thread
(:class:`ProjectionProducer`)."""

from __future__ import annotations

from typing import Any

import viser
from wbmc.app.playground.panels import guard
from wbmc.app.playground.plots import group_color, group_label, projection_svg
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.joint_plot import PLOT_PERIOD_S, PLOTS_FOLDER

from wbmc.loop import AttractorView, Producer, Snapshot
from wbmc.sim import Simulation, StepResult
from wbmc.teaching import ProjectionView, projection_view

PRODUCER = "projection"


class ProjectionProducer:
    """In the loop thread: the :class:`~wbmc.teaching.ProjectionView` of the attractor named
    ``of`` (a Python state and the attractor's force, ~0.3 ms), every ``period_s``."""

    period_s = 0.03  # [s] of wall time

    def __init__(self, of: str) -> None:
        self.of = of

    def __call__(self, sim: Simulation, last: StepResult | None) -> ProjectionView | None:
        if last is None:
            return None
        found = [a for a in sim.attractors if a.name == self.of]
        tau = last.out.tau_attractors.get(self.of) if found else None
        if tau is None:
            return None
        return projection_view(last.state, found[0], tau, last.state.time)


class Projection(View):
    """The projection bars. Offers ``of`` (which attractor) and ``bars`` (the drawing)."""

    name = "projection"
    order = 62.0
    period_s = PLOT_PERIOD_S

    of: viser.GuiDropdownHandle[str]
    bars: viser.GuiHtmlHandle

    def build(self) -> None:
        gui = self.page.server.gui
        with self.page.folder(PLOTS_FOLDER):
            self.of = gui.add_dropdown(
                "projection of", ("none",), initial_value="none", order=101.0,
                hint="an attractor's request f beside the torque P f it becomes",
            )  # fmt: skip
            self.bars = gui.add_html("", order=102.0)
        guard(self.page, self.of, "projection of")
        self._names: set[str] = set()

        @self.of.on_update
        def _(_event: Any) -> None:
            self._ask(self.of.value)

    def _ask(self, name: str) -> None:
        producer: Producer | None = ProjectionProducer(name) if name in self._names else None
        self.page.loop.set_producer(PRODUCER, producer)

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        if not changed:  # a reset clears the producer's last output, not the choice
            return
        self._names = {v.name for v in attractors}
        self.of.options = ("none", *(v.name for v in attractors))
        self.of.value = "none"
        self._ask("none")

    def draw(self, snap: Snapshot) -> None:
        view = snap.extra.get(PRODUCER)
        name = self.of.value
        if not isinstance(view, ProjectionView) or view.name != name:
            content = "" if name == "none" else "<i>waiting for the next tick ...</i>"
        else:
            v = snap.attractor(name)
            content = projection_svg(
                view, self.page.robot.joint_names, group_color(v, name), group_label(v, name)
            )
        if self.bars.content != content:
            self.bars.content = content
            self.page.updates["projection"] += 1
