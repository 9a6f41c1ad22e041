"""Robots as their publishers ship them load as MuJoCo loads them: the controller's pinocchio
model is built from MuJoCo's compiled model (wbmc/pin_from_mujoco.py), so a ``scene.xml`` with
``<include>``, default classes, several hinges on one body, bodies welded to the world beside
the robot and any angle unit give the same robot in both engines. Checked against MuJoCo
itself (the other engine): every body's placement, the mass matrix and the gravity torque at
random states; the load-time check refuses a model that disagrees.

Also: servos (position and velocity actuators) refused in one line with the way out, or
driven as torque motors within their force range when the scene or the CLI opts in."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from tests.robots import ROBOT_FILES, gymnasium_humanoid, publisher_scene, shared_robot
from wbmc.check import ModelError, check_model
from wbmc.model import load_robot
from wbmc.pin_from_mujoco import UnsupportedModel, build

REPO = Path(__file__).resolve().parent.parent


def wbmc_cli(*args: str) -> subprocess.CompletedProcess:
    """``wbmc ARGS`` in this process (exit code and what it printed, as a subprocess gives
    them; no interpreter started per command)."""
    import contextlib
    import io

    from wbmc.app.cli import main as wbmc_main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = wbmc_main(list(args))
    return subprocess.CompletedProcess(["wbmc", *args], code, out.getvalue(), err.getvalue())


def random_qpos(mj: mujoco.MjModel, built, rng: np.random.Generator) -> np.ndarray:  # noqa: ANN001
    qpos = mj.qpos0.copy()
    if built.floating:
        qpos[0:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
    for j in built.joints:
        lo, hi = mj.jnt_range[j] if mj.jnt_limited[j] else (-np.pi, np.pi)
        qpos[mj.jnt_qposadr[j]] = rng.uniform(lo, hi)
    return qpos


def pin_q(mj: mujoco.MjModel, built, qpos: np.ndarray) -> np.ndarray:  # noqa: ANN001
    pm = built.model
    q = np.zeros(pm.nq)
    if built.floating:
        q[0:3], q[3:6], q[6] = qpos[0:3], qpos[4:7], qpos[3]
    else:
        q[0:7] = built.base_q
    for k, j in enumerate(built.joints):
        q[pm.joints[k + 2].idx_q] = qpos[mj.jnt_qposadr[j]]
    return q


def engines_agree(path: Path, n_states: int = 5) -> float:
    """The largest difference between MuJoCo and the built pinocchio model over random
    states: every body's world position [m] and rotation, the joints' mass matrix and gravity
    torque (relative). The base rows are compared by :func:`wbmc.check.verify`."""
    mj = mujoco.MjModel.from_xml_path(str(path))
    built = build(mj, str(path))
    pm, pdata, data = built.model, built.model.createData(), mujoco.MjData(mj)
    rng = np.random.default_rng(7)
    worst = 0.0
    dofs = [int(mj.jnt_dofadr[j]) for j in built.joints]
    for _ in range(n_states):
        data.qpos[:] = random_qpos(mj, built, rng)
        mujoco.mj_forward(mj, data)
        q = pin_q(mj, built, data.qpos)
        pin.framesForwardKinematics(pm, pdata, q)
        for b in range(1, mj.nbody):
            fid = pm.getFrameId(mj.body(b).name or f"body{b}", pin.FrameType.BODY)
            placement = pdata.oMf[fid]
            worst = max(worst, float(np.max(np.abs(placement.translation - data.xpos[b]))))
            rot = data.xmat[b].reshape(3, 3)
            worst = max(worst, float(np.max(np.abs(placement.rotation - rot))))
        m_mj = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, data, m_mj)
        m_pin = pin.crba(pm, pdata, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        joints_pin = [pm.joints[k + 2].idx_v for k in range(len(dofs))]
        m_a, m_b = m_pin[np.ix_(joints_pin, joints_pin)], m_mj[np.ix_(dofs, dofs)]
        worst = max(worst, float(np.max(np.abs(m_a - m_b)) / np.max(np.abs(m_b))))
        data.qvel[:] = 0.0
        mujoco.mj_forward(mj, data)
        g_pin = pin.computeGeneralizedGravity(pm, pdata, q)[joints_pin]
        g_mj = data.qfrc_bias[dofs]
        worst = max(worst, float(np.max(np.abs(g_pin - g_mj)) / max(np.max(np.abs(g_mj)), 1e-9)))
    return worst


# --- the publishers' robots ------------------------------------------------------------------
@pytest.mark.parametrize(("robot", "n_joints"), [("h1", 19), ("g1", 37), ("go2", 12)])
def test_publisher_scene_checks_out(robot: str, n_joints: int) -> None:
    path = publisher_scene(robot)
    report = check_model(path)
    assert report["ok"], report.get("error")
    assert report["floating_base"] and len(report["joints"]) == n_joints
    for key in ("max_rel_error_M", "max_rel_error_g", "max_rel_error_frames"):
        assert report[key] <= 1e-8, (key, report[key])
    mj = mujoco.MjModel.from_xml_path(str(path))
    hinges = [mj.joint(j).name for j in range(mj.njnt) if mj.jnt_type[j] == 3]
    assert report["joints"] == hinges  # MuJoCo's joints, by MuJoCo's names, in its order
    # the robot's mass, not the mocap targets' or the terrain's the scene adds beside it
    assert report["total_mass_kg"] == pytest.approx(report["mujoco_total_mass_kg"], rel=1e-12)
    robot_file = mujoco.MjModel.from_xml_path(str(shared_robot(ROBOT_FILES[robot])))
    assert report["total_mass_kg"] == pytest.approx(float(robot_file.body_mass.sum()), rel=1e-12)
    assert engines_agree(path) < 1e-9


def test_publisher_scene_cli(tmp_path: Path) -> None:
    done = wbmc_cli("check-model", str(publisher_scene("h1")), "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["ok"] and "Traceback" not in done.stderr


def test_a_scene_naming_the_publisher_scene_runs(tmp_path: Path) -> None:
    scene = tmp_path / "g1.toml"
    scene.write_text(
        f'name = "g1"\nmodel = "{publisher_scene("g1").as_posix()}"\n'
        'contacts = ["left_foot", "right_foot"]\nkeyframe = "stand"\nduration = 0.5\n'
        "[attractors.min_eff]\nweight = 1.0\ngain = 0.1\n"
    )
    done = wbmc_cli("run", str(scene), "--out", str(tmp_path / "out"), "--quiet")
    assert done.returncode == 0, done.stdout + done.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert not metrics["fell"] and metrics["sim_time_s"] == pytest.approx(0.5, abs=0.01)


def test_gymnasium_humanoid_several_hinges_on_one_body() -> None:
    path = gymnasium_humanoid()
    report = check_model(path)
    assert report["ok"], report.get("error")
    assert {"abdomen_z", "abdomen_y", "abdomen_x", "right_hip_x"} <= set(report["joints"])
    assert not any("Composite" in j for j in report["joints"])
    assert engines_agree(path) < 1e-9


# --- what MuJoCo's compiler does that the builder must mirror ---------------------------------
ROBOT_PART = """<mujoco>
  <default>
    <default class="leg">
      <joint axis="0 1 0" range="-60 60" armature="0.02" damping="0.1"/>
      <geom type="capsule" size="0.03" density="800"/>
    </default>
  </default>
  <worldbody>
    <body name="trunk" pos="0 0 1">
      <freejoint name="float"/>
      <geom type="box" size="0.1 0.08 0.05" mass="4"/>
      <site name="imu" pos="0.02 0 0.03" euler="0 0 30"/>
      <body name="hip" pos="0 0.1 -0.05" euler="10 0 5" childclass="leg">
        <joint name="hip_z" axis="0 0 1" pos="0 0 0.02" ref="15"/>
        <joint name="hip_x" axis="1 0 0" pos="0.01 0 0"/>
        <joint name="hip_y" axis="0.3 0.9 0.1" ref="-20"/>
        <geom fromto="0 0 0 0 0 -0.4"/>
        <body name="shin" pos="0 0 -0.4" quat="0.9 0.1 0 0">
          <joint name="knee" pos="0 0 0.01"/>
          <joint name="shin_slide" type="slide" axis="0 0 1" range="-0.02 0.02" ref="0.01"/>
          <geom fromto="0 0 0 0 0 -0.35" size="0.025"/>
          <site name="foot" pos="0 0 -0.38"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
