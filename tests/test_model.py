"""The COMAN model, and MuJoCo vs pinocchio agreement after state conversion."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbmc.model import Robot, load_robot

# The reference COMAN description's figures (public URDF, BSD-3-Clause), re-typed here so the
# test checks the MJCF against them independently of how the MJCF was written.
REFERENCE_MASS_KG = 28.883
REFERENCE_LIMITS = {
    "WaistLat": (-0.5236, 0.5235), "WaistSag": (-0.3491, 0.8727), "WaistYaw": (-1.3963, 1.3962),
    "RHipSag": (-1.9199, 0.7854), "RHipLat": (-1.0472, 0.4363), "RHipYaw": (-0.8727, 0.8727),
    "RKneeSag": (-0.1745, 1.9199), "RAnkLat": (-0.6109, 0.6109), "RAnkSag": (-1.2217, 1.2217),
    "LHipSag": (-1.9199, 0.7854), "LHipLat": (-0.4363, 1.0472), "LHipYaw": (-0.8727, 0.8727),
    "LKneeSag": (-0.1745, 1.9199), "LAnkLat": (-0.6109, 0.6109), "LAnkSag": (-1.2217, 1.2217),
    "RShSag": (-3.4034, 1.6581), "RShLat": (-2.094, 0.31415), "RShYaw": (-1.5708, 1.5708),
    "RElbj": (-2.3562, 0.0), "LShSag": (-3.4034, 1.6581), "LShLat": (-0.31415, 2.094),
    "LShYaw": (-1.5708, 1.5708), "LElbj": (-2.3562, 0.0),
}  # fmt: skip


def random_state(robot: Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random pinocchio (q, v): tilted base anywhere in a 1 m box, joints within limits."""
    q = np.empty(robot.pin.nq)
    q[0:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(robot.q_lower, robot.q_upper)
    v = rng.normal(scale=1.5, size=robot.nv)
    return q, v


def mj_data_at(robot: Robot, q: np.ndarray, v: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(robot.mj)
    data.qpos[:] = robot.qpos_from_pin(q)
    data.qvel[:] = robot.qvel_from_pin(q, v)
    mujoco.mj_forward(robot.mj, data)
    mujoco.mj_subtreeVel(robot.mj, data)
    return data


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-12))


