"""Both keyframes stand flat on the floor and are held still by a joint PD."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from wbmc.contacts import foot_geom
from wbmc.model import Robot
from wbmc.stepping.support import (
    box_sole_corners,
    convex_hull,
    distance_to_edge_along,
    signed_distance_inside,
)

KEYFRAMES = ("stand", "bent_knees")


def at_keyframe(robot: Robot, key: str) -> mujoco.MjData:
    data = mujoco.MjData(robot.mj)
    mujoco.mj_resetDataKeyframe(robot.mj, data, robot.mj.key(key).id)
    mujoco.mj_forward(robot.mj, data)
    return data


def test_support_polygon_helpers() -> None:
    square = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]))
    assert len(square) == 4
    assert signed_distance_inside([0.5, 0.5], square) == pytest.approx(0.5)
    assert signed_distance_inside([1.5, 0.5], square) == pytest.approx(-0.5)
    assert distance_to_edge_along([0.25, 0.5], square, [1, 0]) == pytest.approx(0.75)
    assert distance_to_edge_along([0.5, 0.5], square, [1, 1]) == pytest.approx(np.sqrt(0.5))


@pytest.mark.parametrize("key", KEYFRAMES)
def test_keyframe_feet_flat_and_com_inside(robot: Robot, key: str) -> None:
    data = at_keyframe(robot, key)
    for site in robot.feet:
        assert abs(data.site(site).xpos[2]) < 2e-3, site
        tilt = np.degrees(np.arccos(np.clip(data.site(site).xmat.reshape(3, 3)[2, 2], -1, 1)))
        assert tilt < 1.0, (site, tilt)
    soles = [foot_geom(robot.mj, s) for s in robot.feet]
    assert soles == ["l_foot", "r_foot"]
    corners = np.vstack([box_sole_corners(robot.mj, data, g) for g in soles])
    assert np.all(np.abs(corners[:, 2]) < 2e-3)
    hull = convex_hull(corners)
    com = data.subtree_com[robot.mj.body("Waist").id]
    assert signed_distance_inside(com, hull) > 0.01  # at least 1 cm inside the polygon


@pytest.mark.parametrize("key", KEYFRAMES)
def test_keyframe_held_by_joint_pd(robot: Robot, key: str) -> None:
    """A stiff joint PD holds the keyframe 2 s: no sole slides 2 mm, no foot lifts."""
    model = robot.mj
    data = at_keyframe(robot, key)
    q_ref = data.qpos[robot.mj_qpos_idx].copy()
    sole_start = {s: data.site(s).xpos.copy() for s in robot.feet}
    floor = model.geom("floor").id
    foot_ids = {model.geom(foot_geom(model, s)).id for s in robot.feet}
    kp, kd = 400.0, 4.0  # [N m/rad], [N m s/rad]
    for _ in range(int(2.0 / model.opt.timestep)):
        tau = kp * (q_ref - data.qpos[robot.mj_qpos_idx]) - kd * data.qvel[robot.mj_dof_idx]
        data.ctrl[:] = robot.ctrl_from_tau(tau)
        mujoco.mj_step(model, data)
        touching = {
            int(c.geom[0] + c.geom[1] - floor)
            for c in data.contact[: data.ncon]
            if floor in (c.geom[0], c.geom[1])
        }
        if data.time > 0.02:  # the feet start exactly on the floor, contact forms in a tick
            assert foot_ids <= touching, f"a foot lifted at t={data.time:.3f}s"
        for s in robot.feet:
            assert data.site(s).xpos[2] < 1e-3, f"{s} rose at t={data.time:.3f}s"
    for s in robot.feet:
        slide = np.linalg.norm(data.site(s).xpos[:2] - sole_start[s][:2])
        assert slide < 2e-3, (s, slide)
        assert abs(data.site(s).xpos[2]) < 2e-3
    assert np.all(np.isfinite(data.qpos))
