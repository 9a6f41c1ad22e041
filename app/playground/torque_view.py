"""Joint torques and sole forces drawn as line segments in the playground's viser scene.

Each actuated joint's torque is an arc around the joint's hinge axis: radius ``radius`` [m],
in the plane through the joint anchor perpendicular to the axis, sweeping an angle
proportional to ``|tau|`` in the torque's sense (right-hand rule about the axis), with a
chevron arrowhead at its end. The contact forces of each sole are summed into one arrow at
the sole's centre of pressure.

The geometry (:func:`joint_frames`, :func:`torque_arcs`, :func:`dominant`,
:func:`sole_forces`, :func:`arrow_segments`, :func:`hex_to_rgb`) is numpy only; the thin
:class:`TorqueView` sends what the caller (the render thread) computed, one line-segments
message per layer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np
import viser

RGB = tuple[int, int, int]

MAX_ARC_ANGLE = np.radians(330.0)  # [rad] an arc stops short of a full turn, to stay readable
NEAR_Z = 0.9  # |axis . z| above this: the arcs start from world x instead of world z
HEAD_FRACTION = 0.35  # arrowhead wing length, as a fraction of the arc radius
HEAD_HALF_ANGLE = np.radians(30.0)  # [rad] between each wing and the tangent

_NO_SEGMENTS = np.zeros((0, 2, 3))
_NO_SEGMENTS.setflags(write=False)
_NO_INDEX = np.zeros(0, dtype=int)
_NO_INDEX.setflags(write=False)
_X, _Z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` row by row ((k, 3) or (3,) each, broadcast): ``np.cross``'s values (the same
    products and differences, bit for bit) without its axis handling, which costs ~15 us a
    call on the few rows a frame draws."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def joint_frames(
    model: mujoco.MjModel, data: mujoco.MjData, joint_ids: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World anchors (n, 3) [m] and unit axes (n, 3) of the hinge joints ``joint_ids``.

    Read from ``data.xanchor`` / ``data.xaxis``, which ``mj_forward`` / ``mj_step`` (their
    kinematics stage) fill; ``model`` is there to check the ids. Copies, safe to keep.
    """
    ids = np.asarray(joint_ids, dtype=int).reshape(-1)
    if ids.size and (ids.min() < 0 or ids.max() >= model.njnt):
        raise ValueError(f"joint ids must be in [0, {model.njnt}), got {ids.tolist()}")
    anchors = np.array(data.xanchor[ids], dtype=float)
    axes = np.array(data.xaxis[ids], dtype=float)
    norms = np.linalg.norm(axes, axis=1, keepdims=True)
    return anchors, axes / np.where(norms > 0.0, norms, 1.0)


