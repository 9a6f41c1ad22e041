"""Rerun, the full history (closed: the viewer loads when opened): the embedded Rerun viewer
with a link to open it full size, or where the stream goes; and the stream's health in the
status line (a notice when it goes down).

The embedded viewer's address is each browser's own (viser's per-client GUI, made when the
browser connects): the host name the browser used for the page when Rerun listens on every
interface (``--rerun-host 0.0.0.0``), else the address Rerun listens on. A browser on another
machine while Rerun listens on loopback (the default) is told so instead of shown a panel that
cannot load."""

from __future__ import annotations

import threading
from typing import Any

import viser
from wbmc.app.playground.clients import browser_host
from wbmc.app.playground.security import is_loopback, is_wildcard
from wbmc.app.playground.views.base import View


def rerun_host_for(rerun_host: str, browser: str | None) -> str | None:
    """The host a browser that opened the page as ``browser`` reaches Rerun at (listening on
    ``rerun_host``), or None when it cannot (Rerun on loopback, the browser elsewhere)."""
    if is_wildcard(rerun_host):
        return browser or "127.0.0.1"
    if is_loopback(rerun_host) and browser is not None and not is_loopback(browser):
        return None
    return rerun_host


class Rerun(View):
    """The embedded Rerun viewer. Offers ``folder``: the folder each browser's viewer is put
    in (None: no embedded viewer)."""

    name = "rerun"
    order = 100.0

    folder: viser.GuiFolderHandle | None

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        self._down = False
        self.folder = None
        self._folder_lock = threading.Lock()  # a viser folder is entered by one thread at once
        with page.folder("Rerun: the full history", expand=False) as folder:
            urls = page.rerun_urls
            if urls is not None:
                gui.add_markdown("Every torque of every joint since the start:")
                self.folder = folder
                page.server.on_client_connect(self._panel_for)
            elif page.cfg.classroom and page.cfg.rerun != "off":
                gui.add_markdown(
                    "In a classroom Rerun records the first robot only; this page plots "
                    "its own robot (the board's torque plots)."
                )
            elif page.cfg.rerun == "external":
                gui.add_markdown(f"Streaming to the Rerun viewer at `{page.cfg.rerun_url}`.")
            else:
                gui.add_markdown("Rerun is off (`--rerun off`).")

    def _panel_for(self, client: Any) -> None:
        """The viewer for one browser, at the address it can reach (viser's thread)."""
        page = self.page
        host = rerun_host_for(page.cfg.rerun_host, browser_host(page.server, client.client_id))
        assert self.folder is not None  # (registered only with one)
        with self._folder_lock, self.folder:
            if host is None:
                client.gui.add_markdown(
                    f"The Rerun viewer listens on `{page.cfg.rerun_host}` only (this machine): "
                    "open this page there, or start the playground with `--rerun-host 0.0.0.0` "
                    "to share it."
                )
                return
            web = page.rerun_urls.at(host).web
            client.gui.add_markdown(f"[open full size]({web})")
            client.gui.add_html(
                f'<iframe src="{web}" style="width:100%;height:460px;border:0" '
                'title="Rerun"></iframe>'
            )

    def status_lines(self) -> list[str]:
        rec = self.page.recorder
        if rec is None:
            return []
        dropped, stalled = rec.rows_dropped, rec.stalled
        if stalled and not self._down:
            self.page.notify(
                "Rerun stream down",
                "the viewer does not take the data; rows are dropped, the simulation runs on",
            )
        self._down = stalled
        if not (dropped or stalled):
            return []
        state = "down or behind" if stalled else "catching up"
        return [f"⚠ Rerun stream {state}: {dropped} rows dropped (the simulation runs on)"]
