"""In-page plots that need no Rerun: one joint's torque contributions (the paper's Fig. 5a for
any joint), the measures, and one attractor's projection as bars.

:class:`TorqueHistory` keeps the last seconds of every group's torque on every joint (filled by
the render thread from snapshots), so choosing another joint shows its history at once.
:func:`projection_svg` draws a :class:`~wbmc.teaching.ProjectionView` as an SVG bar chart.
"""

from __future__ import annotations

import html
from collections import deque
from collections.abc import Sequence

import numpy as np

from wbmc.attractors import attractor_class
from wbmc.loop import AttractorView, Snapshot
from wbmc.teaching import ProjectionView

GROUP_EXTRA = ("gc", "total")  # plotted besides the attractors
EXTRA_LABELS = {"gc": "GC", "total": "total"}
EXTRA_COLORS = {"gc": "#000000", "total": "#777777"}
WINDOW_S = 10.0  # [s] of sim time shown


def group_label(view: AttractorView | None, name: str) -> str:
    if name in EXTRA_LABELS:
        return EXTRA_LABELS[name]
    if view is None:
        return name
    cls = attractor_class(view.kind)
    site = view.values.get("site")
    return f"{cls.short or view.kind} {site}" if cls.per_site and site else cls.short or name


def group_color(view: AttractorView | None, name: str) -> str:
    if name in EXTRA_COLORS:
        return EXTRA_COLORS[name]
    return (attractor_class(view.kind).color if view is not None else "") or "#777777"


class TorqueHistory:
    """The last :data:`WINDOW_S` of sim time of every group's torque [N m] on every joint:
    rows of ``(t, (G, n))``, groups = the attractors, then GC and the total."""

    def __init__(self, maxlen: int = 400) -> None:
        self.groups: tuple[str, ...] = ()
        self._t: deque[float] = deque(maxlen=maxlen)
        self._tau: deque[np.ndarray] = deque(maxlen=maxlen)

    def set_groups(self, attractor_names: Sequence[str]) -> None:
        groups = (*attractor_names, *GROUP_EXTRA)
        if groups != self.groups:
            self.groups = groups
            self.clear()

    def clear(self) -> None:
        self._t.clear()
        self._tau.clear()

    def __len__(self) -> int:
        return len(self._t)

    def append(self, snap: Snapshot) -> bool:
        """Add the snapshot's tick (once per tick; a time going back clears the history)."""
        last = snap.last
        if last is None:
            return False
        if self._t and last.time <= self._t[-1]:
            if last.time < self._t[-1]:
                self.clear()
            else:
                return False
        rows = []
        for g in self.groups:
            if g == "gc":
                rows.append(last.tau_gc)
            elif g == "total":
                rows.append(last.tau_total)
            else:
                tau = last.tau_attractors.get(g)
                rows.append(tau if tau is not None else np.full_like(last.tau_gc, np.nan))
        self._t.append(float(last.time))
        self._tau.append(np.array(rows))
        return True

    def series(self, joint: int) -> tuple[np.ndarray, ...]:
        """uPlot data for one joint: (t, then one array per group), the last WINDOW_S."""
        if not self._t:
            return (np.zeros(0), *[np.zeros(0) for _ in self.groups])
        t = np.array(self._t)
        keep = t >= t[-1] - WINDOW_S
        tau = np.array([row[:, joint] for row in self._tau])[keep]
        return (t[keep], *[tau[:, g] for g in range(len(self.groups))])


def projection_svg(
    view: ProjectionView,
    joint_names: Sequence[str],
    color: str,
    label: str,
    width: int = 300,
) -> str:
    """A bar per joint of the attractor's weighted request ``w S f`` (light) beside the torque
    it becomes ``w P f`` (its colour), on one scale, and the base part it cannot apply."""
    n = len(joint_names)
    row_h, label_w = 12, 84
    height = 34 + n * row_h
    scale_max = float(max(np.abs(view.f_joints).max(initial=0.0), np.abs(view.tau).max(initial=0)))
    half = (width - label_w - 6) / 2.0
    x0 = label_w + half
    px = half / scale_max if scale_max > 0 else 0.0
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
        f'style="font: 9px sans-serif">',
        f'<text x="2" y="10">{html.escape(label)}: requested w S f (light) and applied '
        "w P f [N m]</text>",
        f'<line x1="{x0:.1f}" y1="14" x2="{x0:.1f}" y2="{height - 18}" stroke="#999"/>',
    ]
    for i, name in enumerate(joint_names):
        y = 16 + i * row_h
        parts.append(f'<text x="2" y="{y + 8}">{html.escape(name)}</text>')
        for value, dy, fill, opacity in (
            (view.f_joints[i], 0, color, 0.35),
            (view.tau[i], 5, color, 1.0),
        ):
            w = abs(float(value)) * px
            x = x0 if value >= 0 else x0 - w
            parts.append(
                f'<rect x="{x:.1f}" y="{y + dy}" width="{w:.1f}" height="5" fill="{fill}" '
                f'fill-opacity="{opacity}"/>'
            )
    f_lin = float(np.linalg.norm(view.f_base[:3]))
    f_ang = float(np.linalg.norm(view.f_base[3:]))
    parts.append(
        f'<text x="2" y="{height - 6}">full scale {scale_max:.3g} N m; base part (no motor): '
        f"|F| {f_lin:.3g} N, |M| {f_ang:.3g} N m</text>"
    )
    parts.append("</svg>")
    return "".join(parts)


__all__ = [
    "EXTRA_COLORS",
    "GROUP_EXTRA",
    "TorqueHistory",
    "group_color",
    "group_label",
    "projection_svg",
]