SCENE = """<mujoco model="composite">
  <compiler angle="degree"/>
  <include file="robot_part.xml"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="table" pos="1 0 0.4" euler="0 0 45">
      <geom type="box" size="0.3 0.3 0.02" mass="20"/>
      <site name="table_top" pos="0 0 0.02"/>
      <body name="cup" pos="0.1 0 0.05"><geom type="cylinder" size="0.03 0.05"/></body>
    </body>
    <body name="target" mocap="true" pos="0.5 0 1"><geom type="sphere" size="0.05"/></body>
  </worldbody>
  <actuator>
    <motor joint="hip_z"/><motor joint="hip_x"/><motor joint="hip_y"/><motor joint="knee"/>
    <motor joint="shin_slide"/>
  </actuator>
</mujoco>
"""


def composite(tmp_path: Path, scene: str = SCENE, part: str = ROBOT_PART) -> Path:
    (tmp_path / "robot_part.xml").write_text(part)
    path = tmp_path / "scene.xml"
    path.write_text(scene)
    return path


def test_include_classes_hinges_on_one_body_refs_slides_and_welded_bodies(tmp_path: Path) -> None:
    path = composite(tmp_path)
    mj = mujoco.MjModel.from_xml_path(str(path))
    assert mj.qpos0[mj.joint("hip_z").qposadr[0]] == pytest.approx(np.deg2rad(15))  # degrees
    built = build(mj, str(path))
    assert [built.model.names[k] for k in range(2, built.model.njoints)] == [
        "hip_z", "hip_x", "hip_y", "knee", "shin_slide",
    ]  # fmt: skip
    assert engines_agree(path) < 1e-12
    robot = load_robot(path, contact_sites=("foot",))
    assert robot.agreement.max_rel_error_M < 1e-12 and robot.agreement.max_rel_error_g < 1e-12
    # the robot's mass is the trunk's subtree; the table and the cup ride the world
    assert robot.total_mass == pytest.approx(float(mj.body_subtreemass[mj.body("trunk").id]))
    np.testing.assert_allclose(robot.pin.armature[6:], 0.02)