def test_joint_names_limits_and_order(robot: Robot) -> None:
    assert robot.n == 23 and robot.nv == 29 and robot.pin.nq == 30
    assert set(robot.joint_names) == set(REFERENCE_LIMITS)
    hinges = [  # pinocchio's joint order is MuJoCo's (the MJCF's tree order)
        robot.mj.joint(i).name
        for i in range(robot.mj.njnt)
        if robot.mj.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    assert list(robot.joint_names) == hinges
    for i, name in enumerate(robot.joint_names):
        jid = robot.mj.joint(name).id
        assert robot.mj.jnt_type[jid] == mujoco.mjtJoint.mjJNT_HINGE
        lo, hi = REFERENCE_LIMITS[name]
        assert robot.q_lower[i] == pytest.approx(lo, abs=1e-6), name
        assert robot.q_upper[i] == pytest.approx(hi, abs=1e-6), name
        # pinocchio reads the same limits
        assert robot.pin.lowerPositionLimit[7 + i] == pytest.approx(lo, abs=1e-6), name
    assert robot.mj.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert robot.mj.body(robot.mj.jnt_bodyid[0]).name == "Waist"


def test_total_mass_matches_reference(robot: Robot) -> None:
    assert robot.total_mass == pytest.approx(REFERENCE_MASS_KG, rel=5e-3)
    assert float(np.sum(robot.mj.body_mass)) == pytest.approx(REFERENCE_MASS_KG, rel=5e-3)


def test_sites_present(robot: Robot) -> None:
    assert robot.feet == ("l_sole", "r_sole") and robot.hands == ("l_wrist", "r_wrist")
    for site in (*robot.feet, *robot.hands, "torso"):
        assert mujoco.mj_name2id(robot.mj, mujoco.mjtObj.mjOBJ_SITE, site) >= 0, site


def test_reference_frames_at_zero_posture(robot: Robot) -> None:
    """Soles at z = -0.5168 m, y = +-0.0726 m below the Waist at q = 0 (reference's figures)."""
    data = mujoco.MjData(robot.mj)
    data.qpos[:] = 0.0
    data.qpos[3] = 1.0
    mujoco.mj_kinematics(robot.mj, data)
    for site, y in (("l_sole", 0.0726), ("r_sole", -0.0726)):
        np.testing.assert_allclose(data.site(site).xpos, [0.0, y, -0.5168], atol=1e-4)


def test_effort_limit_configurable() -> None:
    weak = load_robot(effort_limit=20.0)
    np.testing.assert_allclose(weak.tau_limit, 20.0)
    np.testing.assert_allclose(weak.mj.actuator_ctrlrange[:, 1], 20.0)
    with pytest.raises(ValueError, match="effort_limit"):
        load_robot(effort_limit=-1.0)


def test_mass_matrix_gravity_and_bias_agree(robot: Robot, rng: np.random.Generator) -> None:
    """M, g(q) and h(q, v) of pinocchio equal MuJoCo's at 12 random states (1e-8 relative).

    MuJoCo's base linear velocity is in the world frame: v_mj = T(q) v_pin, T = diag(R, I, I).
    Then M_pin = T^T M_mj T, and h_pin = T^T (h_mj + M_mj Tdot v_pin), Tdot v = [R (w x v); 0].
    """
    pdata = robot.pin.createData()
    worst = {"M": 0.0, "g": 0.0, "h": 0.0}
    for _ in range(12):
        q, v = random_state(robot, rng)
        data = mj_data_at(robot, q, v)
        t_map = robot.velocity_map(data.qpos)
        m_mj = np.zeros((robot.mj.nv, robot.mj.nv))
        mujoco.mj_fullM(robot.mj, data, m_mj)
        m_pin = pin.crba(robot.pin, pdata, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        worst["M"] = max(worst["M"], rel_err(t_map.T @ m_mj @ t_map, m_pin))

        g_pin = pin.computeGeneralizedGravity(robot.pin, pdata, q)
        still = mj_data_at(robot, q, np.zeros(robot.nv))
        worst["g"] = max(worst["g"], rel_err(robot.force_to_pin(data.qpos, still.qfrc_bias), g_pin))

        h_pin = pin.rnea(robot.pin, pdata, q, v, np.zeros(robot.nv))
        tdot_v = np.zeros(robot.mj.nv)
        tdot_v[0:3] = t_map[0:3, 0:3] @ np.cross(v[3:6], v[0:3])
        h_mj = t_map.T @ (data.qfrc_bias + m_mj @ tdot_v)
        worst["h"] = max(worst["h"], rel_err(h_mj, h_pin))
    assert max(worst.values()) < 1e-8, worst


def test_centroidal_momentum_agrees_with_subtree_momentum(
    robot: Robot, rng: np.random.Generator
) -> None:
    pdata = robot.pin.createData()
    waist = robot.mj.body("Waist").id
    for _ in range(10):
        q, v = random_state(robot, rng)
        data = mj_data_at(robot, q, v)
        hg = pin.computeCentroidalMomentum(robot.pin, pdata, q, v)
        lin_mj = robot.total_mass * data.subtree_linvel[waist]
        ang_mj = data.subtree_angmom[waist]
        np.testing.assert_allclose(hg.linear, lin_mj, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(hg.angular, ang_mj, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(pdata.com[0], data.subtree_com[waist], atol=1e-12)


def test_state_conversion_roundtrip(robot: Robot, rng: np.random.Generator) -> None:
    q, v = random_state(robot, rng)
    qpos = robot.qpos_from_pin(q)
    qvel = robot.qvel_from_pin(q, v)
    np.testing.assert_allclose(robot.q_from_mj(qpos), q, atol=1e-15)
    np.testing.assert_allclose(robot.v_from_mj(qpos, qvel), v, atol=1e-12)
    # the same frame seen by both engines: placement of the left sole
    data = mj_data_at(robot, q, v)
    pdata = robot.pin.createData()
    pin.framesForwardKinematics(robot.pin, pdata, q)
    fid = robot.pin.getFrameId("l_sole")
    np.testing.assert_allclose(pdata.oMf[fid].translation, data.site("l_sole").xpos, atol=1e-12)
    np.testing.assert_allclose(
        pdata.oMf[fid].rotation, data.site("l_sole").xmat.reshape(3, 3), atol=1e-12
    )
