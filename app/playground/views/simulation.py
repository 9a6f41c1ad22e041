"""Simulation: the scene list (every file in ``scenes/``, the command line's own scene file
wherever it lies, and the last scenes loaded from the page, marked ``(uploaded)``),
*speed* (slow motion), Pause, Resume, Step 1 ms, Step 10 ms and Reset scene."""

from __future__ import annotations

from typing import Any

import viser
from wbmc.app.playground.views.base import View

from wbmc.loop import SPEED_RANGE, AttractorView, Snapshot


class Simulation(View):
    """The simulation controls. Offers ``scene`` (the scene list), ``speed``, the buttons
    ``pause``, ``resume``, ``step1`` (1 ms), ``step`` (10 ms) and ``reset``, and
    :meth:`load_scene`."""

    name = "simulation"
    order = 30.0

    scene: viser.GuiDropdownHandle[str]
    speed: viser.GuiSliderHandle[float]
    pause: viser.GuiButtonHandle
    resume: viser.GuiButtonHandle
    step1: viser.GuiButtonHandle
    step: viser.GuiButtonHandle
    reset: viser.GuiButtonHandle

    def build(self) -> None:
        gui, page, loop = self.page.server.gui, self.page, self.page.loop
        on = page.sync.on_update
        with page.folder("Simulation"):
            names = page.commands.scene_names()
            running = page.commands.scene_name
            self.scene = scene = gui.add_dropdown("scene", names, initial_value=running)
            on(scene, self.load_scene)
            lo, hi = SPEED_RANGE
            self.speed = speed = gui.add_slider(
                "speed [x real time]", lo, hi, 0.05, 1.0,
                marks=((lo, f"{lo:g}"), (0.25, "0.25"), (0.5, "0.5"), (hi, f"{hi:g}")),
                hint="slow motion: the control still runs every 1 ms of simulated time",
            )  # fmt: skip
            on(speed, self.set_speed)
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.resume = gui.add_button("Resume", icon=viser.Icon.PLAYER_PLAY)
            self.step1 = gui.add_button("Step 1 ms", icon=viser.Icon.PLAYER_TRACK_NEXT)
            self.step = gui.add_button("Step 10 ms", icon=viser.Icon.PLAYER_SKIP_FORWARD)
            self.reset = gui.add_button("Reset scene", icon=viser.Icon.REFRESH, color="red")
        self.pause.on_click(lambda _: loop.pause())
        self.resume.on_click(lambda _: loop.resume())
        self.step1.on_click(lambda _: loop.step_once(1))
        self.step.on_click(lambda _: loop.step_once(10))
        self.reset.on_click(lambda _: loop.reset())

    def load_scene(self, name: str) -> bool:
        """Switch to scene ``name``; a refused one shows the scene still running again."""
        if self.page.commands.load_scene(name):
            return True
        running = self.page.commands.scene_name
        self.page.sync.write(lambda: setattr(self.scene, "value", running))
        return False

    def set_speed(self, value: Any) -> None:
        if not self.page.commands.set_speed(value):
            speed = self.page.loop.snapshot().speed
            self.page.sync.write(lambda: setattr(self.speed, "value", speed))

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        """Show the scene running, with the scenes loaded from the page in the list."""
        running = self.page.commands.scene_name
        names = tuple(self.page.commands.scene_names())
        scene = self.scene
        if tuple(scene.options) != names:
            self.page.sync.write(lambda: setattr(scene, "options", names))
        if scene.value != running:
            self.page.sync.write(lambda: setattr(scene, "value", running))