def reference_directions(axes: np.ndarray) -> np.ndarray:
    """Each arc's start direction (n, 3): world z made perpendicular to the axis, or world x
    when the axis is within ~26 deg of z (``|axis_z| > NEAR_Z``). Unit, in the joint plane."""
    a = np.asarray(axes, dtype=float).reshape(-1, 3)
    ref = np.zeros_like(a)
    near_z = np.abs(a[:, 2]) > NEAR_Z
    ref[~near_z, 2] = 1.0
    ref[near_z, 0] = 1.0
    u = ref - np.sum(ref * a, axis=1, keepdims=True) * a
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def torque_arcs(
    anchors: np.ndarray,
    axes: np.ndarray,
    tau: np.ndarray,
    *,
    tau_full_circle: float,
    radius: float,
    min_tau: float = 0.1,
    segments_per_turn: int = 48,
    max_angle: float = MAX_ARC_ANGLE,
) -> tuple[np.ndarray, np.ndarray]:
    """One arc with an arrowhead per joint, turning in its torque's sense.

    Joint ``i``'s arc lies in the plane through ``anchors[i]`` perpendicular to the unit
    ``axes[i]``, at ``radius`` [m] from the anchor. It starts in the direction
    :func:`reference_directions` gives and sweeps ``min(|tau| / tau_full_circle * 2 pi,
    max_angle)`` [rad], counter-clockwise seen from the axis tip for ``tau > 0`` (the
    right-hand rule), clockwise for ``tau < 0``. A chevron (two segments from the arc's end
    point, back along the tangent, one wing either side of the circle) points along the
    rotation. Joints with ``|tau| < min_tau`` (or zero) draw nothing.

    Args:
        anchors: (n, 3) [m] joint anchors, e.g. from :func:`joint_frames`.
        axes: (n, 3) unit joint axes.
        tau: (n,) [N m] joint torques.
        tau_full_circle: torque drawn as a full turn [N m], > 0.
        radius: arc radius [m], > 0.
        min_tau: smallest drawn ``|tau|`` [N m].
        segments_per_turn: chords per full turn (an arc has at least one).
        max_angle: largest swept angle [rad].

    Returns:
        ``(segments (m, 2, 3), joint (m,))``: the line segments and, per segment, the index of
        its joint in ``0..n-1``. Joint by joint in increasing index: the arc's chords from
        start to end, then the arrowhead's two wings (each from the arc's end point).
    """
    if tau_full_circle <= 0.0 or radius <= 0.0:
        raise ValueError(f"tau_full_circle and radius must be > 0, got {tau_full_circle}, {radius}")
    p = np.asarray(anchors, dtype=float).reshape(-1, 3)
    a = np.asarray(axes, dtype=float).reshape(-1, 3)
    t = np.asarray(tau, dtype=float).reshape(-1)
    if not len(p) == len(a) == len(t):
        raise ValueError(f"anchors, axes, tau: {len(p)}, {len(a)}, {len(t)} joints")
    mag = np.abs(t)
    drawn = np.flatnonzero((mag >= min_tau) & (mag > 0.0) & np.isfinite(t))
    if drawn.size == 0:
        return _NO_SEGMENTS, _NO_INDEX

    p, a, sense = p[drawn], a[drawn], np.sign(t[drawn])
    sweep = np.minimum(mag[drawn] / tau_full_circle * 2.0 * np.pi, max_angle)
    u = reference_directions(a)
    v = cross3(a, u) * sense[:, None]  # u -> v turns in the torque's sense
    chords = np.maximum(1, np.ceil(segments_per_turn * sweep / (2.0 * np.pi)).astype(int))

    block = chords + 2  # rows per joint: chords, then two wings
    start = np.concatenate([[0], np.cumsum(block)[:-1]])
    total = int(block.sum())
    segments = np.empty((total, 2, 3))

    # Chords: joint k's j-th goes from angle j / n_k * sweep_k to (j + 1) / n_k * sweep_k.
    owner = np.repeat(np.arange(len(drawn)), chords)
    j = np.arange(owner.size) - np.repeat(np.cumsum(chords) - chords, chords)
    frac = np.stack([j, j + 1], axis=1) / chords[owner, None]  # (c, 2)
    ang = frac * sweep[owner, None]
    pts = p[owner, None] + radius * (
        np.cos(ang)[..., None] * u[owner, None] + np.sin(ang)[..., None] * v[owner, None]
    )
    segments[start[owner] + j] = pts

    # Arrowhead at the end point: two wings back along the tangent, either side of the circle.
    c, s = np.cos(sweep)[:, None], np.sin(sweep)[:, None]
    radial = c * u + s * v
    tangent = -s * u + c * v
    end = p + radius * radial
    wing = HEAD_FRACTION * radius
    back = -np.cos(HEAD_HALF_ANGLE) * wing * tangent
    side = np.sin(HEAD_HALF_ANGLE) * wing * radial
    segments[start + chords, 0] = end
    segments[start + chords, 1] = end + back + side
    segments[start + chords + 1, 0] = end
    segments[start + chords + 1, 1] = end + back - side
    return segments, np.repeat(drawn, block)


