"""Torque view, the contact forces: a red arrow beside each sole, the floor's force on that foot
from MuJoCo (:data:`CONTACT_M_PER_N`), joined to the foot's centre of pressure."""

from __future__ import annotations

import numpy as np
import viser
from wbmc.app.playground.panels import guard
from wbmc.app.playground.torque_view import TorqueView, arrow_segments, sole_forces
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.torque_rings import TORQUE_FOLDER

from wbmc.loop import Snapshot

CONTACT_M_PER_N = 0.0015  # [m/N] contact-force arrow length
CONTACT_OFFSET_M = 0.1  # [m] each sole's arrow stands this far outside its foot (else hidden
# in the leg), joined to its centre of pressure by a line on the floor


class ContactArrows(View):
    """The contact-force arrows. Offers ``show``, their switch."""

    name = "contact_arrows"
    order = 51.0
    period_s = 0.045  # every other 40 Hz frame (20 Hz)

    show: viser.GuiCheckboxHandle

    def build(self) -> None:
        with self.page.folder(TORQUE_FOLDER):
            self.show = self.page.server.gui.add_checkbox("contact forces", True)
        guard(self.page, self.show, "contact forces")
        self.arrows = TorqueView(self.page.server, "/contact_forces", arrow_thickness=0.012)

    def draw(self, snap: Snapshot) -> None:
        ov = snap.overlay
        if ov is None or not self.show.value or not len(ov.contact_points):
            self.arrows.hide_arrows()
            return
        found = sole_forces(ov.contact_points, ov.contact_forces, ov.contact_feet)
        if not found:
            self.arrows.hide_arrows()
            return
        cops = np.array([cop for _, cop, _ in found])
        forces = np.array([f for _, _, f in found])
        centre = cops.mean(axis=0)
        segments = []
        for (foot, cop, _), force in zip(found, forces, strict=True):
            out = cop - centre
            out[2] = 0.0
            norm = float(np.linalg.norm(out))
            out = out / norm if norm > 1e-3 else np.array([0.0, 1.0 if foot == 0 else -1.0, 0.0])
            base = cop + CONTACT_OFFSET_M * out
            segments.append(np.array([[cop, base]]))
            segments.append(arrow_segments(base[None], force[None] * CONTACT_M_PER_N))
        self.arrows.draw_arrows(np.concatenate(segments), (220, 30, 30))
        self.page.updates["contact_arrows"] += 1
