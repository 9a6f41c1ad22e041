"""Presets and scene files: a button per preset scene, *Save as scene* (the running scene with
the current weights, parameters and targets, downloaded as a scene file) and *Load scene file*
(checked like any scene, naming only the models the server offers; the running scene goes on
if it is refused). Uploads past 64 KiB are refused as they arrive
(:func:`~wbmc.app.playground.uploads.guard_uploads`, applied here, before the button exists): if
viser's upload handling is not what the guard expects, the page has no upload button."""

from __future__ import annotations

import logging
from typing import Any

import viser
from wbmc.app.playground.uploads import UploadGuardError, guard_uploads
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.simulation import Simulation

from wbmc.scene import list_presets

log = logging.getLogger(__name__)


class Presets(View):
    """Presets and scene files. Offers ``buttons`` (the presets; None without any),
    ``save`` and ``upload`` (None without the upload guard)."""

    name = "presets"
    order = 20.0

    buttons: viser.GuiButtonGroupHandle | None
    save: viser.GuiButtonHandle
    upload: viser.GuiUploadButtonHandle | None

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        self.buttons = self.upload = None
        with page.folder("Presets and scene files"):
            labels = tuple(label for label, _ in list_presets(page.cfg.scenes_dir))
            if labels:
                self.buttons = buttons = gui.add_button_group("presets", labels)
                buttons.on_click(lambda _: self.choose(buttons.value))
            self.save = save = gui.add_button(
                "Save as scene",
                icon=viser.Icon.DOWNLOAD,
                hint="the current weights, "
                "parameters and targets as a scene file (for wbmc run and the scene list)",
            )
            save.on_click(lambda event: page.commands.save_scene(event.client))
            try:
                guard_uploads(page.server, page.commands.refuse_upload)
            except UploadGuardError as exc:  # no upload without the guard
                log.error("no Load scene file button: %s", exc)
                return
            self.upload = upload = gui.add_upload_button(
                "Load scene file", icon=viser.Icon.UPLOAD, mime_type=".toml"
            )
            upload.on_upload(lambda _: self.load_file(upload.value))

    def choose(self, label: Any) -> None:
        """Run the preset scene labelled ``label`` (a raw client may send anything)."""
        presets = dict(list_presets(self.page.cfg.scenes_dir))
        if label not in presets:
            self.page.notify("Preset refused", f"{label!r} is not one of {list(presets)}")
            return
        self.page.view(Simulation).load_scene(presets[label].stem)

    def load_file(self, uploaded: Any) -> None:
        """Run the scene file a browser uploaded (checked like any scene)."""
        self.page.commands.load_scene_file(uploaded.name, uploaded.content)
