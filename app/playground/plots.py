"""In-page plots that need no Rerun: one joint's torque contributions (the paper's Fig. 5a for
any joint), the measures, and one attractor's projection as bars.

:class:`TorqueHistory` keeps the last seconds of every group's torque on every joint (filled by
the render thread from snapshots), so choosing another joint shows its history at once; with a
comparison, robot B's total and GC torques and both robots' angles. Like the loop's timeline
the plots keep their samples while the past is shown (:class:`TimedRows`) and mark
the moment shown with a cursor (:func:`with_cursor`, the window around it: :func:`plot_window`).
:func:`projection_svg` draws a :class:`~wbmc.teaching.ProjectionView` as an SVG bar chart.
"""

from __future__ import annotations

import html
import math
from collections import deque
from collections.abc import Callable, Hashable, Sequence
from typing import Any

import numpy as np

from wbmc.attractors import attractor_class
from wbmc.loop import AttractorView, Snapshot
from wbmc.teaching import ProjectionView

GROUP_EXTRA = ("gc", "total")  # plotted besides the attractors
EXTRA_LABELS = {"gc": "GC", "total": "total"}
EXTRA_COLORS = {"gc": "#000000", "total": "#777777"}
WINDOW_S = 10.0  # [s] of sim time shown
B_GROUPS = ("total", "gc")  # robot B's torques plotted beside A's (dashed)
B_DASH = (6.0, 4.0)  # [px] robot B's series: dashed
B_COLORS = {"total": "#aaaaaa", "gc": "#666666"}  # lighter than A's
# the cursor: left out of the y auto-range (uPlot's range breaks on a series starting with NaN)
CURSOR_SERIES = {"label": "cursor", "stroke": "#d62728", "width": 2.0, "auto": False}
CURSOR_DX_S = 1e-6  # [s] the cursor's two samples apart (a vertical line)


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


class TimedRows:
    """Rows stamped with sim time, the newest last (at most ``maxlen``), kept like a timeline:
    a snapshot of the past (``in_past``: the loop shows a kept moment) adds nothing and keeps
    the newer rows; stepping on from an earlier time (a branch, or a reset to 0) drops the rows
    from that time on, then adds."""

    def __init__(self, maxlen: int = 400) -> None:
        self._t: deque[float] = deque(maxlen=maxlen)
        self._rows: deque[Any] = deque(maxlen=maxlen)
        self._was_past = False  # a snapshot of the past came since the last row

    def __len__(self) -> int:
        return len(self._t)

    def clear(self) -> None:
        self._t.clear()
        self._rows.clear()
        self._was_past = False

    def admit(self, time_s: float, in_past: bool) -> bool:
        """Whether a row at sim time ``time_s`` [s] is to be added (the newer rows of a branch
        already dropped); call :meth:`add` next if so."""
        if in_past:
            self._was_past = True
            return False
        if self._t and time_s == self._t[-1] and not self._was_past:
            return False  # the same tick again
        while self._t and self._t[-1] >= time_s:  # a branch: its old future goes
            self._t.pop()
            self._rows.pop()
        self._was_past = False
        return True

    def add(self, time_s: float, row: Any) -> None:
        self._t.append(float(time_s))
        self._rows.append(row)

    @property
    def newest(self) -> float:
        """The newest row's sim time [s] (-inf when empty)."""
        return self._t[-1] if self._t else -math.inf

    def times(self) -> np.ndarray:
        return np.array(self._t)

    def rows(self) -> list[Any]:
        return list(self._rows)


def plot_window(t: np.ndarray, center: float | None, window_s: float = WINDOW_S) -> np.ndarray:
    """Which samples of the sorted times ``t`` [s] a plot shows: the last ``window_s``, or, for
    a ``center`` (the cursor) within the data, the ``window_s`` around it (moved inside the
    data at its ends)."""
    if len(t) == 0:
        return np.zeros(0, dtype=bool)
    if center is None or not (t[0] <= center <= t[-1]):
        return t >= t[-1] - window_s
    start = min(max(center - window_s / 2.0, t[0]), max(t[0], t[-1] - window_s))
    return (t >= start) & (t <= start + window_s)


def with_cursor(data: tuple[np.ndarray, ...], cursor: float) -> tuple[np.ndarray, ...]:
    """uPlot data with a last series :data:`CURSOR_SERIES`: two rows inserted at sim time
    ``cursor`` [s] (the other series interpolated there), where the cursor series spans the
    plotted y range; NaN everywhere else (a vertical line). A cursor outside the data: an
    all-NaN series, nothing inserted."""
    t, ys = data[0], data[1:]
    if len(t) < 2 or not (t[0] <= cursor <= t[-1]):
        return (*data, np.full(len(t), np.nan))
    finite = [y[np.isfinite(y)] for y in ys]
    values = np.concatenate(finite) if finite else np.zeros(0)
    lo, hi = (float(values.min()), float(values.max())) if values.size else (-1.0, 1.0)
    if hi - lo < 1e-9:
        lo, hi = lo - 0.5, hi + 0.5
    k = int(np.searchsorted(t, cursor, side="right"))
    t2 = min(cursor + CURSOR_DX_S, float(t[k])) if k < len(t) else cursor + CURSOR_DX_S
    out = [np.insert(t, k, (cursor, t2))]
    for y in ys:
        at = float(np.interp(cursor, t, y))
        out.append(np.insert(y, k, (at, at)))
    line = np.full(len(t) + 2, np.nan)
    line[k], line[k + 1] = lo, hi
    out.append(line)
    return tuple(out)