def test_a_builder_without_the_reference_angle_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The load-time check catches a builder that misreads the file (here: ``ref`` ignored):
    the hinge would sit 15 degrees off."""
    path = composite(tmp_path)
    real = np.asarray(mujoco.MjModel.from_xml_path(str(path)).qpos0)
    monkeypatch.setattr(
        "wbmc.pin_from_mujoco._reference", lambda mj: np.zeros_like(real), raising=True
    )
    with pytest.raises(ModelError, match=r"(mass matrix|gravity torque|frame).*relative error"):
        load_robot(path, contact_sites=("foot",))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('<joint name="knee" pos="0 0 0.01"/>', '<joint name="knee" type="ball" range="0 60"/>'),
         r"joint 'knee' \(body 'shin'\) is a ball joint"),
        (('<joint name="hip_x" axis="1 0 0" pos="0.01 0 0"/>', '<joint axis="1 0 0"/>'),
         r"joint #\d+ of body 'hip' has no name"),
    ],
)  # fmt: skip
def test_joints_it_cannot_drive_are_named(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    part = ROBOT_PART.replace(*edit)
    scene = SCENE.replace('<motor joint="knee"/>', "").replace('<motor joint="hip_x"/>', "")
    path = composite(tmp_path, scene, part)
    with pytest.raises(UnsupportedModel, match=message):
        load_robot(path)
    done = wbmc_cli("check-model", str(path))
    assert done.returncode == 2 and "Traceback" not in done.stdout + done.stderr
    assert len(done.stdout.strip().splitlines()) == 1, done.stdout


def test_a_second_robot_or_a_loose_joint_is_refused(tmp_path: Path) -> None:
    box = '<body name="box" pos="2 0 0.1"><freejoint/><geom type="box" size=".1 .1 .1"/></body>'
    path = composite(tmp_path, SCENE.replace("</worldbody>", box + "</worldbody>"))
    with pytest.raises(UnsupportedModel, match=r"2 free bodies \['trunk', 'box'\]"):
        build(mujoco.MjModel.from_xml_path(str(path)), "scene")
    door = '<joint name="lid" axis="0 0 1"/>'
    cup = '<body name="cup" pos="0.1 0 0.05">'
    path = composite(tmp_path, SCENE.replace(cup, cup + door))
    with pytest.raises(UnsupportedModel, match=r"joint 'lid' \(body 'cup'\) is outside the robot"):
        build(mujoco.MjModel.from_xml_path(str(path)), "scene")


# --- servos ------------------------------------------------------------------------------------
def servo_scene(tmp_path: Path, actuator: str) -> Path:
    return composite(tmp_path, SCENE.replace('<motor joint="knee"/>', actuator))


def test_a_servo_is_refused_with_the_way_out(tmp_path: Path) -> None:
    path = servo_scene(tmp_path, '<position name="knee_servo" joint="knee" kp="80"/>')
    way_out = r"servos_as_motors = true.*--servos-as-motors"
    with pytest.raises(
        ModelError, match=r"joint 'knee'.*'knee_servo'.*position actuator.*" + way_out
    ):
        load_robot(path)
    path = servo_scene(tmp_path, '<velocity name="knee_servo" joint="knee" kv="3"/>')
    with pytest.raises(ModelError, match=r"joint 'knee'.*velocity actuator"):
        load_robot(path)


def test_a_servo_driven_as_a_torque_motor_within_its_forcerange(tmp_path: Path) -> None:
    path = servo_scene(
        tmp_path,
        '<position name="knee_servo" joint="knee" kp="80" gear="2" forcerange="-15 15" '
        'ctrlrange="-1 1"/>',
    )
    robot = load_robot(path, servos_as_motors=True)
    k = robot.joint_names.index("knee")
    assert robot.tau_limit[k] == pytest.approx(30.0)  # forcerange 15 x gear 2 [N m]
    assert any("driven as torque motors" in n and "knee" in n for n in robot.load_notes)
    data = mujoco.MjData(robot.mj)
    data.qpos[:] = robot.mj.qpos0
    data.qpos[robot.mj.joint("knee").qposadr[0]] = 0.4  # a servo would pull back to ctrl
    tau = np.zeros(robot.n)
    tau[k] = 12.0
    data.ctrl[:] = robot.ctrl_from_tau(tau)
    mujoco.mj_forward(robot.mj, data)
    dof = robot.mj.joint("knee").dofadr[0]
    assert data.qfrc_actuator[dof] == pytest.approx(12.0)  # the torque asked, no servo term
    tau[k] = 100.0  # beyond the limit: MuJoCo clamps at 30 N m
    data.ctrl[:] = robot.ctrl_from_tau(tau)
    mujoco.mj_forward(robot.mj, data)
    assert data.qfrc_actuator[dof] == pytest.approx(30.0)


def test_a_servo_without_forcerange_takes_the_joints_actuatorfrcrange(tmp_path: Path) -> None:
    part = ROBOT_PART.replace(
        '<joint name="knee" pos="0 0 0.01"/>',
        '<joint name="knee" pos="0 0 0.01" actuatorfrcrange="-7 7"/>',
    )
    scene = SCENE.replace('<motor joint="knee"/>', '<position joint="knee" kp="80"/>')
    robot = load_robot(composite(tmp_path, scene, part), servos_as_motors=True)
    assert robot.tau_limit[robot.joint_names.index("knee")] == pytest.approx(7.0)


def test_servos_opt_in_from_the_cli_and_the_scene(tmp_path: Path) -> None:
    path = servo_scene(tmp_path, '<position joint="knee" kp="80" forcerange="-9 9"/>')
    refused = wbmc_cli("check-model", str(path))
    assert refused.returncode == 2 and "--servos-as-motors" in refused.stdout
    done = wbmc_cli("check-model", str(path), "--servos-as-motors", "--json")
    assert done.returncode == 0, done.stdout + done.stderr
    knee = next(m for m in json.loads(done.stdout)["motors"] if m["joint"] == "knee")
    assert knee["servo_as_motor"] and knee["torque_limit_nm"] == pytest.approx(9.0)
    text = wbmc_cli("check-model", str(path), "--servos-as-motors").stdout
    assert "knee: " in text and "driven as a torque motor" in text
    scene = tmp_path / "servo.toml"
    body = (
        f'name = "servo"\nmodel = "{path.as_posix()}"\ncontacts = ["foot"]\nduration = 0.05\n'
        "{key}[attractors.min_eff]\nweight = 1.0\n"
    )
    scene.write_text(body.format(key=""))
    assert wbmc_cli("run", str(scene), "--out", str(tmp_path / "a"), "--quiet").returncode == 2
    flag = wbmc_cli("run", str(scene), "--out", str(tmp_path / "b"), "--quiet",
                    "--servos-as-motors")  # fmt: skip
    assert flag.returncode in (0, 1), flag.stdout + flag.stderr  # ran (this toy robot may fall)
    scene.write_text(body.format(key="servos_as_motors = true\n"))
    keyed = wbmc_cli("run", str(scene), "--out", str(tmp_path / "c"), "--quiet")
    assert keyed.returncode in (0, 1), keyed.stdout + keyed.stderr
    scene.write_text(body.format(key="servos_as_motors = 1\n"))
    bad = wbmc_cli("run", str(scene), "--out", str(tmp_path / "d"), "--quiet")
    assert bad.returncode == 2 and "servos_as_motors" in bad.stdout + bad.stderr


# --- the load-time cross-check refuses small disagreements, quantity by quantity ---------------
def perturbed_builder(monkeypatch: pytest.MonkeyPatch, change) -> None:  # noqa: ANN001
    """load_robot's pinocchio model, changed by ``change(model)`` after it is built."""
    import wbmc.model

    real = wbmc.model.build_pinocchio

    def build_then_change(mj, where):  # noqa: ANN001, ANN202
        built = real(mj, where)
        change(built.model)
        return built

    monkeypatch.setattr(wbmc.model, "build_pinocchio", build_then_change)


