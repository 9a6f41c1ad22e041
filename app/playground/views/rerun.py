"""Rerun, the full history (closed: the viewer loads when opened): the embedded Rerun viewer
with a link to open it full size, or where the stream goes; and the stream's health in the
status line (a notice when it goes down)."""

from __future__ import annotations

from app.playground.views.base import View


class Rerun(View):
    name = "rerun"
    order = 100.0

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        self._down = False
        with page.folder("Rerun: the full history", expand=False):
            urls = page.rerun_urls
            if urls is not None:
                gui.add_markdown(
                    f"Every torque of every joint since the start: [open full size]({urls.web})"
                )
                page.gui.rerun = gui.add_html(
                    f'<iframe src="{urls.web}" '
                    'style="width:100%;height:460px;border:0" title="Rerun"></iframe>'
                )
            elif page.cfg.rerun == "external":
                gui.add_markdown(f"Streaming to the Rerun viewer at `{page.cfg.rerun_url}`.")
            else:
                gui.add_markdown("Rerun is off (`--rerun off`).")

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
