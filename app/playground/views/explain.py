"""What am I seeing? (closed): the views of the page in plain words."""

from __future__ import annotations

from wbmc.app.playground.explain import WHAT_AM_I_SEEING
from wbmc.app.playground.views.base import View


class Explain(View):
    name = "explain"
    order = 110.0

    def build(self) -> None:
        with self.page.folder("What am I seeing?", expand=False):
            self.page.server.gui.add_markdown(WHAT_AM_I_SEEING)
