"""The scene side: a starting posture without a keyframe (``initial_q``,
``base_height``, the model's ``qpos0``), contacts named by site, geom or body, and the
project's third-party-style test models (assets/test_models/arm3_gear.xml,
pointfoot_walker.xml) run under gravity compensation alone and under GC + MinEff + MomJ.

The posture is checked against MuJoCo directly: each joint's ``qpos`` entry read through the
compiled model's ``jnt_qposadr``, ``qpos0`` from the compiled model."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from wbmc.model import REPO_ROOT
from wbmc.scene import SceneError, load_scene, parse_scene_text, simulation_from_scene
from wbmc.sim import Simulation, reset_posture

DATA = Path(__file__).parent / "data" / "scenes"
ARM_XML = REPO_ROOT / "assets" / "test_models" / "arm3_gear.xml"
WALKER_XML = REPO_ROOT / "assets" / "test_models" / "pointfoot_walker.xml"
ARM = 'name = "arm"\nmodel = "assets/test_models/arm3_gear.xml"\nduration = 3.0\n'
WALKER = 'name = "w"\nmodel = "assets/test_models/pointfoot_walker.xml"\nduration = 3.0\n'
COMAN = 'name = "c"\nduration = 3.0\n'
ARM_Q = {"shoulder": 0.8, "elbow": -0.6, "wrist": 0.3}  # arm3_hold.toml's initial_q
FEET = ("fl_foot", "fr_foot", "hl_foot", "hr_foot")


def joint_q(model: mujoco.MjModel, qpos: np.ndarray, joint: str) -> float:
    """The value of one hinge joint in ``qpos`` (by MuJoCo's own address of it)."""
    return float(qpos[model.jnt_qposadr[model.joint(joint).id]])


def run(sim: Simulation, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Step ``seconds`` of sim time; (every qpos, every ctrl) along the way."""
    steps = round(seconds / sim.model.opt.timestep)
    qs, ctrls = [], []
    for _ in range(steps):
        if sim.step() is None:
            break
        qs.append(sim.data.qpos.copy())
        ctrls.append(sim.data.ctrl.copy())
    assert sim.status.ok, sim.status.message
    assert len(qs) == steps
    return np.array(qs), np.array(ctrls)


# ----------------------------------------------------------------------------- the posture
def test_initial_q_is_the_start_and_the_reset_posture() -> None:
    scene = load_scene(DATA / "arm3_hold.toml")
    assert scene.keyframe is None and scene.initial_q == ARM_Q and scene.base_height is None
    sim = simulation_from_scene(scene)
    model = sim.model
    assert model.nkey == 0  # the model has no keyframe at all
    for joint, angle in ARM_Q.items():
        assert joint_q(model, sim.data.qpos, joint) == angle
    for _ in range(200):  # move away from it (the arm is not held, whatever the motors do)
        sim.data.qpos[:] += 0.001
        sim.step()
    assert not np.allclose(sim.data.qpos, list(ARM_Q.values()))
    sim.reset()
    for joint, angle in ARM_Q.items():
        assert joint_q(model, sim.data.qpos, joint) == angle
    assert sim.time == 0.0 and not sim.data.qvel.any()
    # the kinematics are of that posture (mj_forward ran): the tip where MuJoCo puts it
    check = mujoco.MjData(model)
    for joint, angle in ARM_Q.items():
        check.qpos[model.jnt_qposadr[model.joint(joint).id]] = angle
    mujoco.mj_kinematics(model, check)
    np.testing.assert_array_equal(sim.data.site("tip").xpos, check.site("tip").xpos)


def test_neither_keyframe_nor_initial_q_starts_at_qpos0() -> None:
    """COMAN's qpos0 (its free root where the file puts it, every joint 0) is not its stand
    keyframe: the simulation starts, and resets, at qpos0."""
    scene = parse_scene_text(COMAN)
    assert (scene.keyframe, scene.initial_q, scene.base_height) == (None, {}, None)
    sim = simulation_from_scene(scene)
    qpos0 = np.array(sim.model.qpos0)
    assert not np.allclose(qpos0, sim.model.key("stand").qpos)
    np.testing.assert_array_equal(sim.data.qpos, qpos0)
    run(sim, 0.01)
    sim.reset()
    np.testing.assert_array_equal(sim.data.qpos, qpos0)
    direct = Simulation(sim.robot, [], keyframe=None)  # the constructor's own None
    np.testing.assert_array_equal(direct.data.qpos, qpos0)


def test_initial_q_applies_on_top_of_the_keyframe() -> None:
    """keyframe + initial_q: the keyframe, with initial_q's joints replaced."""
    text = COMAN + 'keyframe = "bent_knees"\ninitial_q = { RKneeSag = 0.7, WaistYaw = -0.2 }\n'
    text += "base_height = 0.6\n"
    scene = parse_scene_text(text)
    assert scene.keyframe == "bent_knees" and scene.initial_q == {"RKneeSag": 0.7, "WaistYaw": -0.2}
    sim = simulation_from_scene(scene)
    model = sim.model
    expected = model.key("bent_knees").qpos.copy()
    for joint, angle in scene.initial_q.items():
        expected[model.jnt_qposadr[model.joint(joint).id]] = angle
    expected[2] = 0.6  # the free root's z
    for _ in range(2):
        np.testing.assert_array_equal(sim.data.qpos, expected)
        run(sim, 0.01)
        sim.reset()
    assert sim.data.body(sim.robot.root_body).xpos[2] == pytest.approx(0.6, abs=1e-12)


def test_base_height_sets_the_free_roots_height() -> None:
    model = mujoco.MjModel.from_xml_path(str(WALKER_XML))
    data = mujoco.MjData(model)
    reset_posture(model, data, None, {"fl_knee": -1.0}, 0.25)
    assert data.qpos[2] == 0.25 and data.body("trunk").xpos[2] == pytest.approx(0.25)
    assert joint_q(model, data.qpos, "fl_knee") == -1.0
    np.testing.assert_array_equal(data.qpos[3:7], [1, 0, 0, 0])  # qpos0's orientation
    with pytest.raises(ValueError, match="base_height"):
        reset_posture(
            mujoco.MjModel.from_xml_path(str(ARM_XML)), mujoco.MjData(model), None, {}, 1.0
        )
    with pytest.raises(ValueError, match=r"initial_q\.nope"):
        reset_posture(model, data, None, {"nope": 0.0})


def test_initial_q_is_checked_in_radians_against_the_compiled_range() -> None:
    """arm3_gear.xml writes its ranges in degrees (elbow: +-160 deg); initial_q is radians."""
    ok = parse_scene_text(ARM + "initial_q = { elbow = 2.79 }\n")  # 159.9 deg
    assert ok.initial_q == {"elbow": 2.79}
    with pytest.raises(SceneError) as err:
        parse_scene_text(ARM + "initial_q = { elbow = 2.8 }\n")  # 160.4 deg
    assert err.value.field == "initial_q.elbow"
    lo, hi = -math.radians(160), math.radians(160)
    assert err.value.allowed == f"[{lo:g}, {hi:g}] rad"
    assert "got 2.8" in err.value.problem


BAD = [
    ("unknown_joint", ARM + "initial_q = { knee = 0.1 }\n", "initial_q.knee", '"shoulder"'),
    ("nan", ARM + "initial_q = { wrist = nan }\n", "initial_q.wrist", "rad"),
    ("string", ARM + 'initial_q = { wrist = "0.1" }\n', "initial_q.wrist", "rad"),
    ("not_a_table", ARM + "initial_q = 0.3\n", "initial_q", '"elbow"'),
    ("below", ARM + "initial_q = { wrist = -2.1 }\n", "initial_q.wrist", "[-2.0944, 2.0944] rad"),
    ("height_zero", WALKER + "base_height = 0.0\n", "base_height", "(0, 10] m"),
    ("height_high", WALKER + "base_height = 10.5\n", "base_height", "(0, 10] m"),
    ("height_inf", WALKER + "base_height = inf\n", "base_height", "(0, 10] m"),
    ("height_bool", WALKER + "base_height = true\n", "base_height", "(0, 10] m"),
    ("height_fixed_base", ARM + "base_height = 1.0\n", "base_height", "fixed-base"),
    ("no_keyframes", ARM + 'keyframe = "stand"\n', "keyframe", "qpos0"),
    ("unknown_keyframe", COMAN + 'keyframe = "sit"\n', "keyframe", '"bent_knees"'),
    ("contact_unknown", WALKER + 'contacts = ["fl_foot", "paw"]\n', "contacts[1]", "site, geom"),
    ("contact_twice", WALKER + 'contacts = ["fl_foot", "fl_foot"]\n', "contacts[1]", "once"),
    ("contacts_empty", WALKER + "contacts = []\n", "contacts", "site, geom or body"),
]


@pytest.mark.parametrize(("case", "text", "field", "allowed"), BAD, ids=[b[0] for b in BAD])
def test_bad_postures_and_contacts_are_refused_by_name(
    case: str, text: str, field: str, allowed: str
) -> None:
    with pytest.raises(SceneError) as err:
        parse_scene_text(text, "x.toml")
    assert err.value.field == field, (case, str(err.value))
    assert allowed in err.value.allowed, (case, str(err.value))
    assert str(err.value).startswith(f"x.toml: {field}: ")


def test_keyframe_stays_optional_and_accepted() -> None:
    for text in (COMAN + 'keyframe = "stand"\n', COMAN):
        scene = parse_scene_text(text)
        assert scene.keyframe == ("stand" if "keyframe" in text else None)


# ----------------------------------------------------------------------------- contacts
def test_contacts_may_be_sites_geoms_or_bodies_passed_on_as_named() -> None:
    walker = load_scene(DATA / "pointfoot_stand.toml")
    assert walker.contacts == FEET  # geoms: the walker has no site at all
    assert not walker.attractors["foot_land"].enabled  # point feet: off unless configured
    bodies = parse_scene_text(WALKER + 'contacts = ["fl_shank", "hr_shank", "trunk"]\n')
    assert bodies.contacts == ("fl_shank", "hr_shank", "trunk")
    quad = 'name = "q"\nmodel = "assets/quadruped/quadruped.xml"\nduration = 1.0\n'
    both = parse_scene_text(quad + 'contacts = ["fl_foot", "fr_shank", "hl_thigh"]\n')
    assert both.contacts == ("fl_foot", "fr_shank", "hl_thigh")  # a site, a geom, a body


def test_model_info_has_the_geoms_and_the_compiled_joint_ranges() -> None:
    from wbmc.scene import ModelInfo

    model = mujoco.MjModel.from_xml_path(str(WALKER_XML))
    info = ModelInfo.from_mujoco(model)
    assert set(FEET) <= set(info.geoms) and info.sites == ()
    assert set(FEET) <= set(info.point_feet) and "trunk" not in info.point_feet  # a box
    knee = info.joint_ranges[info.joints.index("fl_knee")]
    assert knee == pytest.approx((math.radians(-150), math.radians(-5)), abs=1e-12)


# ----------------------------------------------------------------------------- the models run
# These need the rest of published-MJCF support (motor gear, MuJoCo's masses, geom contacts in
# wbmc/model.py and wbmc/contacts.py): until it lands, the arm's GC run drifts (torques ten
# times too large, or no mass) and the walker does not load (its contacts are geoms).
def test_arm_holds_still_under_gc_alone() -> None:
    sim = simulation_from_scene(DATA / "arm3_hold.toml")
    assert not any(a.enabled for a in sim.attractors)
    q0 = sim.data.qpos.copy()
    qs, ctrls = run(sim, 3.0)
    drift = float(np.abs(qs - q0).max())
    assert drift < 0.01, f"drift {drift:.4f} rad in 3 s"
    ctrl_max = float(np.abs(ctrls).max())
    assert ctrl_max <= 3.0, f"|ctrl| {ctrl_max:.3g}: beyond the motors' ctrlrange +-3"


def test_arm_under_gc_mineff_momj_stays_finite() -> None:
    text = (DATA / "arm3_hold.toml").read_text()
    text += "\n[attractors.min_eff]\ngain = 0.1\n\n[attractors.mom_j]\ngain = 10.0\n"
    sim = simulation_from_scene(parse_scene_text(text))
    qs, ctrls = run(sim, 3.0)
    assert np.isfinite(qs).all() and np.isfinite(ctrls).all()
    ctrl_max = float(np.abs(ctrls).max())
    assert ctrl_max <= 3.0, f"|ctrl| {ctrl_max:.3g}: beyond the motors' ctrlrange +-3"


def test_pointfoot_walker_holds_still_under_gc_alone() -> None:
    text = (DATA / "pointfoot_stand.toml").read_text().split("[attractors.min_eff]")[0]
    sim = simulation_from_scene(parse_scene_text(text))
    assert not any(a.enabled for a in sim.attractors)
    joints = sim.robot.mj_qpos_idx
    run(sim, 0.2)  # the feet settle into the floor
    q0 = sim.data.qpos[joints].copy()
    qs, _ = run(sim, 3.0)
    drift = float(np.abs(qs[:, joints] - q0).max())
    assert drift < 0.01, f"drift {drift:.4f} rad in 3 s"


def test_pointfoot_walker_stands_on_its_foot_geoms_under_gc_mineff_momj() -> None:
    sim = simulation_from_scene(DATA / "pointfoot_stand.toml")
    assert {a.name for a in sim.attractors if a.enabled} == {"min_eff", "mom_j"}
    qs, ctrls = run(sim, 3.0)  # run() asserts: no fall, no divergence
    assert np.isfinite(qs).all() and np.isfinite(ctrls).all()
    ctrl_max = float(np.abs(ctrls).max())
    assert ctrl_max <= 1.0, f"|ctrl| {ctrl_max:.3g}: beyond the motors' ctrlrange +-1 (gear 20)"
    assert set(sim.last_contacts) == set(FEET)  # all four feet down, seen as the geoms
    assert qs[-1, 2] > 0.8 * 0.2691  # the trunk still up (the scene's base_height)
