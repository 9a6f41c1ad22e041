"""The viser rendering of the MuJoCo model (app/scene_view.py), at server level and in Chromium."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
import viser
from browser import (
    SCENE_BOX,
    chromium_page,
    free_port,
    hide_notifications,
    listening_on,
    region_difference,
    screenshot_nonblank,
    wait_for_canvas,
    wait_for_change,
    wait_until_stable,
)
from wbmc.app.overlay_nodes import Overlays
from wbmc.app.scene_view import RobotView, capsule_mesh, geom_rgba, setup_stage

from wbmc.model import load_mujoco

SCREENSHOT = "/tmp/scene_view.png"
MOVED_SCREENSHOT = "/tmp/scene_view_moved.png"


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_mujoco()


@pytest.fixture
def standing(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    return data


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        yield srv
    finally:
        srv.stop()


def _rotz(angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrix and wxyz quaternion of a rotation by ``angle`` about z."""
    c, s = np.cos(angle), np.sin(angle)
    return (
        np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
        np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)]),
    )


def _moved_pose(data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """The standing pose turned 30 degrees about z and shifted by (0.3, -0.2, 0.05) m."""
    rot, q = _rotz(np.radians(30.0))
    xpos = data.xpos @ rot.T + np.array([0.3, -0.2, 0.05])
    xquat = np.empty_like(data.xquat)
    for i, qb in enumerate(data.xquat):
        mujoco.mju_mulQuat(xquat[i], q, qb)
    return xpos, xquat


def test_capsule_mesh_is_closed_and_outward() -> None:
    r, h = 0.03, 0.05
    verts, faces = capsule_mesh(r, h, segments=32, rings=8)
    assert verts.dtype == np.float32 and faces.dtype == np.uint32
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # watertight
    v = verts.astype(float)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0  # > 0: faces wind outward
    exact = np.pi * r**2 * 2 * h + 4.0 / 3.0 * np.pi * r**3
    assert volume == pytest.approx(exact, rel=0.03)
    assert v[:, 2].max() == pytest.approx(h + r) and v[:, 2].min() == pytest.approx(-h - r)
    assert np.abs(np.hypot(v[:, 0], v[:, 1])).max() == pytest.approx(r, rel=1e-6)


def test_robot_view_draws_visible_geoms(server: viser.ViserServer, model: mujoco.MjModel) -> None:
    view = RobotView(server, model)
    drawn = {g.geom_id for g in view.geom_info}
    expected = {
        i
        for i in range(model.ngeom)
        if model.geom_type[i] != mujoco.mjtGeom.mjGEOM_PLANE
        and model.geom_group[i] not in (4, 5)
        and geom_rgba(model, i)[3] > 0
    }
    assert drawn == expected
    assert model.geom("floor").id not in drawn
    assert len(view.frames) == len(view.body_ids) <= model.nbody
    assert all(server.scene.get_handle_by_name(f"/robot/{b}") is not None for b in view.frames)
    # Geoms hang under their body's frame, at the geom's body-frame offset, in material colour.
    pelvis = server.scene.get_handle_by_name("/robot/Waist/pelvis")
    assert pelvis is not None
    np.testing.assert_allclose(pelvis.position, model.geom("pelvis").pos)
    shell = model.mat_rgba[model.material("shell").id]
    assert np.abs(np.array(pelvis.color, dtype=float) - 255 * shell[:3]).max() <= 0.5
    assert isinstance(server.scene.get_handle_by_name("/robot/Waist/hip_bar"), viser.MeshHandle)


@pytest.mark.parametrize("fast_path", [True, False])
def test_update_moves_body_frames(
    server: viser.ViserServer, model: mujoco.MjModel, standing: mujoco.MjData, fast_path: bool
) -> None:
    view = RobotView(server, model, fast_path=fast_path)
    assert (view._fast is not None) == fast_path  # viser 1.1 has the internals we rely on
    assert view.update(standing.xpos.copy(), standing.xquat.copy()) == len(view.frames)
    for name, bid in zip(view.frames, view.body_ids, strict=True):
        # (the public setters skip changes within np.allclose, e.g. 1e-18 -> 0)
        np.testing.assert_allclose(view.frames[name].position, standing.xpos[bid], atol=1e-9)
        np.testing.assert_allclose(view.frames[name].wxyz, standing.xquat[bid], atol=1e-9)

    xpos, xquat = _moved_pose(standing)
    assert view.update(xpos, xquat) == len(view.frames)
    for name, bid in zip(view.frames, view.body_ids, strict=True):
        handle = server.scene.get_handle_by_name(f"/robot/{name}")
        assert handle is view.frames[name]
        np.testing.assert_allclose(handle.position, xpos[bid], atol=1e-12)
        np.testing.assert_allclose(handle.wxyz, xquat[bid], atol=1e-12)
    waist = view.frames["Waist"].position
    np.testing.assert_allclose(waist - standing.xpos[1], [0.3, -0.2, 0.05], atol=1e-3)
    assert view.update(xpos, xquat) == 0  # nothing moved: nothing sent
    xpos[view.body_ids[0]] += 0.01
    assert view.update(xpos, xquat) == 1


class MessageLog:
    """What reaches the server's broadcast buffer: each message, and whether it was queued
    inside an atomic group (``server.atomic()``); ``groups`` counts the outermost groups."""

    def __init__(self, server: viser.ViserServer, monkeypatch: pytest.MonkeyPatch) -> None:
        self.messages: list[tuple[object, bool]] = []
        self.groups = 0
        self._depth = 0
        buffer = server._websock_server.get_message_buffer()
        push, start, end = buffer.push, buffer.atomic_start, buffer.atomic_end

        def logged_push(message) -> None:
            self.messages.append((message, self._depth > 0))
            push(message)

        def logged_start() -> None:
            self.groups += self._depth == 0
            self._depth += 1
            start()

        def logged_end() -> None:
            self._depth -= 1
            end()

        monkeypatch.setattr(buffer, "push", logged_push)
        monkeypatch.setattr(buffer, "atomic_start", logged_start)
        monkeypatch.setattr(buffer, "atomic_end", logged_end)

    def clear(self) -> None:
        self.messages.clear()
        self.groups = 0

    def names(self, kind: type) -> list[str]:
        return sorted(m.name for m, _ in self.messages if isinstance(m, kind))


@pytest.mark.parametrize("fast_path", [True, False])
def test_update_sends_one_atomic_batch_of_frame_poses(
    server: viser.ViserServer,
    model: mujoco.MjModel,
    standing: mujoco.MjData,
    monkeypatch: pytest.MonkeyPatch,
    fast_path: bool,
) -> None:
    """An update is one atomic group of one position and one orientation per moved body frame,
    nothing else: every geom hangs under a frame, none is re-sent. (Its cost: bench/render.py.)"""
    from viser import _messages

    view = RobotView(server, model, fast_path=fast_path)
    frames = sorted(f"/robot/{b}" for b in view.frames)
    assert {f"/robot/{g.body}" for g in view.geom_info} == set(frames)  # every geom rides along
    log = MessageLog(server, monkeypatch)
    rng = np.random.default_rng(0)
    for _ in range(20):
        log.clear()
        xpos = standing.xpos + rng.normal(0.0, 1e-3, standing.xpos.shape)
        xquat = standing.xquat + rng.normal(0.0, 1e-3, standing.xquat.shape)
        xquat /= np.linalg.norm(xquat, axis=1, keepdims=True)
        assert view.update(xpos, xquat) == len(frames)
        assert log.groups == 1 and all(inside for _, inside in log.messages)
        assert log.names(_messages.SetPositionMessage) == frames
        assert log.names(_messages.SetOrientationMessage) == frames
        assert len(log.messages) == 2 * len(frames)

    log.clear()
    moved = view.body_ids[3]  # one body moved and turned: its two messages only
    xpos[moved] += 0.01
    xquat[moved] = _rotz(0.1)[1]
    assert view.update(xpos, xquat) == 1
    assert log.groups == 1 and len(log.messages) == 2
    assert {m.name for m, _ in log.messages} == {f"/robot/{list(view.frames)[3]}"}
    log.clear()
    assert view.update(xpos, xquat) == 0  # nothing moved: nothing sent, no group
    assert log.groups == 0 and log.messages == []


def test_server_binds_loopback_only(server: viser.ViserServer) -> None:
    assert server.get_host() == "127.0.0.1"
    assert listening_on(server.get_port()) == ["127.0.0.1"]


def test_overlays_update_in_place_and_hide(server: viser.ViserServer) -> None:
    ov = Overlays(server)
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    loop = ov.set_line_loop("support", square, (255, 0, 0))
    assert loop is not None and loop.points.shape == (4, 2, 3)
    np.testing.assert_allclose(loop.points[3], [[0, 1, 0], [0, 0, 0]])
    assert ov.set_line_loop("support", square + 1.0, (255, 0, 0)) is loop  # same node, moved
    np.testing.assert_allclose(loop.points[0, 0], [1, 1, 1])
    assert ov.set_line_loop("support", square[:3], (255, 0, 0)) is not loop  # 3 edges: new node
    ov.set_line_loop("support", None)
    assert not ov.nodes["support"].visible

    point = ov.set_point("com", (0.1, 0.2, 0.0), (0, 0, 255), radius=0.02)
    assert point is ov.set_point("com", (0.3, 0.2, 0.0), (0, 0, 255), radius=0.02)
    np.testing.assert_allclose(point.position, [0.3, 0.2, 0.0])
    ov.set_point("com", None)
    assert not point.visible
    ov.set_point("com", (0.0, 0.0, 0.0), (0, 0, 255), radius=0.02)
    assert point.visible

    arrow = ov.set_arrow("push", (0, 0, 0.5), (0, 30.0, 0), scale=0.01)
    assert arrow is not None
    np.testing.assert_allclose(arrow.points[0], [[0, 0, 0.5], [0, 0.3, 0.5]], atol=1e-6)
    ov.set_arrow("push", (0, 0, 0.5), None)
    assert not arrow.visible

    pts = ov.set_points("contacts", np.zeros((8, 3)))
    assert pts is not None and pts.points.shape == (8, 3)
    ov.set_points("contacts", np.zeros((0, 3)))
    assert not pts.visible
    assert server.scene.get_handle_by_name("/overlays/contacts") is pts


def test_overlays_send_a_value_only_when_it_changes(
    server: viser.ViserServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each frame sets every overlay; an unchanged point, polygon or visibility is not sent
    again (viser's own check costs more than the frame's other work), a changed one is: the
    messages the scene queues for the browsers, recorded."""
    from viser import _messages
    from viser._scene_api import SceneApi

    ov = Overlays(server)
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    point = ov.set_point("com", (0.1, 0.2, 0.0))
    loop = ov.set_line_loop("support", square)
    sent: list[tuple[str, object]] = []

    def recording(self, message, _real=SceneApi._queue_scene_message):  # noqa: ANN001
        if isinstance(message, _messages.SetPositionMessage):
            sent.append(("position", message.position))
        elif isinstance(message, _messages.SetSceneNodeVisibilityMessage):
            sent.append(("visible", message.visible))
        elif isinstance(message, _messages.SceneNodeUpdateMessage):
            sent.extend(message.updates.items())
        return _real(self, message)

    monkeypatch.setattr(SceneApi, "_queue_scene_message", recording)
    for _ in range(3):
        ov.set_point("com", (0.1, 0.2, 0.0))
        ov.set_line_loop("support", square)
    firsts = list(sent)
    assert {k for k, _ in firsts} <= {"position", "visible", "points"}  # once each, after made
    sent.clear()
    for _ in range(3):
        ov.set_point("com", (0.1, 0.2, 0.0))
        ov.set_line_loop("support", square)
        ov.hide("com")
        ov.hide("com")
        ov.set_point("com", (0.1, 0.2, 0.0))
    assert [k for k, _ in sent].count("visible") == 6  # off and on again, each time once
    assert not [k for k, _ in sent if k in ("points", "position")]
    sent.clear()
    ov.set_point("com", (0.1, 0.25, 0.0))
    ov.set_line_loop("support", square + 0.5)
    assert [k for k, _ in sent] == ["position", "points"]
    np.testing.assert_allclose(point.position, [0.1, 0.25, 0.0])
    np.testing.assert_allclose(loop.points[0, 0], [0.5, 0.5, 0.5])
    ov.remove("com")
    again = ov.set_point("com", (0.1, 0.25, 0.0))
    assert again is not point and again.visible


def test_robot_view_example_runs() -> None:
    example = Path(__file__).resolve().parents[1] / "examples" / "robot_view.py"
    args = ["--port", str(free_port()), "--seconds", "0.5"]
    run = subprocess.run([sys.executable, str(example), *args], capture_output=True, timeout=300)
    assert run.returncode == 0, run.stderr.decode()[-2000:]


@pytest.mark.browser
def test_robot_drawn_in_chromium(
    server: viser.ViserServer, model: mujoco.MjModel, standing: mujoco.MjData
) -> None:
    setup_stage(server)
    view = RobotView(server, model)
    view.update(standing.xpos.copy(), standing.xquat.copy())
    with chromium_page(f"http://127.0.0.1:{server.get_port()}") as page:
        hide_notifications(page)
        wait_for_canvas(page)
        png, stats = screenshot_nonblank(page)
        with open(SCREENSHOT, "wb") as f:
            f.write(png)
        assert stats.distinct_colors > 500 and stats.std > 10.0, stats
        _, with_robot = wait_until_stable(page)

        # A pose update reaches the browser: turned 30 degrees and shifted, the robot moves.
        view.update(*_moved_pose(standing))
        moved, _ = wait_for_change(page, with_robot, SCENE_BOX, min_fraction=0.02)
        with open(MOVED_SCREENSHOT, "wb") as f:
            f.write(page.screenshot(type="png"))
        view.update(standing.xpos.copy(), standing.xquat.copy())
        back, _ = wait_for_change(page, moved, SCENE_BOX, min_fraction=0.02)
        assert region_difference(back, with_robot, SCENE_BOX) < 0.01

        view.visible = False
        centre = (0.4, 0.15, 0.62, 0.8)  # where the initial camera puts the robot
        without_robot, changed = wait_for_change(page, back, centre, min_fraction=0.01)
        assert changed > 0.08, f"robot covers only {changed:.1%} of the image centre"
        # Away from the robot (and its shadow) nothing changes.
        assert region_difference(back, without_robot, (0.75, 0.6, 1.0, 1.0)) < 0.01
