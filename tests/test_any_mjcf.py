"""Any MJCF robot as its authors wrote it (gears, visual geoms in a default class,
shuffled actuators, degrees), with MuJoCo's compiled model as the reference for pinocchio's.

The models are the project's own (ARM_TEXT below, and variants made here by editing its
text): a fixed-base 3-link arm whose motors have gear 10 and ctrlrange +-3.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import wbmc.check
from wbmc.check import ModelError, check_model
from wbmc.model import load_robot
from wbmc.sim import Simulation

ARM_TEXT = """<!--
  A fixed-base 3-link arm written for wbmc's tests: motors with gear 10 and a
  ctrlrange of +-3 (joint torque limits 30 N m), no keyframe, no <custom> keys. Geoms carry
  the masses (2.5 kg in all), as published models often do.
-->
<mujoco model="arm_gear">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <joint type="hinge" axis="0 1 0" damping="0.05" armature="0.01" range="-2.5 2.5"/>
    <geom type="capsule" size="0.03"/>
    <motor gear="10" ctrlrange="-3 3"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="base" pos="0 0 0.1">
      <geom name="base" type="box" size="0.05 0.05 0.05" mass="0.5"/>
      <body name="link1" pos="0 0 0.05">
        <joint name="j1" axis="0 1 0"/>
        <geom name="link1" fromto="0 0 0 0 0 0.4" mass="1.0"/>
        <body name="link2" pos="0 0 0.4">
          <joint name="j2"/>
          <geom name="link2" fromto="0 0 0 0.35 0 0" mass="0.6"/>
          <body name="link3" pos="0.35 0 0">
            <joint name="j3" axis="1 0 1"/>
            <geom name="link3" fromto="0 0 0 0.3 0 0" size="0.02" mass="0.4"/>
            <site name="tip" pos="0.3 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="m1" joint="j1"/>
    <motor name="m2" joint="j2"/>
    <motor name="m3" joint="j3"/>
  </actuator>
</mujoco>
"""
ARM_MASS_KG = 2.5  # the geoms' masses, as written in the file (base 0.5 + 1.0 + 0.6 + 0.4)
VISUAL_DEFAULT = '<geom type="capsule" size="0.03" contype="0" conaffinity="0"/>'


def variant(tmp_path: Path, name: str, *edits: tuple[str, str]) -> Path:
    """The arm's text with ``edits`` (old, new) applied, each required to match once."""
    text = ARM_TEXT
    for old, new in edits:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.xml"
    path.write_text(text)
    return path


def visual_arm(tmp_path: Path) -> Path:
    return variant(tmp_path, "visual", ('<geom type="capsule" size="0.03"/>', VISUAL_DEFAULT))


def gc_drift(robot, start_qpos: np.ndarray | None = None, seconds: float = 3.0) -> float:  # noqa: ANN001
    """The largest joint drift [rad] under gravity compensation alone over ``seconds``."""
    sim = Simulation(robot, [], keyframe=None)
    if start_qpos is not None:
        sim.data.qpos[:] = start_qpos
        mujoco.mj_forward(sim.model, sim.data)
        sim.controller.reset(sim.data.qpos[robot.mj_qpos_idx])
    q0 = sim.data.qpos[robot.mj_qpos_idx].copy()
    worst = 0.0
    for _ in range(round(seconds / robot.mj.opt.timestep)):
        assert sim.step() is not None, sim.status
        worst = max(worst, float(np.max(np.abs(sim.data.qpos[robot.mj_qpos_idx] - q0))))
    return worst


@pytest.fixture
def arm(tmp_path: Path) -> Path:
    return variant(tmp_path, "arm_gear")


def test_gear_sets_the_torque_limits_and_ctrl(arm: Path) -> None:
    robot = load_robot(arm)
    np.testing.assert_allclose(robot.torque_per_ctrl, 10.0)
    np.testing.assert_allclose(robot.tau_limit, 30.0)  # ctrlrange 3 * gear 10
    np.testing.assert_allclose(robot.ctrl_from_tau(np.array([20.0, -5.0, 1.0])), [2.0, -0.5, 0.1])
    capped = load_robot(arm, effort_limit=12.0)  # a scene's cap [N m]: the lower one wins
    np.testing.assert_allclose(capped.tau_limit, 12.0)
    np.testing.assert_allclose(capped.mj.actuator_ctrlrange[:, 1], 1.2)  # MuJoCo clamps there
    with pytest.raises(ValueError, match="effort_limit"):
        load_robot(arm, effort_limit=0.0)


def test_gc_alone_holds_a_geared_arm(arm: Path) -> None:
    """The defect: torques reached the joints ten times too large (1.33 rad in 3 s here)."""
    robot = load_robot(arm)
    start = np.array([0.4, -0.9, 0.7])  # every link loaded by gravity
    assert gc_drift(robot, start) < 0.01


def test_visual_geoms_in_a_default_class_keep_their_mass(tmp_path: Path) -> None:
    """pinocchio's own MJCF parser reads these bodies as massless; the model built from
    MuJoCo's compiled model has MuJoCo's masses."""
    path = visual_arm(tmp_path)
    robot = load_robot(path)
    assert float(np.sum(robot.mj.body_mass)) == pytest.approx(ARM_MASS_KG)
    assert robot.total_mass == pytest.approx(ARM_MASS_KG, rel=1e-12)
    assert robot.agreement.max_rel_error_M < 1e-8 and robot.agreement.max_rel_error_g < 1e-8
    assert gc_drift(robot, np.array([0.4, -0.9, 0.7])) < 0.01


