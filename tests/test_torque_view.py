"""The torque arcs, dominant groups, sole forces and force arrows of app/playground/torque_view,
each against an independent computation; TorqueView against a real viser server."""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
import viser
from browser import free_port
from wbmc.app.playground.torque_view import (
    HEAD_HALF_ANGLE,
    MAX_ARC_ANGLE,
    TorqueView,
    arrow_segments,
    cross3,
    dominant,
    hex_to_rgb,
    joint_frames,
    sole_forces,
    torque_arcs,
)
from wbmc.app.playground.views.contact_arrows import (
    CONTACT_M_PER_N,
    CONTACT_OFFSET_M,
    contact_segments,
)

from wbmc.model import Robot

RADIUS = 0.07
FULL = 40.0  # [N m] a full turn


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _rotate(vec: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``vec`` rotated by ``angle`` about ``axis`` (right-hand rule), by MuJoCo's quaternions."""
    quat, out = np.zeros(4), np.zeros(3)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, dtype=float), float(angle))
    mujoco.mju_rotVecQuat(out, np.asarray(vec, dtype=float), quat)
    return out


def _reference(axis: np.ndarray) -> np.ndarray:
    """The documented start direction: world z in the joint plane, world x near z."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(axis[2]) > 0.9 else np.array([0.0, 0.0, 1.0])
    return _unit(ref - (ref @ axis) * axis)


def _split(segments: np.ndarray, joint: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Joint index -> (its chords, its two arrowhead wings); checks each joint's rows are one
    contiguous block."""
    out = {}
    for i in np.unique(joint):
        rows = np.flatnonzero(joint == i)
        assert np.array_equal(rows, np.arange(rows[0], rows[-1] + 1))
        out[int(i)] = (segments[rows[:-2]], segments[rows[-2:]])
    return out


