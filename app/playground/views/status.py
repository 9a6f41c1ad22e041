"""The status line, at the top of the panel: scene, running or paused, WBMC on or held, sim
time, speed, real-time factor, tick and step times, supports, saturation, and what went wrong
with what to do; other views add lines (``View.status_lines``)."""

from __future__ import annotations

import re
import time

import viser
from wbmc.app.playground.views.base import View

from wbmc.loop import Snapshot

STATUS_PERIOD_S = 0.25  # [s] while running normally (at once when paused or failed)
_MARKDOWN = re.compile(r"([\\`*_{}\[\]()#+\-.!|<>~$])")


def plain(text: str) -> str:
    """``text`` escaped for the markdown status line: shown as it is, never as markup."""
    return _MARKDOWN.sub(r"\\\1", str(text))


_SIDES = {"l": "L", "r": "R", "left": "L", "right": "R"}


def support_label(site: str) -> str:
    """A support's short name: ``l_sole`` or ``left_ankle_roll_link`` -> ``L`` (a side
    prefix), else the support's own name (``FL``)."""
    side, _, rest = site.partition("_")
    return _SIDES[side.lower()] if side.lower() in _SIDES and rest else site


class Status(View):
    """The status line. Offers ``line``, its markdown."""

    name = "status"
    order = 0.0

    line: viser.GuiMarkdownHandle

    def build(self) -> None:
        self.line = self.page.server.gui.add_markdown("starting ...")
        self._last = 0.0

    def draw(self, snap: Snapshot) -> None:
        now = time.monotonic()
        if now - self._last > STATUS_PERIOD_S or not snap.status.ok or snap.paused:
            self._last = now
            self.line.content = self.text(snap)

    def text(self, snap: Snapshot) -> str:
        lines = self.page.status_lines()
        return self.scene_text(snap) + "".join(f"  \n{line}" for line in lines)

    def scene_text(self, snap: Snapshot) -> str:
        contacts = " ".join(support_label(c) for c in snap.contacts) or "none"
        state = "paused" if snap.paused else "running"
        wbmc = "WBMC on" if snap.wbmc_on else "held (WBMC not started)"
        parts = [
            f"**{plain(self.page.commands.scene_path.stem)}** {state}, {wbmc}  \n"
            f"t = {snap.sim_time:6.2f} s, speed {snap.speed:g}x, "
            f"real-time factor {snap.realtime_factor:4.2f}, "
            f"tick {snap.tick_us:5.0f} us ({plain(snap.tick_name) or '?'}), "
            f"step {snap.step_us:5.0f} us, contacts: {contacts}"
        ]
        if snap.last is not None and snap.last.n_saturated:
            parts.append(f"  \n{snap.last.n_saturated} joints at their torque limit")
        if not snap.status.ok:
            parts.append(f"  \n**⚠ {plain(snap.status.message)}: press Reset scene.**")
        if snap.error:
            parts.append(f"  \n⚠ {plain(snap.error)}")
        return "".join(parts)