def test_the_copied_inertias_are_mujocos_mass_matrix(tmp_path: Path) -> None:
    """Independently of the load-time check: pinocchio's M equals MuJoCo's at other states."""
    robot = load_robot(visual_arm(tmp_path))
    rng = np.random.default_rng(21)
    data, pdata = mujoco.MjData(robot.mj), robot.pin.createData()
    for _ in range(5):
        data.qpos[:] = rng.uniform(robot.q_lower, robot.q_upper)
        mujoco.mj_forward(robot.mj, data)
        m_mj = np.zeros((robot.mj.nv, robot.mj.nv))
        mujoco.mj_fullM(robot.mj, data, m_mj)
        q = robot.q_from_mj(data.qpos)
        m_pin = pin.crba(robot.pin, pdata, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        np.testing.assert_allclose(m_pin[6:, 6:], m_mj, rtol=1e-9, atol=1e-12)
        g = pin.computeGeneralizedGravity(robot.pin, pdata, q)
        np.testing.assert_allclose(g[6:], data.qfrc_bias, rtol=1e-9, atol=1e-12)


def test_shuffled_actuator_order(tmp_path: Path) -> None:
    motors = (
        '    <motor name="m1" joint="j1"/>\n    <motor name="m2" joint="j2"/>\n'
        '    <motor name="m3" joint="j3"/>\n'
    )
    shuffled = (
        '    <motor name="m3" joint="j3" gear="5"/>\n    <motor name="m1" joint="j1"/>\n'
        '    <motor name="m2" joint="j2" gear="20" ctrlrange="-1 1"/>\n'
    )
    robot = load_robot(variant(tmp_path, "shuffled", (motors, shuffled)))
    assert robot.joint_names == ("j1", "j2", "j3")
    assert [robot.mj.actuator(int(a)).name for a in robot.mj_act_idx] == ["m1", "m2", "m3"]
    np.testing.assert_allclose(robot.torque_per_ctrl, [10.0, 20.0, 5.0])
    np.testing.assert_allclose(robot.tau_limit, [30.0, 20.0, 15.0])
    ctrl = robot.ctrl_from_tau(np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(ctrl, [3.0 / 5.0, 1.0 / 10.0, 2.0 / 20.0])  # file order m3 m1 m2
    assert gc_drift(robot, np.array([0.4, -0.9, 0.7])) < 0.01


def test_degrees(tmp_path: Path) -> None:
    path = variant(
        tmp_path,
        "degrees",
        ('angle="radian"', 'angle="degree"'),
        ('range="-2.5 2.5"', 'range="-143.24 143.24"'),
        ('<body name="link3" pos="0.35 0 0">', '<body name="link3" pos="0.35 0 0" euler="0 30 0">'),
    )
    robot = load_robot(path)
    np.testing.assert_allclose(robot.q_upper, np.deg2rad(143.24))
    assert robot.agreement.max_rel_error_frames < 1e-8
    assert gc_drift(robot, np.array([0.4, -0.9, 0.7])) < 0.01


def test_a_position_actuator_is_named(tmp_path: Path) -> None:
    path = variant(
        tmp_path,
        "servo",
        ('<motor name="m2" joint="j2"/>', '<position name="m2" joint="j2" kp="50"/>'),
    )
    with pytest.raises(ModelError, match=r"joint 'j2'.*'m2'.*position actuator"):
        load_robot(path)


def test_two_motors_on_a_joint_are_named(tmp_path: Path) -> None:
    path = variant(
        tmp_path,
        "two",
        (
            '<motor name="m3" joint="j3"/>',
            '<motor name="m3" joint="j3"/><motor name="m4" joint="j3"/>',
        ),
    )
    with pytest.raises(ModelError, match=r"joint 'j3'.*2 actuator\(s\) \['m3', 'm4'\]"):
        load_robot(path)


def test_refuses_when_the_engines_disagree(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A pinocchio model whose bodies lost their mass is refused, naming body and quantity."""
    monkeypatch.setattr("wbmc.pin_from_mujoco._body_inertia", lambda mj, b: pin.Inertia.Zero())
    with pytest.raises(ModelError, match=r"mass matrix at body 'link\d'.*relative error"):
        load_robot(visual_arm(tmp_path))
    assert issubclass(ModelError, ValueError) and wbmc.check.MAX_REL_ERROR == 1e-8


def test_check_model_fields(tmp_path: Path) -> None:
    report = check_model(visual_arm(tmp_path))
    assert report["ok"] and report["joints"] == ["j1", "j2", "j3"]
    assert report["total_mass_kg"] == pytest.approx(ARM_MASS_KG)
    assert [(m["joint"], m["gear"], m["torque_limit_nm"]) for m in report["motors"]] == [
        ("j1", 10.0, 30.0),
        ("j2", 10.0, 30.0),
        ("j3", 10.0, 30.0),
    ]
    for key in ("max_rel_error_M", "max_rel_error_g", "max_rel_error_frames"):
        assert 0.0 <= report[key] < 1e-8, key
    bad = check_model(variant(tmp_path, "bad", ('<motor name="m1" joint="j1"/>', "")))
    assert not bad["ok"] and "joint 'j1'" in bad["error"]
