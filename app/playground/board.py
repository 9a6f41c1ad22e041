"""The weights board: Eq. 1's weights, every one visible at once, with each attractor's share.

One row per attractor of the running scene (open on load): its enable switch (labelled with
its name and its share of the attractors' torque right now), a log-scale weight slider whose
label shows the weight itself (``w 0.10``; the slider's own number box, which would show the
log10 exponent, is hidden by a page style scoped to these sliders) and a bar of the share in
the attractor's colour. The controls are made and bound by
:class:`~wbmc.app.playground.panels.AttractorPanels`; this module holds the board's looks and its
live update (:class:`ShareBars`, from snapshots, in the render thread).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbmc.attractors import Param, attractor_class
from wbmc.loop import AttractorView, Snapshot
from wbmc.teaching import CANCEL_MIN_NM, torque_cancellations, torque_shares

BOARD_TITLE = "Weights (Eq. 1: tau = tau_GC + sum_k w_k tau_k)"
SHARE_STEP = 0.01  # a share shown changes by at least this much before the page is updated


def site_name(view: AttractorView) -> str:
    """What the page calls a per-site attractor's site: the model's label (``wbmc:label:<site>``,
    e.g. "left hand"), else the site's name."""
    return view.site_label or str(view.values.get("site") or "")


def short_site_name(view: AttractorView) -> str:
    """The board's short form: a label's first letter ("left hand" -> "L"), else the site."""
    return view.site_label[:1].upper() if view.site_label else site_name(view)


def row_name(view: AttractorView) -> str:
    """The attractor's short name on the board (per-site attractors: with their site)."""
    cls = attractor_class(view.kind)
    short = cls.short or view.kind
    site = view.values.get("site")
    return f"{short} {short_site_name(view)}" if cls.per_site and site else short


def enable_label(view: AttractorView, share: float | None, cancelled: float = 0.0) -> str:
    """The enable switch's label: the name, and the share of the torque when known; with the
    fraction the other attractors cancel when that is shown (``MinEff 49%, cancelled 98%``)."""
    name = row_name(view)
    if share is None:
        return name
    text = f"{name} {100.0 * share:.0f}%"
    return f"{text}, cancelled {100.0 * cancelled:.0f}%" if cancelled > 0.0 else text


def weight_label(weight: float) -> str:
    """The weight slider's label: the weight itself (the slider moves in log10 w)."""
    return f"w {weight:.3g}"


def weight_marks(p: Param) -> tuple[tuple[float, str], ...]:
    """Decade marks of a log weight slider, labelled with the weights (0.001 ... 10)."""
    rng = p.gui_range
    assert rng is not None
    lo, hi = math.log10(rng[0]), math.log10(rng[1])
    return tuple((float(e), f"{10.0**e:g}") for e in range(math.ceil(lo), int(hi) + 1))


def hide_number_boxes_css(slider_ids: list[str]) -> str:
    """A page style hiding the number box beside each of these sliders (viser draws a slider
    as ``<Slider id=uuid>`` followed by its number box in one row)."""
    rules = ",".join(f'[id="{uid}"] ~ *' for uid in slider_ids)
    return f"<style>{rules} {{ display: none !important; }}</style>" if rules else ""


def rgb(color: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` -> (r, g, b)."""
    return (int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16))


def edited(snap: Snapshot) -> Snapshot:
    """The fields of the robot the board edits: ``snap.b`` while a comparison edits robot B,
    else ``snap`` (robot A)."""
    return snap.b if snap.editing == "b" and snap.b is not None else snap


def editing_text(snap: Snapshot) -> str:
    """The line above the board while comparing (markdown), "" without a comparison."""
    if snap.b is None:
        return ""
    if snap.editing == "b":
        return "**Board: editing B** (the see-through robot); pushes act on both"
    return "**Board: editing A**; robot B keeps its settings; pushes act on both"


class EditedRobot:
    """When the board should show the edited robot's values again: the robot it
    edits changed (the A/B switch), a comparison started or ended, a kept moment is shown at
    another time (a scrub) or the past is left (a scrub to the newest moment, a branch). Never
    otherwise, so a control being dragged is not written over; a reset or scene switch is the
    board's ``on_reset`` (only noted here)."""

    def __init__(self) -> None:
        self._key: tuple[int, bool, str, bool] | None = None  # resets, comparing, edits, past
        self._time = math.nan  # [s] the sim time last seen

    def rewrite(self, snap: Snapshot) -> tuple[AttractorView, ...] | None:
        """The attractor values to show now (of :func:`edited`), or None: nothing to do."""
        comparing = snap.b is not None
        key = (snap.resets, comparing, snap.editing if comparing else "a", snap.in_past)
        last_key, last_time = self._key, self._time
        self._key, self._time = key, snap.sim_time
        if last_key is None or key[0] != last_key[0]:
            return None
        if key != last_key or (snap.in_past and snap.sim_time != last_time):
            return edited(snap).attractors
        return None


class ShareBars:
    """Keeps the board's share bars, switch labels and weight labels in step with the
    snapshots (render thread only); writes a control only when what it shows changed."""

    def __init__(self) -> None:
        self.rows: dict[str, tuple[Any, Any, Any]] = {}  # name -> (switch, slider, bar)
        # name -> (share, cancelled fraction, weight) on the page
        self._shown: dict[str, tuple[float, float, float]] = {}

    def set_rows(self, rows: dict[str, tuple[Any, Any, Any]]) -> None:
        self.rows = rows
        self._shown = {}

    def update(self, snap: Snapshot) -> None:
        names = [n for n in self.rows if snap.last is None or n in snap.last.tau_attractors]
        if snap.last is not None and names:
            shares = torque_shares(snap.last.tau_attractors, names)
            fractions, peaks = torque_cancellations(snap.last.tau_attractors, names)
            # a cancellation is shown where an attractor is held off by > CANCEL_MIN_NM
            cancels = np.where(peaks > CANCEL_MIN_NM, fractions, 0.0)
        else:
            shares = cancels = np.zeros(len(names))
        for name, share, cancel in zip(names, shares, cancels, strict=True):
            view = snap.attractor(name)
            if view is None:
                continue
            switch, slider, bar = self.rows[name]
            weight = float(view.values["weight"])
            old_share, old_cancel, old_weight = self._shown.get(name, (math.nan,) * 3)
            if not abs(share - old_share) < SHARE_STEP:
                bar.value = float(100.0 * share)
            else:
                share = old_share
            if (cancel > 0.0) == (old_cancel > 0.0) and abs(cancel - old_cancel) < SHARE_STEP:
                cancel = old_cancel  # (shown or hidden as before, within the step)
            if (share, cancel) != (old_share, old_cancel):
                switch.label = enable_label(view, float(share), float(cancel))
            if weight != old_weight:
                slider.label = weight_label(weight)
            self._shown[name] = (float(share), float(cancel), weight)


__all__ = [
    "BOARD_TITLE",
    "EditedRobot",
    "ShareBars",
    "edited",
    "editing_text",
    "enable_label",
    "hide_number_boxes_css",
    "rgb",
    "row_name",
    "short_site_name",
    "site_name",
    "weight_label",
    "weight_marks",
]