def _scale_mass(model: pin.Model, factor: float) -> None:
    trunk = model.inertias[1]  # the free body's (the hinges before a body's last carry none)
    model.inertias[1] = pin.Inertia(trunk.mass * factor, trunk.lever, trunk.inertia)


def _scale_gravity(model: pin.Model, factor: float) -> None:
    model.gravity = pin.Motion(model.gravity.linear * factor, np.zeros(3))


def _turn_frame(model: pin.Model, name: str, angle: float) -> None:
    """A frame turned about its own origin: its position unchanged."""
    k = model.getFrameId(name)
    frame = model.frames[k]
    turn = pin.AngleAxis(angle, np.array([0.0, 0.0, 1.0])).toRotationMatrix()
    frame.placement = pin.SE3(frame.placement.rotation @ turn, frame.placement.translation)
    model.frames[k] = frame


@pytest.mark.parametrize(
    ("change", "quantity"),
    [
        (lambda m: _scale_mass(m, 1 + 1e-6), "mass matrix"),
        (lambda m: _scale_gravity(m, 1 + 1e-6), "gravity torque"),
        (lambda m: _turn_frame(m, "foot", 1e-6), "contact frame placement"),
    ],
)
def test_a_small_disagreement_is_refused_naming_the_quantity(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    change,
    quantity: str,  # noqa: ANN001
) -> None:
    path = composite(tmp_path)
    load_robot(path, contact_sites=("foot",))  # unchanged: accepted
    perturbed_builder(monkeypatch, change)
    with pytest.raises(ModelError, match=rf"{quantity} at .*relative error \d"):
        load_robot(path, contact_sites=("foot",))