@pytest.fixture
def joints(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random anchors and axes (plus exactly x, y, z and a near -z axis), random torques of
    both signs, one beyond the clamp."""
    n = 12
    anchors = rng.uniform(-1.0, 1.0, (n, 3))
    axes = _unit(rng.normal(size=(n, 3)))
    axes[:4] = _unit(np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.1, -0.2, -1.0]]))
    tau = rng.uniform(0.5, 35.0, n) * rng.choice([-1.0, 1.0], n)
    tau[5] = -3.0 * FULL
    return anchors, axes, tau


def test_arcs_lie_on_the_joint_circle(joints: tuple[np.ndarray, ...]) -> None:
    anchors, axes, tau = joints
    segments, joint = torque_arcs(anchors, axes, tau, tau_full_circle=FULL, radius=RADIUS)
    parts = _split(segments, joint)
    assert sorted(parts) == list(range(len(tau)))
    for i, (chords, _) in parts.items():
        rel = chords.reshape(-1, 3) - anchors[i]
        np.testing.assert_allclose(np.linalg.norm(rel, axis=1), RADIUS, atol=1e-12)
        np.testing.assert_allclose(rel @ axes[i], 0.0, atol=1e-12)
        # consecutive chords join up
        np.testing.assert_allclose(chords[1:, 0], chords[:-1, 1], atol=1e-12)


def test_arcs_sweep_their_torque_from_the_reference(joints: tuple[np.ndarray, ...]) -> None:
    anchors, axes, tau = joints
    segments, joint = torque_arcs(anchors, axes, tau, tau_full_circle=FULL, radius=RADIUS)
    for i, (chords, _) in _split(segments, joint).items():
        expected = min(abs(tau[i]) / FULL * 2 * np.pi, np.radians(330.0))
        a = _unit(chords[:, 0] - anchors[i])
        b = _unit(chords[:, 1] - anchors[i])
        swept = np.sum(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0)))
        assert swept == pytest.approx(expected, abs=1e-9)
        start = anchors[i] + RADIUS * _reference(axes[i])
        np.testing.assert_allclose(chords[0, 0], start, atol=1e-12)
        end = anchors[i] + _rotate(
            RADIUS * _reference(axes[i]), axes[i], np.sign(tau[i]) * expected
        )
        np.testing.assert_allclose(chords[-1, 1], end, atol=1e-12)
        assert len(chords) == max(1, int(np.ceil(48 * expected / (2 * np.pi))))
    assert MAX_ARC_ANGLE == pytest.approx(np.radians(330.0))


def test_arcs_turn_in_the_torque_sense(joints: tuple[np.ndarray, ...]) -> None:
    anchors, axes, tau = joints
    segments, joint = torque_arcs(anchors, axes, tau, tau_full_circle=FULL, radius=RADIUS)
    for i, (chords, _) in _split(segments, joint).items():
        d = chords[:, 1] - chords[:, 0]
        if len(d) < 2:
            continue
        turn = np.cross(d[:-1], d[1:]) @ axes[i]
        assert np.all(np.sign(turn) == np.sign(tau[i])), i


def test_rotation_sense_on_a_known_axis() -> None:
    # About +y, a positive torque turns +z toward +x (z x ... : R_y(theta) z = (sin, 0, cos)).
    segments, _ = torque_arcs(
        np.zeros((1, 3)), np.array([[0.0, 1.0, 0.0]]), np.array([FULL / 4]),
        tau_full_circle=FULL, radius=1.0,
    )  # fmt: skip
    chords = segments[:-2]
    np.testing.assert_allclose(chords[0, 0], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(chords[-1, 1], [1.0, 0.0, 0.0], atol=1e-12)


def test_arrowhead_sits_at_the_arc_end(joints: tuple[np.ndarray, ...]) -> None:
    anchors, axes, tau = joints
    segments, joint = torque_arcs(anchors, axes, tau, tau_full_circle=FULL, radius=RADIUS)
    for i, (chords, wings) in _split(segments, joint).items():
        end = chords[-1, 1]
        np.testing.assert_allclose(wings[:, 0], [end, end], atol=1e-12)
        motion = np.sign(tau[i]) * np.cross(axes[i], end - anchors[i])  # tangent, forward
        motion /= np.linalg.norm(motion)
        radial = _unit(end - anchors[i])
        w = wings[:, 1] - end
        lengths = np.linalg.norm(w, axis=1)
        np.testing.assert_allclose(lengths, lengths[0], rtol=1e-12)
        assert 0.0 < lengths[0] < RADIUS
        # both wings point back along the rotation at the half angle, one either side
        np.testing.assert_allclose(w @ motion / lengths, -np.cos(HEAD_HALF_ANGLE), atol=1e-12)
        assert np.sign(w[0] @ radial) == -np.sign(w[1] @ radial) != 0
        np.testing.assert_allclose(w @ axes[i], 0.0, atol=1e-12)


def test_small_torques_draw_nothing() -> None:
    anchors = np.zeros((4, 3))
    axes = np.tile([0.0, 0.0, 1.0], (4, 1))
    segments, joint = torque_arcs(
        anchors, axes, np.array([0.0, 0.05, -0.09, 0.0]), tau_full_circle=FULL, radius=RADIUS,
        min_tau=0.1,
    )  # fmt: skip
    assert segments.shape == (0, 2, 3) and joint.shape == (0,)
    segments, joint = torque_arcs(
        anchors, axes, np.zeros(4), tau_full_circle=FULL, radius=RADIUS, min_tau=0.0
    )
    assert segments.shape == (0, 2, 3) and joint.shape == (0,)


def test_segment_joint_indices() -> None:
    tau = np.array([0.0, 10.0, 0.01, -20.0, 0.0, 2.0])
    n = len(tau)
    segments, joint = torque_arcs(
        np.zeros((n, 3)), np.tile([1.0, 0.0, 0.0], (n, 1)), tau, tau_full_circle=FULL,
        radius=RADIUS, min_tau=0.1, segments_per_turn=48,
    )  # fmt: skip
    expected = []
    for i, t in enumerate(tau):
        if abs(t) >= 0.1:
            chords = max(1, int(np.ceil(48 * abs(t) / FULL)))
            expected += [i] * (chords + 2)
    np.testing.assert_array_equal(joint, expected)
    assert segments.shape == (len(expected), 2, 3)


def test_joint_frames_match_finite_differences(robot: Robot) -> None:
    model = robot.mj
    data = mujoco.MjData(model)
    ids = np.array([model.joint(name).id for name in robot.joint_names])
    assert np.all(model.jnt_type[ids] == mujoco.mjtJoint.mjJNT_HINGE)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    anchors, axes = joint_frames(model, data, ids)
    assert anchors.shape == axes.shape == (len(ids), 3)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12)

    dq = 1e-6
    qpos0 = data.qpos.copy()
    moved = 0.0
    for k, jid in enumerate(ids):
        body = model.jnt_bodyid[jid]
        before = np.stack([data.xpos[body], data.xipos[body]]).copy()
        probe = mujoco.MjData(model)
        probe.qpos[:] = qpos0
        probe.qpos[model.jnt_qposadr[jid]] += dq
        mujoco.mj_forward(model, probe)
        after = np.stack([probe.xpos[body], probe.xipos[body]])
        predicted = np.cross(axes[k], before - anchors[k]) * dq
        np.testing.assert_allclose(
            after - before, predicted, atol=1e-11, err_msg=robot.joint_names[k]
        )
        moved = max(moved, float(np.abs(predicted).max()))
    assert moved > 1e-8  # the check is not trivially zero


def test_dominant_matches_a_loop(rng: np.random.Generator) -> None:
    names = ["gravity", "posture", "balance", "limits", "absent"]
    n = 40
    # small integers: many ties and all-zero joints
    groups = {k: rng.integers(-2, 3, n).astype(float) for k in names[:4]}
    groups["balance"][:5] = 0.0
    for k in names[:4]:
        groups[k][:3] = 0.0  # all zero there
    groups["ignored"] = np.full(n, 100.0)  # not in names
    got = dominant(groups, names)
    for j in range(n):
        best, best_mag = -1, 0.0
        for gi, k in enumerate(names):
            mag = abs(groups[k][j]) if k in groups else 0.0
            if mag > best_mag:
                best, best_mag = gi, mag
        assert got[j] == best, j
    assert np.all(got[:3] == -1)
    assert dominant({}, names).shape == (0,)


def test_sole_forces_by_hand() -> None:
    points = np.array(
        [[0.0, 0.1, 0.0], [0.2, 0.1, 0.0], [1.0, -0.1, 0.0], [1.0, -0.3, 0.0], [5.0, 5.0, 0.0]]
    )
    forces = np.array(
        [[1.0, 0.0, 10.0], [0.0, 2.0, 30.0], [0.0, 0.0, 5.0], [0.0, 0.0, 15.0], [3.0, 0.0, -1.0]]
    )
    feet = np.array([7, 7, 3, 3, 9])
    out = sole_forces(points, forces, feet)
    assert [foot for foot, _, _ in out] == [3, 7, 9]
    by_foot = {foot: (cop, f) for foot, cop, f in out}
    # foot 7: weights 10, 30 -> x = (0 * 10 + 0.2 * 30) / 40 = 0.15
    np.testing.assert_allclose(by_foot[7][0], [0.15, 0.1, 0.0])
    np.testing.assert_allclose(by_foot[7][1], [1.0, 2.0, 40.0])
    # foot 3: weights 5, 15 -> y = (-0.1 * 5 - 0.3 * 15) / 20 = -0.25
    np.testing.assert_allclose(by_foot[3][0], [1.0, -0.25, 0.0])
    np.testing.assert_allclose(by_foot[3][1], [0.0, 0.0, 20.0])
    # foot 9: the normal force sums to <= 0 -> the mean point
    np.testing.assert_allclose(by_foot[9][0], [5.0, 5.0, 0.0])
    np.testing.assert_allclose(by_foot[9][1], [3.0, 0.0, -1.0])
    assert sole_forces(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=int)) == []


def test_arrow_segments() -> None:
    tails = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    vectors = np.array([[0.0, 0.0, 0.5], [0.3, 0.0, 0.1], [0.0, 0.0, 0.0], [0.0, 0.02, 0.0]])
    seg = arrow_segments(tails, vectors, head=0.03)
    assert seg.shape == (9, 2, 3)  # the zero arrow is left out
    for k, i in enumerate([0, 1, 3]):
        shaft, wings = seg[3 * k], seg[3 * k + 1 : 3 * k + 3]
        tip = tails[i] + vectors[i]
        np.testing.assert_allclose(shaft, [tails[i], tip])
        np.testing.assert_allclose(wings[:, 0], [tip, tip])
        w = wings[:, 1] - tip
        d = vectors[i] / np.linalg.norm(vectors[i])
        h = min(0.03, 0.5 * np.linalg.norm(vectors[i]))
        np.testing.assert_allclose(np.linalg.norm(w, axis=1), h)
        np.testing.assert_allclose(w @ d / h, -np.cos(HEAD_HALF_ANGLE))
        np.testing.assert_allclose(w[0] + w[1], -2 * h * np.cos(HEAD_HALF_ANGLE) * d, atol=1e-12)
    assert arrow_segments(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 2, 3)


def test_cross3_is_numpys_cross_bit_for_bit() -> None:
    """Row by row, broadcast against one vector, and on no rows: np.cross's values exactly."""
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    assert np.array_equal(cross3(a, b), np.cross(a, b))
    assert np.array_equal(cross3(a, b[0]), np.cross(a, b[0]))
    assert np.array_equal(cross3(a[0], b[0]), np.cross(a[0], b[0]))
    np.testing.assert_array_equal(cross3([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0])
    assert cross3(np.zeros((0, 3)), [0.0, 0.0, 1.0]).shape == (0, 3)


def test_contact_segments_by_hand() -> None:
    """Two feet: each link goes from its CoP CONTACT_OFFSET_M outward (away from the mean CoP,
    on the floor), the arrow from there along the force at CONTACT_M_PER_N; a lone foot's
    link points +y for foot 0 and -y for another foot."""
    found = [
        (0, np.array([0.0, 0.1, 0.0]), np.array([0.0, 0.0, 200.0])),
        (1, np.array([0.2, -0.1, 0.02]), np.array([10.0, 0.0, 150.0])),
    ]
    seg = contact_segments(found)
    assert seg.shape == (2 + 6, 2, 3)  # two links, then two arrows of three segments
    away = np.array([[-0.1, 0.1, 0.0], [0.1, -0.1, 0.0]]) / np.hypot(0.1, 0.1)
    for k, (_, cop, force) in enumerate(found):
        tail = cop + CONTACT_OFFSET_M * away[k]
        np.testing.assert_allclose(seg[k], [cop, tail], atol=1e-12)
        np.testing.assert_allclose(seg[2 + 3 * k], [tail, tail + CONTACT_M_PER_N * force])
    for foot, side in ((0, 1.0), (3, -1.0)):
        cop = np.array([0.5, 0.5, 0.0])
        lone = contact_segments([(foot, cop, np.array([0.0, 0.0, 100.0]))])
        np.testing.assert_allclose(lone[0, 1], cop + (0.0, side * CONTACT_OFFSET_M, 0.0))


def test_hex_to_rgb() -> None:
    assert hex_to_rgb("#ff8800") == (255, 136, 0)
    assert hex_to_rgb("1F2e3D") == (31, 46, 61)
    assert hex_to_rgb("#f80") == (255, 136, 0)
    for bad in ("#ff88", "#gg0000", ""):
        with pytest.raises(ValueError):
            hex_to_rgb(bad)


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        yield srv
    finally:
        srv.stop()


def test_torque_view_draws_and_hides(
    server: viser.ViserServer, joints: tuple[np.ndarray, ...]
) -> None:
    anchors, axes, tau = joints
    view = TorqueView(server)
    view.hide()  # nothing drawn yet: no error
    segments, joint = torque_arcs(anchors, axes, tau, tau_full_circle=FULL, radius=RADIUS)
    palette = np.array([hex_to_rgb(c) for c in ("#1f77b4", "#ff7f0e", "#2ca02c")], np.uint8)
    view.draw(segments, palette[joint % 3])
    assert view.arcs is not None and view.arcs.visible
    np.testing.assert_allclose(view.arcs.points, segments.astype(np.float32))
    np.testing.assert_array_equal(view.arcs.colors[:, 0], palette[joint % 3])
    first = view.arcs
    view.draw(segments[:5], palette[joint[:5] % 3])  # the same node, updated in place
    assert view.arcs is first and len(view.arcs.points) == 5
    np.testing.assert_allclose(view.arcs.points, segments[:5].astype(np.float32))
    np.testing.assert_array_equal(view.arcs.colors[:, 1], palette[joint[:5] % 3])

    arrows = arrow_segments(np.zeros((2, 3)), np.array([[0.0, 0.0, 0.4], [0.1, 0.0, 0.3]]))
    view.draw_arrows(arrows, (250, 200, 40))
    assert view.arrows is not None and view.arrows.visible
    np.testing.assert_allclose(view.arrows.points, arrows.astype(np.float32))
    assert (view.arrows.colors.reshape(-1, 3) == (250, 200, 40)).all()
    view.draw_arrows(arrows[:2], (10, 20, 30))
    assert (
        len(view.arrows.points) == 2 and (view.arrows.colors.reshape(-1, 3) == (10, 20, 30)).all()
    )
    view.hide()
    assert not view.arcs.visible and not view.arrows.visible
    view.draw(segments, palette[joint % 3])
    assert view.arcs.visible
    view.draw(np.zeros((0, 2, 3)), np.zeros((0, 3), np.uint8))
    view.draw_arrows(np.zeros((0, 2, 3)), (0, 0, 0))
    assert not view.arcs.visible and not view.arrows.visible
    with pytest.raises(ValueError):
        view.draw(segments, palette[:2])
