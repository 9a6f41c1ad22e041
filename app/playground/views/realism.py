"""Realism: the real world put back knob by knob, on the robot the board edits.

One slider per knob of :class:`~wbmc.realism.RealismSettings` (0: off, the ideal simulation):
the actuator and sensor knobs act from the next tick, the model errors (mass, CoM, payload)
at the next *Reset scene*. In a comparison, put them on robot B only to see what they cost.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import viser
from wbmc.app.playground.board import edited
from wbmc.app.playground.panels import offered
from wbmc.app.playground.views.base import View

from wbmc.loop import Snapshot
from wbmc.realism import REALISM_RULES, RealismSettings
from wbmc.validation import ValidationError

REALISM_FOLDER = "Realism: torque tracking, sensors, model errors"
# (label, min, max, step) of each knob's slider: the ranges a user explores (the scene file
# may go further, up to wbmc.realism.REALISM_RULES)
KNOBS: dict[str, tuple[str, float, float, float]] = {
    "torque_bandwidth_hz": ("torque bandwidth [Hz] (0: ideal)", 0.0, 200.0, 1.0),
    "torque_delay_ms": ("torque delay [ms]", 0.0, 20.0, 1.0),
    "torque_noise_nm": ("torque noise [N m]", 0.0, 5.0, 0.05),
    "torque_bias_nm": ("torque bias [N m]", 0.0, 5.0, 0.05),
    "encoder_resolution_rad": ("encoder resolution [rad]", 0.0, 0.01, 0.0001),
    "velocity_noise_rad_s": ("joint velocity noise [rad/s]", 0.0, 1.0, 0.01),
    "imu_orientation_noise_rad": ("IMU orientation noise [rad]", 0.0, 0.05, 0.001),
    "imu_velocity_noise": ("IMU velocity noise [m/s, rad/s]", 0.0, 1.0, 0.01),
    "mass_error": ("mass error (at Reset)", 0.0, 0.5, 0.01),
    "com_offset_m": ("CoM offset [m] (at Reset)", 0.0, 0.05, 0.001),
    "payload_kg": ("torso payload [kg] (at Reset)", 0.0, 20.0, 0.5),
    "seed": ("seed", 0.0, 1000.0, 1.0),
}


class Realism(View):
    """The realism knobs. Offers ``handles``: each knob's slider by its key in :data:`KNOBS`."""

    name = "realism"
    order = 35.0  # after the simulation controls and the timeline

    handles: dict[str, viser.GuiSliderHandle[float]]

    def build(self) -> None:
        page = self.page
        gui = page.server.gui
        self.handles = {}
        with page.folder(REALISM_FOLDER, expand=False):
            gui.add_markdown(
                "Each knob off at 0. Torque and sensor knobs act at once, model errors at "
                "the next *Reset scene*; on the robot the board edits."
            )
            for key, (label, lo, hi, step) in KNOBS.items():
                handle = gui.add_slider(label, lo, hi, step, 0.0)
                page.sync.on_update(handle, lambda value, k=key: self.set_knob(k, value))
                self.handles[key] = handle
        self._shown: RealismSettings | None = None

    def set_knob(self, key: str, value: Any) -> bool:
        """Check ``value`` against the slider and the knob's rule, then queue it for the
        edited robot; a refused value is shown back as the one in use, with a notice."""
        handle = self.handles[key]
        problem = offered(handle, value)
        if problem is None:
            try:
                REALISM_RULES[key].check(value, ("realism", key))
            except ValidationError as exc:
                problem = str(exc)
        if problem is not None or (key == "seed" and not float(value).is_integer()):
            self.page.notify("Value refused", f"realism.{key}: {problem or 'a whole number'}")
            self._show(edited(self.page.loop.snapshot()).realism, force=True)
            return False
        number = int(value) if key == "seed" else float(value)

        def apply(sim: Any) -> None:
            sim.set_realism(dataclasses.replace(sim.realism.settings, **{key: number}))

        self.page.commands.submit(apply, f"realism.{key}")
        return True

    def _show(self, settings: RealismSettings, force: bool = False) -> None:
        if settings == self._shown and not force:
            return
        self._shown = settings

        def write() -> None:
            for key, handle in self.handles.items():
                value = float(getattr(settings, key))
                if not math.isclose(handle.value, value, abs_tol=1e-12):
                    handle.value = value

        self.page.sync.write(write)

    def draw(self, snap: Snapshot) -> None:
        """The knobs of the robot the board edits (after a scene switch, an A/B switch)."""
        self._show(edited(snap).realism)