def dominant(tau_by_group: Mapping[str, np.ndarray], names: Sequence[str]) -> np.ndarray:
    """Per joint, the index into ``names`` of the group with the largest ``|torque|`` (the
    first on ties), -1 where every group's torque is 0.

    ``tau_by_group`` maps a group name to its (weighted) torque (n,); a name of ``names``
    missing from it counts as zero torque. Empty ``(0,)`` when no group of ``names`` is there.
    """
    present = [
        np.asarray(tau_by_group[k], dtype=float).reshape(-1) for k in names if k in tau_by_group
    ]
    if not present:
        return np.zeros(0, dtype=int)
    n = present[0].size
    stack = np.zeros((len(names), n))
    for i, k in enumerate(names):
        if k in tau_by_group:
            stack[i] = np.asarray(tau_by_group[k], dtype=float).reshape(n)
    mag = np.abs(stack)
    best = np.argmax(mag, axis=0)  # the first maximum
    return np.where(mag.max(axis=0) > 0.0, best, -1)


def sole_forces(
    points: np.ndarray, forces: np.ndarray, feet: np.ndarray
) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Per foot, ``(foot id, centre of pressure (3,) [m], resultant force (3,) [N])``.

    ``points`` (m, 3) and ``forces`` (m, 3) are the contacts (e.g.
    ``SoleContacts.forces(model, data)``), ``feet`` (m,) the foot id of each. The resultant
    is the sum of the foot's forces; the centre of pressure the mean of its points weighted
    by the forces' z (normal) components, or the plain mean when those sum to <= 0. Feet in
    increasing id order; an empty list without contacts.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    f = np.asarray(forces, dtype=float).reshape(-1, 3)
    ids = np.asarray(feet).reshape(-1)
    if not len(pts) == len(f) == len(ids):
        raise ValueError(f"points, forces, feet: {len(pts)}, {len(f)}, {len(ids)} contacts")
    out: list[tuple[int, np.ndarray, np.ndarray]] = []
    for foot in sorted(set(ids.tolist())):  # (np.unique's sort costs more on a few ids)
        mine = ids == foot
        p, fk = pts[mine], f[mine]
        w = fk[:, 2]
        wsum = float(w.sum())
        cop = (w @ p) / wsum if wsum > 0.0 else p.mean(axis=0)
        out.append((int(foot), cop, fk.sum(axis=0)))
    return out


def arrow_segments(tails: np.ndarray, vectors: np.ndarray, head: float = 0.03) -> np.ndarray:
    """Arrows as line segments (3k, 2, 3): per arrow its shaft ``tail -> tail + vector``, then
    two arrowhead wings from the tip, ``head`` [m] long (at most half the arrow), 30 deg off
    the shaft. The wings lie in the plane of the shaft and world z (a near-vertical arrow's in
    the plane of the shaft and world y). Arrows shorter than 1e-9 m are left out."""
    o = np.asarray(tails, dtype=float).reshape(-1, 3)
    vec = np.asarray(vectors, dtype=float).reshape(-1, 3)
    if len(o) != len(vec):
        raise ValueError(f"tails, vectors: {len(o)}, {len(vec)} arrows")
    length = np.linalg.norm(vec, axis=1)
    keep = length > 1e-9
    o, vec, length = o[keep], vec[keep], length[keep]
    if len(o) == 0:
        return _NO_SEGMENTS
    d = vec / length[:, None]
    side = cross3(d, _Z)
    vertical = np.linalg.norm(side, axis=1) < 0.1
    side[vertical] = cross3(d[vertical], _X)
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    normal = cross3(side, d)  # in the plane of d and z (or y), perpendicular to d
    h = np.minimum(head, 0.5 * length)[:, None]
    tip = o + vec
    back = tip - np.cos(HEAD_HALF_ANGLE) * h * d
    out = np.empty((len(o), 3, 2, 3))
    out[:, 0, 0], out[:, 0, 1] = o, tip
    out[:, 1, 0], out[:, 1, 1] = tip, back + np.sin(HEAD_HALF_ANGLE) * h * normal
    out[:, 2, 0], out[:, 2, 1] = tip, back - np.sin(HEAD_HALF_ANGLE) * h * normal
    return out.reshape(-1, 2, 3)


