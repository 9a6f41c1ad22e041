"""Render a MuJoCo model in a viser scene: one frame per body, one primitive per geom.

:class:`RobotView` builds the scene once (boxes, spheres, cylinders, ellipsoids, capsules and
meshes, coloured from their MuJoCo material) and then moves only the body frames, so a frame
update costs one position and one orientation message per body. :class:`Overlays` draws the
playground's markers (support polygon, CoM projection, centre of pressure, push arrow, contact
points) as named nodes that are created once and updated in place. :func:`setup_stage` adds the
floor, lights and initial camera.

``examples/robot_view.py`` shows them live: COMAN held at keyframe ``stand`` by a joint PD.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np
import viser
from wbmc.app.viser_internals import ViserInternalsChanged, pose_parts

log = logging.getLogger(__name__)

RGB = tuple[int, int, int]
EnvironmentMap = Literal[
    "apartment", "city", "dawn", "forest", "lobby", "night", "park", "studio", "sunset", "warehouse"
]

# MuJoCo geom types (mjtGeom), as plain ints so the code below reads without the enum.
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_ELLIPSOID = int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_MESH = int(mujoco.mjtGeom.mjGEOM_MESH)

# Default viewpoint for COMAN (~1.0 m tall, CoM at ~0.54 m) standing at the origin, z up,
# facing +x: from its front right, slightly above, the robot about half the view's height.
CAMERA_POSITION = (1.7, -1.3, 0.95)
CAMERA_LOOK_AT = (0.0, 0.0, 0.45)
CAMERA_FOV = np.radians(50.0)  # vertical [rad]; viser's default is 75 degrees
SUN_POSITION = (2.0, 1.3, 3.2)  # the sun shines from here toward the origin


def rgba_to_rgb255(rgba: np.ndarray) -> RGB:
    """MuJoCo float RGBA in [0, 1] -> an 8-bit RGB tuple."""
    rgb = np.clip(np.asarray(rgba, dtype=float)[:3], 0.0, 1.0)
    r, g, b = (int(round(255.0 * c)) for c in rgb)
    return (r, g, b)


def geom_rgba(model: mujoco.MjModel, geom_id: int) -> np.ndarray:
    """A geom's colour: its material's RGBA if it has a material, else ``geom_rgba``."""
    mat = int(model.geom_matid[geom_id])
    return np.array(model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom_id], dtype=float)


def capsule_mesh(
    radius: float, half_length: float, segments: int = 24, rings: int = 6
) -> tuple[np.ndarray, np.ndarray]:
    """A closed capsule along local z: a cylinder of half length ``half_length`` and two
    hemispherical caps of ``radius`` (MuJoCo's ``size[0]``, ``size[1]``).

    Returns:
        ``(vertices (V x 3) float32, faces (F x 3) uint32)``, counter-clockwise seen from
        outside, with vertices shared between rings so the shading is smooth.
    """
    # Polar angles from the top pole to the bottom pole; the equator ring appears twice (at
    # +half_length and -half_length), which makes the straight cylinder section.
    theta_top = np.linspace(0.0, np.pi / 2, rings + 1)
    theta_bottom = np.linspace(np.pi / 2, np.pi, rings + 1)
    thetas = np.concatenate([theta_top, theta_bottom])
    offsets = np.concatenate([np.full(rings + 1, half_length), np.full(rings + 1, -half_length)])
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)

    verts = [np.array([[0.0, 0.0, half_length + radius]])]
    for theta, dz in zip(thetas[1:-1], offsets[1:-1], strict=True):
        ring = np.stack(
            [
                radius * np.sin(theta) * np.cos(phi),
                radius * np.sin(theta) * np.sin(phi),
                np.full(segments, radius * np.cos(theta) + dz),
            ],
            axis=1,
        )
        verts.append(ring)
    verts.append(np.array([[0.0, 0.0, -half_length - radius]]))
    vertices = np.concatenate(verts)

    n_rings = len(thetas) - 2
    top, bottom = 0, len(vertices) - 1
    faces: list[tuple[int, int, int]] = []
    j = np.arange(segments)
    jn = (j + 1) % segments
    for a, b in zip(j, jn, strict=True):  # top cap fan
        faces.append((top, 1 + a, 1 + b))
    for r in range(n_rings - 1):
        r0, r1 = 1 + r * segments, 1 + (r + 1) * segments
        for a, b in zip(j, jn, strict=True):
            faces.append((r0 + a, r1 + a, r1 + b))
            faces.append((r0 + a, r1 + b, r0 + b))
    last = 1 + (n_rings - 1) * segments
    for a, b in zip(j, jn, strict=True):  # bottom cap fan
        faces.append((bottom, last + b, last + a))
    return vertices.astype(np.float32), np.asarray(faces, dtype=np.uint32)


@dataclass(frozen=True)
class GeomInfo:
    """One rendered geom: its MuJoCo id and name, its body, and its scene node name."""

    geom_id: int
    name: str
    body: str
    node: str


PoseWriter = Callable[[list[int], list[list[float]], list[list[float]]], None]


def _pose_writer(handles: Sequence[viser.SceneNodeHandle]) -> PoseWriter | None:
    """A function setting ``handles[i]``'s position and wxyz like the public setters do (update
    the handle's state, queue ``SetPositionMessage`` / ``SetOrientationMessage``), minus their
    per-call ``np.allclose`` no-change test (:meth:`RobotView.update` tests all bodies at once).

    Uses viser internals (:func:`wbmc.app.viser_internals.pose_parts`); when they are not
    there it says so in the log and returns None, and the caller then uses the public setters
    (the playground refuses to start on such a viser:
    :func:`~wbmc.app.viser_internals.check_installed`).
    """
    try:
        parts = pose_parts(list(handles))
    except ViserInternalsChanged as exc:
        log.warning("robot poses through viser's public setters (slower): %s", exc)
        return None
    impls, queues = parts.impls, parts.queues
    set_pos, set_rot = parts.set_position, parts.set_orientation

    def write(idx: list[int], pos: list[list[float]], quat: list[list[float]]) -> None:
        for i, p, q in zip(idx, pos, quat, strict=True):
            impl = impls[i]
            if impl.removed:
                raise RuntimeError(f"body frame {impl.name!r} was removed")
            impl.position[:] = p
            impl.wxyz[:] = q
            queue = queues[i]
            queue(set_pos(impl.name, (p[0], p[1], p[2])))
            queue(set_rot(impl.name, (q[0], q[1], q[2], q[3])))

    return write


class RobotView:
    """A MuJoCo model drawn in a viser scene, posed by the bodies' world poses.

    Each body with at least one visible geom gets a frame ``<root>/<body>`` (world pose);
    its geoms are children placed at their fixed body-frame offsets. :meth:`update` moves the
    body frames only.

    Attributes:
        root: the root node; ``root.visible = False`` hides the whole robot.
        frames: body name -> frame handle, for the bodies that are drawn.
        geoms: geom node name -> handle of the primitive or mesh.
        geom_info: what was drawn, in geom order.
        body_ids: MuJoCo ids of the drawn bodies, in the order of :attr:`frames`.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        model: mujoco.MjModel,
        root: str = "/robot",
        *,
        hidden_groups: Collection[int] = (4, 5),
        include_planes: bool = False,
        cast_shadow: bool = True,
        fast_path: bool = True,
        opacity: float | None = None,
        color: RGB | None = None,
    ) -> None:
        """Add the model's visible geoms to ``server``'s scene under ``root``.

        Args:
            server: the viser server.
            model: the MuJoCo model.
            root: scene path of the robot's root node.
            hidden_groups: geom groups not drawn (MuJoCo group 4 holds the sites here).
            include_planes: draw plane geoms (e.g. the floor) as thin boxes; off by default,
                :func:`setup_stage` draws the floor.
            cast_shadow: whether the robot's geoms cast shadows.
            fast_path: let :meth:`update` write the frames' poses through viser's internal
                message queue (2-3x faster than the public setters, whose per-call
                ``np.allclose`` dominates); falls back to the public setters when this viser
                lacks the internals.
            opacity: every geom see-through at most this opaque, in (0, 1] (None: the
                materials' own alpha), e.g. 0.35 for robot B of a comparison.
            color: every geom in this colour (None: the materials' colours).
        """
        if opacity is not None and not (isinstance(opacity, (int, float)) and 0 < opacity <= 1):
            raise ValueError(f"opacity must be in (0, 1], got {opacity!r}")
        self.opacity, self.color = opacity, color
        self.server = server
        self.model = model
        self.root_name = root.rstrip("/") or "/robot"
        self.root = server.scene.add_frame(self.root_name, show_axes=False)
        self.frames: dict[str, viser.FrameHandle] = {}
        self.geoms: dict[str, viser.SceneNodeHandle] = {}
        self.geom_info: list[GeomInfo] = []

        hidden = {int(g) for g in hidden_groups}
        body_ids: list[int] = []
        for gid in range(model.ngeom):
            gtype = int(model.geom_type[gid])
            rgba = geom_rgba(model, gid)
            if int(model.geom_group[gid]) in hidden or rgba[3] <= 0.0:
                continue
            if gtype == _PLANE and not include_planes:
                continue
            bid = int(model.geom_bodyid[gid])
            body = model.body(bid).name or f"body{bid}"
            if body not in self.frames:
                # At the world origin until the first update() (the world body stays there).
                self.frames[body] = server.scene.add_frame(
                    f"{self.root_name}/{body}", show_axes=False
                )
                body_ids.append(bid)
            gname = model.geom(gid).name or f"geom{gid}"
            node = f"{self.root_name}/{body}/{gname}"
            handle = self._add_geom(node, gid, gtype, rgba, cast_shadow)
            if handle is None:
                continue
            self.geoms[node] = handle
            self.geom_info.append(GeomInfo(gid, gname, body, node))

        self.body_ids = np.asarray(body_ids, dtype=int)
        self._handles = [self.frames[model.body(b).name or f"body{b}"] for b in body_ids]
        self._fast = _pose_writer(self._handles) if fast_path else None
        n = len(body_ids)
        # Last pose sent, to skip bodies that did not move (NaN: never sent).
        self._last_pos = np.full((n, 3), np.nan)
        self._last_quat = np.full((n, 4), np.nan)

    def _add_geom(
        self, node: str, gid: int, gtype: int, rgba: np.ndarray, cast_shadow: bool
    ) -> viser.SceneNodeHandle | None:
        """Add one geom as a child node of its body frame; None for unsupported types."""
        scene = self.server.scene
        m = self.model
        size = m.geom_size[gid]
        alpha = float(rgba[3]) if self.opacity is None else min(float(rgba[3]), self.opacity)
        common = {
            "wxyz": tuple(float(x) for x in m.geom_quat[gid]),
            "position": tuple(float(x) for x in m.geom_pos[gid]),
            "opacity": None if alpha >= 1.0 else alpha,
            "cast_shadow": cast_shadow,
            "receive_shadow": True,
        }
        color = rgba_to_rgb255(rgba) if self.color is None else self.color
        if gtype == _BOX:
            return scene.add_box(
                node, color=color, dimensions=tuple(2.0 * size), flat_shading=False, **common
            )
        if gtype == _SPHERE:
            return scene.add_icosphere(node, radius=float(size[0]), color=color, **common)
        if gtype == _ELLIPSOID:
            return scene.add_icosphere(
                node, radius=1.0, color=color, scale=tuple(float(s) for s in size), **common
            )
        if gtype == _CYLINDER:
            return scene.add_cylinder(
                node, radius=float(size[0]), height=2.0 * float(size[1]), color=color, **common
            )
        if gtype == _CAPSULE:
            vertices, faces = capsule_mesh(float(size[0]), float(size[1]))
            return scene.add_mesh_simple(node, vertices, faces, color=color, **common)
        if gtype == _MESH:
            mid = int(m.geom_dataid[gid])
            va, vn = int(m.mesh_vertadr[mid]), int(m.mesh_vertnum[mid])
            fa, fn = int(m.mesh_faceadr[mid]), int(m.mesh_facenum[mid])
            return scene.add_mesh_simple(
                node, m.mesh_vert[va : va + vn], m.mesh_face[fa : fa + fn], color=color, **common
            )
        if gtype == _PLANE:
            hx = float(size[0]) if size[0] > 0 else 5.0
            hy = float(size[1]) if size[1] > 0 else 5.0
            common["position"] = tuple(m.geom_pos[gid] - np.array([0.0, 0.0, 0.0005]))
            return scene.add_box(node, color=color, dimensions=(2 * hx, 2 * hy, 0.001), **common)
        return None

    @property
    def visible(self) -> bool:
        """Whether the robot is shown (assignable)."""
        return self.root.visible

    @visible.setter
    def visible(self, value: bool) -> None:
        self.root.visible = bool(value)

    def update(self, xpos: np.ndarray, xquat: np.ndarray, *, tol: float = 1e-6) -> int:
        """Move the body frames to the bodies' world poses.

        Args:
            xpos: ``data.xpos`` (nbody x 3) [m]. Pass a copy when the simulation runs on
                another thread; nothing is kept after the call.
            xquat: ``data.xquat`` (nbody x 4), MuJoCo ``w x y z`` (viser's order too).
            tol: bodies whose position and quaternion moved by at most this are not re-sent.

        Returns:
            The number of body frames whose pose was sent.
        """
        pos = np.asarray(xpos, dtype=float)[self.body_ids]
        quat = np.asarray(xquat, dtype=float)[self.body_ids]
        moved = ~(
            (np.abs(pos - self._last_pos) <= tol).all(axis=1)
            & (np.abs(quat - self._last_quat) <= tol).all(axis=1)
        )
        idx = np.flatnonzero(moved)
        if idx.size == 0:
            return 0
        self._last_pos[idx] = pos[idx]
        self._last_quat[idx] = quat[idx]
        handles = self._handles
        pos_rows = pos[idx].tolist()
        quat_rows = quat[idx].tolist()
        with self.server.atomic():
            if self._fast is not None:
                self._fast(idx.tolist(), pos_rows, quat_rows)
            else:
                for i, p, q in zip(idx.tolist(), pos_rows, quat_rows, strict=True):
                    handle = handles[i]
                    handle.position = p
                    handle.wxyz = q
        return int(idx.size)


