"""Compare A/B: robot B beside A, the board on either, their difference, and which
one goes on.

*Compare: add robot B* copies robot A in the moment shown (the newest, or the one a scrub
shows) with A's settings (:meth:`wbmc.loop.SimLoop.compare`); B is drawn see-through (the view
``robot``). *board edits* (A or B) says which robot the weights board and the details change
(:meth:`~wbmc.loop.SimLoop.edit`); pushes and scene events act on both. The readout (every
:data:`READOUT_PERIOD_S`) gives their difference: the distance of their centres of mass, the
largest joint-angle difference and its joint, each one's effort E (Eq. 4) and status. *Keep A*
and *Keep B* end the comparison with that robot. A reset or a scene switch ends it too (A
kept): the view is idle again.

The controls follow the loop: a button or switch asks the loop (queued, never waited on) and
the view leaves the controls as the user set them until a snapshot published after the loop
applied that request (its :class:`~wbmc.loop.Ticket`, :meth:`Compare._ask`); then the snapshot
says what runs.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
from wbmc.app.playground.panels import offered
from wbmc.app.playground.views.base import View
from wbmc.app.playground.views.status import plain

from wbmc.loop import AttractorView, Snapshot, Ticket
from wbmc.sim import SimStatus

COMPARE_FOLDER = "Compare A/B"
EDIT_OPTIONS = ("A", "B")  # the switch "board edits"
READOUT_PERIOD_S = 0.2  # [s] wall time between two readouts (5 Hz)
IDLE_TEXT = (
    "No robot B. **Compare: add robot B** copies robot A at the moment shown, with its "
    "settings: then change B's (or A's) on the board, push both, and watch them part."
)


@dataclass(frozen=True)
class Difference:
    """Robot A against robot B, from one snapshot.

    Attributes:
        time_a, time_b: each one's last tick [s] (B stops stepping once it fell).
        com_distance_mm: |CoM_A - CoM_B| [mm], world frame (None: a CoM unknown).
        max_dq_deg: max over joints of |q_A - q_B| [deg] at their last ticks (None: no tick).
        max_dq_joint: the joint of that maximum ("" when None).
        effort_a, effort_b: each one's effort E [N^2 m^2] (Eq. 4; None: no tick yet).
        status_a, status_b: "ok", "fell" or "diverged".
    """

    time_a: float
    time_b: float
    com_distance_mm: float | None
    max_dq_deg: float | None
    max_dq_joint: str
    effort_a: float | None
    effort_b: float | None
    status_a: str
    status_b: str


def status_word(status: SimStatus) -> str:
    """A robot's status in one word."""
    if status.diverged:
        return "diverged"
    return "fell" if status.fell else "ok"


def difference(snap: Snapshot, joint_names: Sequence[str]) -> Difference | None:
    """A against B in ``snap`` (None without a comparison). The CoM is MuJoCo's, of every
    body (``snap.overlay.com_world``); the joint angles the last ticks' ``q_joints``."""
    b = snap.b
    if b is None:
        return None
    com_mm = None
    if snap.overlay is not None and b.overlay is not None:
        com_mm = 1e3 * float(np.linalg.norm(snap.overlay.com_world - b.overlay.com_world))
    dq_deg, joint = None, ""
    la, lb = snap.last, b.last
    if la is not None and lb is not None and la.q_joints.shape == lb.q_joints.shape:
        dq = np.abs(la.q_joints - lb.q_joints)  # [rad]
        if dq.size:
            i = int(np.argmax(dq))
            dq_deg = math.degrees(float(dq[i]))
            joint = joint_names[i] if i < len(joint_names) else f"joint {i}"
    return Difference(
        time_a=la.time if la is not None else snap.sim_time,
        time_b=lb.time if lb is not None else b.sim_time,
        com_distance_mm=com_mm,
        max_dq_deg=dq_deg,
        max_dq_joint=joint,
        effort_a=la.measures.effort if la is not None else None,
        effort_b=lb.measures.effort if lb is not None else None,
        status_a=status_word(snap.status),
        status_b=status_word(b.status),
    )


def _num(x: float | None, fmt: str) -> str:
    return "–" if x is None else format(x, fmt)


def readout_text(d: Difference | None) -> str:
    """The readout (markdown): the idle text without a comparison."""
    if d is None:
        return IDLE_TEXT
    when = f"t = {d.time_a:.3f} s"
    if d.time_b != d.time_a:
        when = f"A at t = {d.time_a:.3f} s, B at t = {d.time_b:.3f} s"
    joint = f" ({plain(d.max_dq_joint)})" if d.max_dq_joint else ""
    return (
        f"**A vs B**, {when}  \n"
        f"CoM distance: {_num(d.com_distance_mm, '.1f')} mm  \n"
        f"joint angles: max \\|Δq\\| = {_num(d.max_dq_deg, '.2f')} deg{joint}  \n"
        f"effort E [N² m²]: A {_num(d.effort_a, '.4g')}, B {_num(d.effort_b, '.4g')}  \n"
        f"status: A {d.status_a}, B {d.status_b}"
    )