def hex_to_rgb(color: str) -> RGB:
    """``"#rrggbb"`` (or ``"rrggbb"``, ``"#rgb"``) -> an 8-bit RGB tuple."""
    h = color.strip().removeprefix("#")
    if len(h) == 3:
        h = "".join(ch * 2 for ch in h)
    if len(h) != 6:
        raise ValueError(f"not a hex colour: {color!r}")
    try:
        r, g, b = (int(h[i : i + 2], 16) for i in (0, 2, 4))
    except ValueError:
        raise ValueError(f"not a hex colour: {color!r}") from None
    return (r, g, b)


class TorqueView:
    """The torque arcs and sole-force arrows, each layer one line-segments node under ``root``
    (``<root>/arcs``, ``<root>/forces``), added on the first draw and then updated in place
    (its points and colours: a new node, and viser's per-handle set-up, every frame cost the
    server more than the drawing). The caller decides what to draw and when."""

    def __init__(
        self,
        server: viser.ViserServer,
        root: str = "/torques",
        *,
        thickness: float = 0.005,
        arrow_thickness: float = 0.006,
    ) -> None:
        """Args: the server; the scene path of the root node; the arcs' and the arrows'
        line thickness [m] (world units, like :class:`wbmc.app.overlay_nodes.Overlays`)."""
        self.server = server
        self.root_name = root.rstrip("/") or "/torques"
        self.root = server.scene.add_frame(self.root_name, show_axes=False)
        self.thickness = float(thickness)
        self.arrow_thickness = float(arrow_thickness)
        self.arcs: viser.LineSegmentsHandle | None = None
        self.arrows: viser.LineSegmentsHandle | None = None

    def draw(self, segments: np.ndarray, colors: np.ndarray) -> None:
        """Draw the arcs: ``segments`` (m, 2, 3) [m] with one colour per segment ``colors``
        (m, 3) uint8 (e.g. a palette indexed by :func:`torque_arcs`' joint index). Hides the
        arcs when ``m == 0``."""
        seg = np.asarray(segments, dtype=np.float32).reshape(-1, 2, 3)
        if len(seg) == 0:
            self.hide_arcs()
            return
        col = np.asarray(colors, dtype=np.uint8).reshape(-1, 3)
        if len(col) != len(seg):
            raise ValueError(f"{len(seg)} segments but {len(col)} colours")
        self.arcs = self._segments(
            self.arcs, "arcs", seg, np.repeat(col[:, None, :], 2, axis=1), self.thickness
        )

    def draw_arrows(self, segments: np.ndarray, color: RGB | np.ndarray) -> None:
        """Draw the force arrows (segments from :func:`arrow_segments`) in one ``color``;
        hides them when there are none."""
        seg = np.asarray(segments, dtype=np.float32).reshape(-1, 2, 3)
        if len(seg) == 0:
            self.hide_arrows()
            return
        rgb = np.asarray(color).reshape(3).astype(np.uint8)
        colors = np.broadcast_to(rgb, seg.shape).copy()
        self.arrows = self._segments(self.arrows, "forces", seg, colors, self.arrow_thickness)

    def _segments(
        self,
        handle: viser.LineSegmentsHandle | None,
        name: str,
        points: np.ndarray,
        colors: np.ndarray,
        thickness: float,
    ) -> viser.LineSegmentsHandle:
        """The layer's node showing ``points`` (m, 2, 3) in ``colors`` (m, 2, 3): the first
        time added, then its props set (viser sends only the ones that changed)."""
        if handle is None:
            return self.server.scene.add_line_segments(
                f"{self.root_name}/{name}", points=points, colors=colors, thickness=thickness
            )
        handle.points = points
        handle.colors = colors
        handle.visible = True
        return handle

    def hide_arcs(self) -> None:
        if self.arcs is not None:
            self.arcs.visible = False

    def hide_arrows(self) -> None:
        if self.arrows is not None:
            self.arrows.visible = False

    def hide(self) -> None:
        """Hide the arcs and the arrows (the next draw shows them again)."""
        self.hide_arcs()
        self.hide_arrows()