SHADOW_OPACITY = 0.35  # of the floor's received shadows


@dataclass
class Stage:
    """Handles of the static scene: floor grid and lights."""

    floor: viser.GridHandle
    sun: viser.DirectionalLightHandle
    fill: viser.HemisphereLightHandle


def setup_stage(
    server: viser.ViserServer,
    *,
    floor_size: float = 8.0,
    camera_position: Sequence[float] = CAMERA_POSITION,
    camera_look_at: Sequence[float] = CAMERA_LOOK_AT,
    camera_fov: float = CAMERA_FOV,
    sun_position: Sequence[float] = SUN_POSITION,
    shadows: bool = True,
    environment_map: EnvironmentMap | None = None,
) -> Stage:
    """Floor, lights and initial camera for a robot standing on z=0 at the origin.

    The floor is a grid drawn on an opaque plane that receives shadows. The lighting is a sun
    (a shadow-casting directional light from the front right, high up) plus a hemisphere fill;
    viser's default lights are turned off. The camera is the viewpoint new clients start at and
    "reset view" returns to.
    """
    scene = server.scene
    scene.set_up_direction("+z")
    scene.configure_default_lights(enabled=False, cast_shadow=False)
    # An HDRI environment adds soft reflections but costs seconds to prepare in a software
    # (SwiftShader) browser; off by default, the sun and the hemisphere fill light the scene.
    if environment_map is None:
        scene.configure_environment_map(None)
    else:
        scene.configure_environment_map(environment_map, environment_intensity=0.25)
    floor = scene.add_grid(
        "/stage/floor",
        width=floor_size,
        height=floor_size,
        plane="xy",
        cell_size=0.1,
        section_size=0.5,
        cell_color=(200, 203, 208),
        section_color=(165, 170, 178),
        cell_thickness=0.8,
        section_thickness=1.0,
        plane_color=(228, 229, 232),
        plane_opacity=1.0,
        shadow_opacity=SHADOW_OPACITY if shadows else 0.0,
        fade_distance=3.0 * floor_size,
        position=(0.0, 0.0, -0.0005),
    )
    # Directional lights shine from their position toward the world origin.
    sun = scene.add_light_directional(
        "/stage/sun",
        intensity=2.6,
        cast_shadow=shadows,
        position=tuple(float(x) for x in sun_position),
    )
    fill = scene.add_light_hemisphere(
        "/stage/fill", sky_color=(225, 232, 245), ground_color=(150, 140, 130), intensity=2.5
    )
    server.initial_camera.position = tuple(float(x) for x in camera_position)
    server.initial_camera.look_at = tuple(float(x) for x in camera_look_at)
    server.initial_camera.up = (0.0, 0.0, 1.0)
    server.initial_camera.fov = float(camera_fov)
    return Stage(floor=floor, sun=sun, fill=fill)