class PlotPool:
    """One uPlot per series layout (``key``), made by ``make(key)`` on first use, then shown
    or hidden: a plot's series are never changed in place (viser's client keeps a plot's x
    zoom relative to its data and loses it when the series change) and a plot is not removed
    while in use (a browser logs an error for an update arriving with its removal)."""

    def __init__(self, make: Callable[[Hashable], Any]) -> None:
        self._make = make
        self._plots: dict[Hashable, Any] = {}
        self.key: Hashable | None = None
        self.shown: Any = None

    def show(self, key: Hashable) -> Any:
        """The plot of ``key``, shown (the one shown before hidden)."""
        if self.shown is not None and key == self.key:
            return self.shown
        plot = self._plots.get(key)
        if plot is None:
            plot = self._plots[key] = self._make(key)
        elif not plot.visible:
            plot.visible = True
        self.hide()
        self.key, self.shown = key, plot
        return plot

    def hide(self) -> None:
        if self.shown is not None and self.shown.visible:
            self.shown.visible = False
        self.key, self.shown = None, None

    def clear(self) -> None:
        """Remove every plot (a new set of series for every layout: another attractor set)."""
        for plot in self._plots.values():
            plot.remove()
        self._plots.clear()
        self.key, self.shown = None, None


class TorqueHistory:
    """The last :data:`WINDOW_S` of sim time of every group's torque [N m] on every joint:
    rows of ``(t, (G, n))``, groups = the attractors, then GC and the total; with each, the
    joint angles [rad], and robot B's total and GC torques and angles while comparing (before
    the comparison, A's: B is a copy of A sharing its past). Kept like a timeline
    (:class:`TimedRows`)."""

    def __init__(self, maxlen: int = 400) -> None:
        self.groups: tuple[str, ...] = ()
        self._rows = TimedRows(maxlen)  # (tau (G, n), q_a (n,), tau_b (2, n), q_b (n,))

    def set_groups(self, attractor_names: Sequence[str]) -> None:
        groups = (*attractor_names, *GROUP_EXTRA)
        if groups != self.groups:
            self.groups = groups
            self.clear()

    def clear(self) -> None:
        self._rows.clear()

    def __len__(self) -> int:
        return len(self._rows)

    @property
    def newest(self) -> float:
        """The newest sample's sim time [s] (-inf when empty)."""
        return self._rows.newest

    def times(self) -> np.ndarray:
        """Every sample's sim time [s], oldest first."""
        return self._rows.times()

    def append(self, snap: Snapshot) -> bool:
        """Add the snapshot's tick (once per tick; none from the past, ``snap.in_past``; a
        time going back, a branch or a reset, drops the rows from that time on)."""
        last = snap.last
        if last is None or not self._rows.admit(last.time, snap.in_past):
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
        b = snap.b.last if snap.b is not None else None
        if b is None or b.time != last.time:
            b = last  # no B: B is a copy of A, sharing its past (and uPlot needs no NaN)
        tau_b, q_b = np.array((b.tau_total, b.tau_gc)), b.q_joints.copy()
        self._rows.add(last.time, (np.array(rows), last.q_joints.copy(), tau_b, q_b))
        return True

    def series(
        self, joint: int, *, with_b: bool = False, center: float | None = None
    ) -> tuple[np.ndarray, ...]:
        """uPlot data for one joint: (t, then one array per group, then with ``with_b`` B's
        :data:`B_GROUPS`), the last WINDOW_S (or the WINDOW_S around ``center`` [s])."""
        n_b = len(B_GROUPS) if with_b else 0
        if not len(self._rows):
            return (np.zeros(0), *[np.zeros(0) for _ in range(len(self.groups) + n_b)])
        t = self._rows.times()
        keep = plot_window(t, center)
        rows = [r for r, k in zip(self._rows.rows(), keep, strict=True) if k]
        tau = np.array([r[0][:, joint] for r in rows])
        out = [t[keep], *[tau[:, g] for g in range(len(self.groups))]]
        if with_b:
            tau_b = np.array([r[2][:, joint] for r in rows])
            out += [tau_b[:, g] for g in range(n_b)]
        return tuple(out)

    def angles(self, joint: int, center: float | None = None) -> tuple[np.ndarray, ...]:
        """uPlot data of one joint's angle [rad]: (t, A's, B's), windowed as :meth:`series`."""
        if not len(self._rows):
            return (np.zeros(0), np.zeros(0), np.zeros(0))
        t = self._rows.times()
        keep = plot_window(t, center)
        rows = [r for r, k in zip(self._rows.rows(), keep, strict=True) if k]
        q_a = np.array([r[1][joint] for r in rows])
        q_b = np.array([r[3][joint] for r in rows])
        return (t[keep], q_a, q_b)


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
    "B_COLORS",
    "B_DASH",
    "B_GROUPS",
    "CURSOR_SERIES",
    "EXTRA_COLORS",
    "GROUP_EXTRA",
    "PlotPool",
    "TimedRows",
    "TorqueHistory",
    "group_color",
    "group_label",
    "plot_window",
    "projection_svg",
    "with_cursor",
]
