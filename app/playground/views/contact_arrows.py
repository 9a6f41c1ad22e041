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


def contact_segments(found: list[tuple[int, np.ndarray, np.ndarray]]) -> np.ndarray:
    """The drawing of :func:`sole_forces`' ``(foot, cop, force)`` per foot as line segments
    (k, 2, 3): first each foot's link on the floor from its centre of pressure to its arrow's
    tail, :data:`CONTACT_OFFSET_M` away from the feet's mean CoP (a lone foot's: +y for foot 0,
    else -y), then the arrows (:func:`arrow_segments`) of the forces at
    :data:`CONTACT_M_PER_N`."""
    cops = np.array([cop for _, cop, _ in found], dtype=float).reshape(-1, 3)
    forces = np.array([f for _, _, f in found], dtype=float).reshape(-1, 3)
    out = cops - cops.mean(axis=0)
    out[:, 2] = 0.0
    norm = np.sqrt(out[:, 0] ** 2 + out[:, 1] ** 2)
    apart = norm > 1e-3
    out[apart] /= norm[apart, None]
    for i in np.flatnonzero(~apart):  # (one foot, or the CoPs at one point)
        out[i] = (0.0, 1.0 if found[i][0] == 0 else -1.0, 0.0)
    tails = cops + CONTACT_OFFSET_M * out
    links = np.stack([cops, tails], axis=1)
    return np.concatenate([links, arrow_segments(tails, forces * CONTACT_M_PER_N)])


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
        segments = contact_segments(found)
        self.arrows.draw_arrows(segments, (220, 30, 30))
        self.page.updates["contact_arrows"] += 1
