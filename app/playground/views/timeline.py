"""Timeline: a slider over the moments the loop keeps (``snap.history_span``, the last
60 s of sim time). Dragging it pauses and shows that moment (robot, torques, contacts, overlays,
the status line and a cursor on the plots); *Resume from here* steps on from it, a branch with
the settings now on the board (a change made meanwhile waits for it, the newer moments kept
until then). While the robot runs the slider follows the sim time and its
range follows the kept span (written at most :data:`TIMELINE_PERIOD_S` apart)."""

from __future__ import annotations

import math
from typing import Any

import viser
from wbmc.app.playground.views.base import View

from wbmc.history import HISTORY_S
from wbmc.loop import AttractorView, Snapshot, Ticket

TIMELINE_LABEL = "timeline [s]"
RESUME_LABEL = "Resume from here"
TIMELINE_STEP_S = 0.01  # [s] the slider's step (the history keeps a moment every 10 ticks)
TIMELINE_PERIOD_S = 0.25  # [s] wall time between two writes of the range and value (4 Hz)
PENDING_TEXT = (  # a change made while the past is on show
    f"**changed settings wait**: {RESUME_LABEL} (or Resume, Step) branches with them; "
    "moving the timeline drops them"
)


def slider_range(span: tuple[float, float]) -> tuple[float, float]:
    """The slider's (min, max) [s] for a kept span: on the step's grid, inside the span, at
    least one step wide."""
    t0, t1 = span
    lo = round(math.ceil(t0 / TIMELINE_STEP_S - 1e-6) * TIMELINE_STEP_S, 2)
    hi = round(math.floor(t1 / TIMELINE_STEP_S + 1e-6) * TIMELINE_STEP_S, 2)
    return lo, max(hi, round(lo + TIMELINE_STEP_S, 2))


def readout(snap: Snapshot) -> str:
    """What the timeline shows: the moment on show, the span kept and its memory."""
    t0, t1 = snap.history_span
    mb = snap.history_bytes / 1e6
    both = ", A and B" if snap.b is not None else ""
    if snap.in_past and snap.settings_pending:
        return (
            f"showing t = {snap.sim_time:.3f} s (kept: {t0:.2f}-{t1:.2f} s, {mb:.1f} MB{both}); "
            f"{PENDING_TEXT}"
        )
    if snap.in_past:
        return (
            f"showing t = {snap.sim_time:.3f} s (kept: {t0:.2f}-{t1:.2f} s, {mb:.1f} MB{both}); "
            f"{RESUME_LABEL} branches with the settings now on the board"
        )
    return f"live: t = {snap.sim_time:.3f} s; kept {t0:.2f}-{t1:.2f} s ({mb:.1f} MB{both})"


def timeline_refusal(value: Any, span: tuple[float, float]) -> str | None:
    """None if ``value`` is a time [s] the timeline can show (within the kept span, give or
    take a step), else what is wrong."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return f"must be a finite number of seconds, got {value!r}"
    t0, t1 = span
    if not (t0 - TIMELINE_STEP_S <= value <= t1 + TIMELINE_STEP_S):
        return f"{value:g} s is outside the kept history, {t0:.2f}-{t1:.2f} s"
    return None


class Timeline(View):
    """The timeline. Offers ``slider``, ``resume`` (Resume from here) and ``readout``."""

    name = "timeline"
    order = 31.0  # right after the simulation controls
    period_s = TIMELINE_PERIOD_S

    slider: viser.GuiSliderHandle[float]
    resume: viser.GuiButtonHandle
    readout: viser.GuiMarkdownHandle

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        with page.folder("Timeline"):
            self.slider = gui.add_slider(
                TIMELINE_LABEL, 0.0, TIMELINE_STEP_S, TIMELINE_STEP_S, 0.0,
                hint=f"the kept history (the last {HISTORY_S:g} s): drag to rewind, which "
                "pauses and shows that moment; Resume from here steps on from it (a branch)",
            )  # fmt: skip
            self.resume = gui.add_button(
                RESUME_LABEL, icon=viser.Icon.PLAYER_PLAY, disabled=True,
                hint="step on from the moment shown, with the settings now on the board",
            )  # fmt: skip
            self.readout = gui.add_markdown("live")
        page.sync.on_update(self.slider, self.scrub)
        self.resume.on_click(lambda _: self.resume_here())
        self._pending: Ticket | None = None  # the scrub asked for, until a snapshot shows it

    def scrub(self, value: Any) -> bool:
        """A browser moved the slider: show that moment (checked first: a value that is not
        a time within the kept span gets a notice, and the slider shows the moment on show
        again)."""
        snap = self.page.loop.snapshot()
        problem = timeline_refusal(value, snap.history_span)
        if problem is not None:
            self._pending = None
            self._write_value(snap.sim_time)
            self.page.commands.notify("Timeline refused", f"{TIMELINE_LABEL}: {problem}")
            return False
        self._pending = self.page.loop.scrub(float(value))
        self.page.redraw(self)
        return True

    def resume_here(self) -> bool:
        """Step on from the moment shown (a branch); nothing when the present is on show."""
        if not self.page.loop.snapshot().in_past:
            return False
        self._pending = None
        self.page.loop.resume()
        self.page.redraw(self)
        return True

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        self._pending = None

    def draw(self, snap: Snapshot) -> None:
        lo, hi = slider_range(snap.history_span)
        slider = self.slider

        def write_range() -> None:
            if slider.min != lo:
                slider.min = lo
            if slider.max != hi:
                slider.max = hi

        self.page.sync.write(write_range)
        if not self._waiting(snap):
            self._write_value(snap.sim_time)
        if self.resume.disabled == snap.in_past:
            self.resume.disabled = not snap.in_past
        text = readout(snap)
        if self.readout.content != text:
            self.readout.content = text

    def _waiting(self, snap: Snapshot) -> bool:
        """Whether the scrub asked for is not shown yet: ``snap`` was published before the
        loop applied it (the slider is left where the user put it meanwhile)."""
        ticket = self._pending
        return ticket is not None and not ticket.shown_in(snap)

    def _write_value(self, t: float) -> None:
        """Show sim time ``t`` [s] on the slider (on its grid and range; callbacks skip)."""
        slider = self.slider
        value = min(max(round(t, 2), slider.min), slider.max)
        if not abs(slider.value - value) <= TIMELINE_STEP_S / 2:  # (a refused NaN too)
            self.page.sync.write(lambda: setattr(slider, "value", value))

    def status_lines(self) -> list[str]:
        snap = self.page.loop.snapshot()
        if not snap.in_past:
            return []
        waiting = ", changed settings wait for the branch" if snap.settings_pending else ""
        return [f"rewound to t = {snap.sim_time:.3f} s (paused{waiting})"]