def test_a_disagreement_below_the_tolerance_is_accepted(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    perturbed_builder(monkeypatch, lambda m: _scale_mass(m, 1 + 1e-10))
    robot = load_robot(composite(tmp_path), contact_sites=("foot",))
    assert 1e-12 < robot.agreement.max_rel_error_M <= 1e-8


def test_a_motor_forcerange_counts_with_its_gear(tmp_path: Path) -> None:
    scene = SCENE.replace(
        '<motor joint="knee"/>', '<motor joint="knee" gear="10" forcerange="-2 2"/>'
    )
    robot = load_robot(composite(tmp_path, scene), contact_sites=("foot",))
    assert robot.tau_limit[robot.joint_names.index("knee")] == pytest.approx(20.0)  # 2 x gear 10


def test_a_model_too_large_is_refused_before_it_is_built(tmp_path: Path) -> None:
    n = 120
    bodies = "".join(
        f'<body name="b{i}" pos="{i * 0.1} 0 1"><joint name="j{i}" axis="0 1 0"/>'
        '<geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.2"/></body>'
        for i in range(n)
    )
    motors = "".join(f'<motor joint="j{i}"/>' for i in range(n))
    path = tmp_path / "wide.xml"
    path.write_text(
        f"<mujoco><worldbody>{bodies}</worldbody><actuator>{motors}</actuator></mujoco>"
    )
    with pytest.raises(
        UnsupportedModel, match=r"120 degrees of freedom; wbmc runs models of at most 100"
    ):
        build(mujoco.MjModel.from_xml_path(str(path)), "wide")
    done = wbmc_cli("check-model", str(path))
    assert done.returncode == 2 and "at most 100" in done.stdout
    assert "Traceback" not in done.stdout + done.stderr
    path.write_text(path.read_text().replace(f'<motor joint="j{n - 1}"/>', ""))
    fits = tmp_path / "fits.xml"  # 100 dofs: built
    keep = "".join(
        f'<body name="b{i}" pos="{i * 0.1} 0 1"><joint name="j{i}" axis="0 1 0"/>'
        '<geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.2"/></body>'
        for i in range(100)
    )
    fits.write_text(
        f"<mujoco><worldbody>{keep}</worldbody><actuator>"
        + "".join(f'<motor joint="j{i}"/>' for i in range(100))
        + "</actuator></mujoco>"
    )
    assert build(mujoco.MjModel.from_xml_path(str(fits)), "fits").model.nv == 106


def test_a_frame_element_and_a_fixed_root_with_its_own_hinge(tmp_path: Path) -> None:
    """MuJoCo's ``<frame>`` (pinocchio's parser: "No such node (body)"), and a fixed-base robot
    whose root body turns on its own hinge (its base contact is the frame before the hinge)."""
    path = tmp_path / "framed.xml"
    path.write_text(
        """<mujoco model="framed"><worldbody>
        <frame pos="0.2 0 0.5" euler="0 0 0.4">
          <body name="arm"><joint name="shoulder" axis="0 1 0" pos="0 0 0.05"/>
            <geom type="capsule" size="0.03" fromto="0 0 0 0.3 0 0" mass="1"/>
            <frame pos="0.3 0 0"><body name="fore"><joint name="elbow" axis="0 1 0"/>
              <geom type="capsule" size="0.02" fromto="0 0 0 0.25 0 0" mass="0.5"/>
              <site name="tip" pos="0.25 0 0"/></body></frame>
          </body>
        </frame></worldbody>
        <actuator><motor joint="shoulder"/><motor joint="elbow"/></actuator></mujoco>"""
    )
    robot = load_robot(path)
    assert robot.joint_names == ("shoulder", "elbow") and not robot.floating
    assert engines_agree(path) < 1e-12
    done = wbmc_cli("check-model", str(path), "--json")
    assert done.returncode == 0 and json.loads(done.stdout)["max_rel_error_frames"] < 1e-12


def test_check_model_a_bug_is_one_line_and_exit_3(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    import wbmc.app.cli

    import wbmc.check

    def broken(path, servos_as_motors=False):  # noqa: ANN001, ANN202
        raise RuntimeError("No such node (body)")

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(wbmc.check, "check_model", broken)
    assert wbmc.app.cli.main(["check-model", str(composite(tmp_path))]) == 3
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "No such node" in (tmp_path / "wbmc-error.log").read_text()

    def no_memory(path, servos_as_motors=False):  # noqa: ANN001, ANN202
        raise MemoryError

    monkeypatch.setattr(wbmc.check, "check_model", no_memory)
    assert wbmc.app.cli.main(["check-model", "big.xml"]) == 2
    assert "more memory than this machine has" in capsys.readouterr().err


SERVO_ROBOT = """<mujoco><worldbody><geom name="floor" type="plane" size="5 5 0.1"/>
<body name="base" pos="0 0 0.5"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="1"/>
<body name="b"><joint name="j" type="hinge"/><geom type="sphere" size="0.1" mass="1"/></body>
</body></worldbody>
<actuator><position name="servo" joint="j" kp="10" forcerange="-5 5"/></actuator></mujoco>"""


def test_init_and_the_playground_take_the_servo_opt_in(tmp_path: Path) -> None:
    from wbmc.bringup import init_scene
    from wbmc.scene import parse_scene_text, simulation_from_scene

    path = tmp_path / "servo.xml"
    path.write_text(SERVO_ROBOT)
    with pytest.raises(ValueError, match=r"joint 'j'.*position actuator.*--servos-as-motors"):
        init_scene(path)
    found = init_scene(path, servos_as_motors=True)
    assert "\nservos_as_motors = true" in found.text
    sim = simulation_from_scene(parse_scene_text(found.text, "servo.toml"))
    assert sim.robot.motors[0].servo and sim.robot.tau_limit[0] == pytest.approx(5.0)
    refused = wbmc_cli("init", str(path), "--out", str(tmp_path / "s.toml"))
    assert refused.returncode == 2 and "--servos-as-motors" in refused.stderr
    from wbmc.app.playground.robot_scene import write_model_scene

    written = write_model_scene(path, tmp_path, servos_as_motors=True)
    assert "servos_as_motors = true" in written.read_text()
    with pytest.raises(ValueError, match="position actuator"):
        write_model_scene(path, tmp_path)