class Compare(View):
    """Compare A/B. Offers its controls: ``start`` (Compare: add robot B), ``switch`` (board
    edits A or B), ``readout``, ``keep_a`` and ``keep_b``."""

    name = "compare"
    order = 12.0  # just below the weights board
    period_s = READOUT_PERIOD_S

    start: viser.GuiButtonHandle
    switch: viser.GuiDropdownHandle[str]
    readout: viser.GuiMarkdownHandle
    keep_a: viser.GuiButtonHandle
    keep_b: viser.GuiButtonHandle

    def build(self) -> None:
        gui, page = self.page.server.gui, self.page
        with page.folder(COMPARE_FOLDER):
            self.start = gui.add_button(
                "Compare: add robot B", icon=viser.Icon.GIT_COMPARE,
                hint="robot B: a see-through copy of A at the moment shown, with A's settings",
            )  # fmt: skip
            self.switch = gui.add_dropdown(
                "board edits", EDIT_OPTIONS, initial_value="A", disabled=True,
                hint="which robot the weights board and the details change (pushes: both)",
            )  # fmt: skip
            self.readout = gui.add_markdown(IDLE_TEXT)
            self.keep_a = gui.add_button(
                "Keep A", disabled=True, icon=viser.Icon.CHECK,
                hint="end the comparison: robot A goes on, B is removed",
            )  # fmt: skip
            self.keep_b = gui.add_button(
                "Keep B", disabled=True, icon=viser.Icon.CHECK,
                hint="end the comparison: robot B (its state and settings) becomes the robot",
            )  # fmt: skip
        self.start.on_click(lambda _: self.add_b())
        self.keep_a.on_click(lambda _: self.keep("a"))
        self.keep_b.on_click(lambda _: self.keep("b"))
        page.sync.on_update(self.switch, self.set_edited)
        self._lock = threading.RLock()  # viser's callback threads ask (add_b, then _ask)
        self._ticket: Ticket | None = None  # the last request asked of the loop
        self._comparing = False  # what the controls show
        self._edits = "A"  # the switch's last accepted value
        self._status = ""  # the status line's part

    # --- the browser's side (viser's threads): ask the loop, never wait -----------------
    def _ask(self, request: Callable[[], Ticket]) -> None:
        """Queue ``request`` (it queues a loop call and returns its ticket): until a snapshot
        showing its outcome is drawn the controls stay as the user set them."""
        with self._lock:
            self._ticket = request()

    def _pending(self, snap: Snapshot | None = None) -> bool:
        """Whether the loop has not yet published the outcome of the last request."""
        ticket = self._ticket
        return ticket is not None and not ticket.shown_in(snap or self.page.loop.snapshot())

    def _comparing_now(self) -> bool:
        return self.page.loop.snapshot().b is not None or self._comparing

    def add_b(self) -> None:
        """The button: start a comparison (once: while one runs or starts, nothing)."""
        with self._lock:
            if self._comparing_now() or self._pending():
                return
            self._ask(self.page.loop.compare)

    def keep(self, robot: str) -> None:
        """Keep A or Keep B: end the comparison with that robot."""
        if not self._comparing_now():
            self.page.notify("Nothing to keep", "no comparison runs: press Compare: add robot B")
            return
        self._ask(lambda: self.page.loop.end_compare(robot))

    def set_edited(self, value: Any) -> None:
        """The switch: the robot the board edits (B only while comparing)."""
        problem = offered(self.switch, value)
        if problem is None and value == "B" and not (self._comparing_now() or self._pending()):
            problem = "B only while comparing: press Compare: add robot B first"
        if problem is not None:
            self.page.notify("Value refused", f"board edits: {problem}")
            last = self._edits
            self.page.sync.write(lambda: setattr(self.switch, "value", last))
            return
        self._edits = str(value)
        self.page.commands.editing = "b" if value == "B" else "a"  # the board's changes go there
        self._ask(lambda: self.page.loop.edit(str(value).lower()))

    # --- the page's side (the render thread) ------------------------------------------
    def _show(self, comparing: bool, edits: str, *, every: bool = False) -> None:
        """The controls of a comparison running (or not), the switch on ``edits`` (``every``:
        write each control, not only those that change)."""
        if comparing != self._comparing or every:
            self._comparing = comparing
            self.start.disabled = comparing
            self.switch.disabled = not comparing
            self.keep_a.disabled = self.keep_b.disabled = not comparing
            if not comparing:
                self.readout.content = IDLE_TEXT
                self._status = ""
        self.page.commands.editing = "b" if edits == "B" else "a"  # before the switch shows it
        if self.switch.value != edits:
            self.page.sync.write(lambda: setattr(self.switch, "value", edits))
        self._edits = edits

    def on_reset(
        self, snap: Snapshot, attractors: tuple[AttractorView, ...], changed: bool
    ) -> None:
        """A reset or scene switch ends a comparison: idle."""
        self._show(False, "A", every=True)

    def observe(self, snap: Snapshot) -> None:
        if self._pending(snap):  # the loop has not shown the last request's outcome yet
            return
        comparing = snap.b is not None
        self._show(comparing, snap.editing.upper() if comparing else "A")

    def draw(self, snap: Snapshot) -> None:
        if snap.b is None or not self._comparing:
            return
        d = difference(snap, self.page.robot.joint_names)
        text = readout_text(d)
        if self.readout.content != text:
            self.readout.content = text
        if d is not None:
            self._status = f"comparing A ({d.status_a}) and B ({d.status_b})"
            self._status += f", the board edits {snap.editing.upper()}"

    def status_lines(self) -> list[str]:
        return [self._status] if self._status else []
