"""Push the torso: force [N] and duration [s] sliders, eight direction buttons, and what a click
on the robot does (pushes the clicked link horizontally away from the viewer, plots its joint,
or nothing)."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser
from wbmc.app.playground.commands import PUSH_DIRECTIONS, in_range
from wbmc.app.playground.panels import guard
from wbmc.app.playground.views.base import View

CLICK_MODES = ("pushes the link", "plots its joint", "nothing")


class Push(View):
    """Push the torso. Offers its controls: ``mag`` [N], ``dur`` [s], ``buttons`` (the
    directions) and ``click`` (what a click on the robot does, one of :data:`CLICK_MODES`)."""

    name = "push"
    order = 40.0

    mag: viser.GuiSliderHandle[float]
    dur: viser.GuiSliderHandle[float]
    buttons: viser.GuiButtonGroupHandle
    click: viser.GuiDropdownHandle[str]

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        with page.folder("Push the torso"):
            self.mag = mag = gui.add_slider("force [N]", 0.0, 200.0, 1.0, 40.0)
            self.dur = dur = gui.add_slider("duration [s]", 0.01, 1.0, 0.01, 0.1)
            self.buttons = buttons = gui.add_button_group("push", tuple(PUSH_DIRECTIONS))
            buttons.on_click(lambda _: self.on_button(buttons.value))
            self.click = click = gui.add_dropdown(
                "clicking the robot", CLICK_MODES, initial_value=CLICK_MODES[0]
            )
        for handle, label in ((mag, "force [N]"), (dur, "duration [s]"), (click, "clicking")):
            guard(page, handle, label)

    def settings(self) -> tuple[float, float] | None:
        """The sliders' force [N] and duration [s], if within what the sliders offer (a raw
        client can send any value); else a notice and None."""
        out = []
        for handle in (self.mag, self.dur):
            problem = in_range(handle.value, handle.min, handle.max)
            if problem is not None:
                self.page.notify("Push refused", f"{handle.label}: {problem}")
                return None
            out.append(float(handle.value))
        return out[0], out[1]

    def on_button(self, label: Any) -> None:
        if label not in PUSH_DIRECTIONS:
            self.page.notify(
                "Push refused", f"direction {label!r} is not one of {list(PUSH_DIRECTIONS)}"
            )
            return
        settings = self.settings()
        if settings is not None:
            self.page.commands.push(PUSH_DIRECTIONS[label], *settings)

    def on_click(self, body: str, ray_direction: np.ndarray) -> None:
        """A click on the robot in *pushes the link* mode: push ``body`` horizontally away
        from the viewer."""
        if self.click.value != CLICK_MODES[0]:
            return
        settings = self.settings()
        if settings is None:
            return
        d = np.array(ray_direction, dtype=float)
        d[2] = 0.0
        self.page.commands.push_body(body, d, *settings)
