"""Overlays: the playground's markers (support polygon, CoM projection, centre of pressure,
push arrow, contact points) as named viser nodes under one root, created once and updated in
place, each value sent only when it changes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import viser
from wbmc.app.scene_view import RGB
from wbmc.app.viser_internals import pose_parts

_UNSET = object()  # (no value written yet)
_WRITTEN_PROPS = ("visible", "points", "position")  # what the setters write every frame


class Overlays:
    """Named marker nodes under one root, created on first use and updated in place.

    Every setter hides its node when given ``None`` (or too few points), so the playground can
    call each one every frame. Colours are 8-bit RGB tuples (or float RGB in [0, 1]).
    """

    def __init__(self, server: viser.ViserServer, root: str = "/overlays") -> None:
        self.server = server
        self.root_name = root.rstrip("/") or "/overlays"
        self.root = server.scene.add_frame(self.root_name, show_axes=False)
        self.nodes: dict[str, viser.SceneNodeHandle] = {}
        self._shape: dict[str, tuple[object, ...]] = {}
        self._written: dict[tuple[str, str], object] = {}  # (node, prop): the value last set

    def _path(self, name: str) -> str:
        return f"{self.root_name}/{name.strip('/')}"

    def hide(self, name: str) -> None:
        """Hide the node ``name`` if it exists."""
        node = self.nodes.get(name)
        if node is not None:
            self._write(name, node, "visible", False)

    def remove(self, name: str) -> None:
        """Remove the node ``name`` if it exists."""
        node = self.nodes.pop(name, None)
        self._shape.pop(name, None)
        self._forget(name)
        if node is not None:
            node.remove()

    def _write(self, name: str, node: viser.SceneNodeHandle, prop: str, value: object) -> None:
        """``node.<prop> = value`` unless that is the value last set: viser's own check costs
        a type-hint lookup and an ``allclose`` per assignment, every frame of every page."""
        key = (name, prop)
        last = self._written.get(key, _UNSET)
        if isinstance(value, np.ndarray):
            if isinstance(last, np.ndarray) and last.shape == value.shape:
                if np.array_equal(last, value):
                    return
            value = value.copy()
        elif last is not _UNSET and last == value:
            return
        if prop == "position":
            self._position(node, value)  # type: ignore[arg-type]
        else:
            setattr(node, prop, value)
        self._written[key] = value

    @staticmethod
    def _position(node: viser.SceneNodeHandle, p: np.ndarray) -> None:
        """``node.position = p`` as viser's setter does it (the node's state, a
        ``SetPositionMessage`` queued) minus its cast and ``allclose`` (:meth:`_write` has
        tested the change): a marker's position changes every frame."""
        parts = pose_parts([node])
        impl = parts.impls[0]
        if impl.removed:
            raise RuntimeError(f"overlay node {impl.name!r} was removed")
        impl.position[:] = p
        parts.queues[0](parts.set_position(impl.name, (float(p[0]), float(p[1]), float(p[2]))))

    def _reuse(self, name: str, shape: tuple[object, ...]) -> viser.SceneNodeHandle | None:
        """The existing node if it was built with the same ``shape`` key, else None (and the
        stale node is removed)."""
        node = self.nodes.get(name)
        if node is not None and self._shape.get(name) == shape:
            return node
        if node is not None:
            self.remove(name)
        return None

    def _store(
        self, name: str, shape: tuple[object, ...], node: viser.SceneNodeHandle
    ) -> viser.SceneNodeHandle:
        self.nodes[name] = node
        self._shape[name] = shape
        self._forget(name)  # (a new node: set as it was made)
        return node

    def _forget(self, name: str) -> None:
        """Forget the values last written to node ``name`` (it is gone or new)."""
        for prop in _WRITTEN_PROPS:
            self._written.pop((name, prop), None)

    def set_line_loop(
        self,
        name: str,
        points_xyz: np.ndarray | Sequence[Sequence[float]] | None,
        color: RGB | tuple[float, float, float] = (230, 90, 30),
        *,
        thickness: float = 0.006,
    ) -> viser.SceneNodeHandle | None:
        """A closed polyline through ``points_xyz`` (k x 3, or k x 2 drawn at z=0), e.g. the
        support polygon. Hidden for None or fewer than 2 points."""
        pts = None if points_xyz is None else np.asarray(points_xyz, dtype=np.float32)
        if pts is None or pts.ndim != 2 or len(pts) < 2:
            self.hide(name)
            return None
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.full(len(pts), 0.002, dtype=np.float32)])
        segments = np.stack([pts, np.roll(pts, -1, axis=0)], axis=1)  # k x 2 x 3
        shape = ("loop", len(pts), color, thickness)
        node = self._reuse(name, shape)
        if node is None:
            node = self.server.scene.add_line_segments(
                self._path(name), segments, colors=color, thickness=thickness
            )
            return self._store(name, shape, node)
        self._write(name, node, "points", segments)
        self._write(name, node, "visible", True)
        return node

    def set_point(
        self,
        name: str,
        xyz: np.ndarray | Sequence[float] | None,
        color: RGB | tuple[float, float, float] = (220, 40, 40),
        radius: float = 0.012,
    ) -> viser.SceneNodeHandle | None:
        """A sphere of ``radius`` [m] at ``xyz``, e.g. the CoM ground projection or the centre
        of pressure. Hidden for None."""
        if xyz is None:
            self.hide(name)
            return None
        p = np.asarray(xyz, dtype=float).reshape(3)
        shape = ("point", color, radius)
        node = self._reuse(name, shape)
        if node is None:
            node = self.server.scene.add_icosphere(
                self._path(name),
                radius=radius,
                color=color,
                subdivisions=2,
                position=tuple(p),
                cast_shadow=False,
            )
            return self._store(name, shape, node)
        self._write(name, node, "position", p)
        self._write(name, node, "visible", True)
        return node

    def set_points(
        self,
        name: str,
        points: np.ndarray | Sequence[Sequence[float]] | None,
        color: RGB | tuple[float, float, float] = (250, 200, 40),
        size: float = 0.015,
    ) -> viser.SceneNodeHandle | None:
        """A point cloud (k x 3) with points of ``size`` [m], e.g. contact points. Hidden for
        None or zero points."""
        pts = None if points is None else np.asarray(points, dtype=np.float32).reshape(-1, 3)
        if pts is None or len(pts) == 0:
            self.hide(name)
            return None
        shape = ("points", len(pts), color, size)
        node = self._reuse(name, shape)
        if node is None:
            node = self.server.scene.add_point_cloud(
                self._path(name),
                pts,
                colors=color,
                point_size=size,
                point_shape="circle",
                precision="float32",
            )
            return self._store(name, shape, node)
        self._write(name, node, "points", pts)
        self._write(name, node, "visible", True)
        return node

    def set_arrow(
        self,
        name: str,
        origin: np.ndarray | Sequence[float] | None,
        vector: np.ndarray | Sequence[float] | None,
        color: RGB | tuple[float, float, float] = (230, 40, 160),
        *,
        scale: float = 1.0,
        shaft_radius: float = 0.008,
        head_radius: float = 0.02,
        head_length: float = 0.05,
    ) -> viser.SceneNodeHandle | None:
        """An arrow from ``origin`` along ``scale * vector`` (e.g. a push force, with
        ``scale`` in m/N). Hidden when ``vector`` (or ``origin``) is None or near zero."""
        if origin is None or vector is None:
            self.hide(name)
            return None
        o = np.asarray(origin, dtype=np.float32).reshape(3)
        v = np.asarray(vector, dtype=np.float32).reshape(3) * np.float32(scale)
        if float(np.linalg.norm(v)) < 1e-6:
            self.hide(name)
            return None
        points = np.stack([o, o + v])[None]  # 1 x 2 x 3
        shape = ("arrow", color, shaft_radius, head_radius, head_length)
        node = self._reuse(name, shape)
        if node is None:
            node = self.server.scene.add_arrows(
                self._path(name),
                points,
                colors=color,
                shaft_radius=shaft_radius,
                head_radius=head_radius,
                head_length=head_length,
            )
            return self._store(name, shape, node)
        self._write(name, node, "points", points)
        self._write(name, node, "visible", True)
        return node
