"""Overlays: the CoM's ground projection (green), the support polygon (blue), the centre of
pressure from the contact forces (red), the contact points (yellow), the push arrow while a
push acts, and the *shadows* switch (off: about twice the frame rate without a GPU)."""

from __future__ import annotations

import numpy as np
import viser
from wbmc.app.overlay_nodes import Overlays as OverlayNodes
from wbmc.app.playground.panels import guard
from wbmc.app.playground.views.base import View
from wbmc.app.scene_view import SHADOW_OPACITY

from wbmc.loop import Snapshot


class Overlays(View):
    """The overlays. Offers ``nodes`` (other views draw lines there too: the targets'
    errors) and its switches ``show``, ``show_contacts`` and ``shadows``."""

    name = "overlays"
    order = 90.0

    nodes: OverlayNodes
    show: viser.GuiCheckboxHandle
    show_contacts: viser.GuiCheckboxHandle
    shadows: viser.GuiCheckboxHandle

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        self.nodes = OverlayNodes(page.server)
        with page.folder("Overlays"):
            self.show = gui.add_checkbox("CoM, support polygon, CoP", True)
            self.show_contacts = gui.add_checkbox("contact points", True)
            self.shadows = shadows = gui.add_checkbox(
                "shadows", True, hint="off: about twice the frame rate in a browser without a GPU"
            )
        page.sync.on_update(shadows, self.set_shadows)
        for handle in (self.show, self.show_contacts, shadows):
            guard(page, handle, handle.label)

    def set_shadows(self, on: object) -> None:
        on = bool(on)
        stage = self.page.stage
        stage.sun.cast_shadow = on
        stage.floor.shadow_opacity = SHADOW_OPACITY if on else 0.0

    def draw(self, snap: Snapshot) -> None:
        ov, o = snap.overlay, self.nodes
        if self.show.value and ov is not None:
            com = ov.com_world
            o.set_point("com", (com[0], com[1], 0.002), (20, 160, 60), radius=0.015)
            polygon = ov.support_polygon if len(ov.support_polygon) >= 3 else None
            o.set_line_loop("support", polygon, (30, 90, 200))
            cop = None if ov.cop is None else (ov.cop[0], ov.cop[1], 0.003)
            o.set_point("cop", cop, (220, 40, 40), radius=0.012)
        else:
            for n in ("com", "support", "cop"):
                o.hide(n)
        if ov is not None and self.show_contacts.value and len(ov.contact_points):
            o.set_points("contacts", ov.contact_points, (250, 200, 0))
        else:
            o.hide("contacts")
        pushes = snap.last.pushes if snap.last is not None else ()
        if pushes:  # the arrow points at the body and ends outside it
            point, force = pushes[0]
            mag = float(np.linalg.norm(force))
            u = force / mag if mag > 0 else np.zeros(3)
            length = max(0.2, 0.008 * mag)  # [m], 8 mm per N
            tip = point - 0.25 * u  # clear of the trunk and the arms
            tail = tip - length * u
            red = (230, 50, 50)
            o.set_line_loop("push", np.array([tail, tip]), red, thickness=0.012)
            o.set_point("push_head", tip, red, radius=0.022)
        else:
            o.hide("push")
            o.hide("push_head")
