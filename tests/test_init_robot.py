"""`wbmc init` (wbmc/bringup, app/init_robot.py) on the publishers' robots, unedited: the
supports found, the posture out of JLim's zone, the scene standing, the report's fields, and
every refusal."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np
import pytest
from wbmc.app.init_robot_press import PRESS_FRACTION, choose_press, press_to_try, with_press

from tests.robots import REPO_ROOT, publisher_scene
from wbmc.bringup import init_scene
from wbmc.bringup.posture import polygon_centroid, zone_violations
from wbmc.bringup.scaling import COMAN, JLIM_MARGIN, RobotSize, scaled_params
from wbmc.scene import parse_scene_text

WBMC = [sys.executable, "-m", "wbmc.app.cli"]

EXPECTED_SUPPORTS = {  # robot: (kind, {contact name: number of touching geoms})
    "h1": ("sole", {"left_ankle_link": 3, "right_ankle_link": 3}),
    "g1": ("sole", {"left_ankle_roll_link": 4, "right_ankle_roll_link": 4}),
    "go2": ("point", {"FL": 1, "FR": 1, "RL": 1, "RR": 1}),
}


@lru_cache(maxsize=3)
def _init(robot: str):  # noqa: ANN202
    return init_scene(publisher_scene(robot))


def _posture_data(found) -> tuple[mujoco.MjModel, mujoco.MjData]:  # noqa: ANN001
    """MuJoCo at the written scene's posture, rebuilt from the scene's own fields."""
    from wbmc.sim import reset_posture

    scene = parse_scene_text(found.text)
    mj = mujoco.MjModel.from_xml_path(str(found.model_path))
    data = mujoco.MjData(mj)
    reset_posture(mj, data, scene.keyframe, scene.initial_q, scene.base_height)
    return mj, data


@pytest.mark.parametrize("robot", ["h1", "g1", "go2"])
def test_the_supports_are_the_feet(robot: str) -> None:
    found = _init(robot)
    kind, expected = EXPECTED_SUPPORTS[robot]
    assert {s.name: len(s.geoms) for s in found.supports} == expected
    assert {s.kind for s in found.supports} == {kind}
    scene = parse_scene_text(found.text)
    assert scene.contacts == tuple(expected)
    assert scene.model == found.model_path and found.model_path.is_absolute()


def test_go2_point_feet_touch_at_the_sphere_bottom() -> None:
    """The contact point is each sphere's lowest point (geom_xpos - radius e_z), on the floor."""
    found = _init("go2")
    mj, data = _posture_data(found)
    for s in found.supports:
        g = mj.geom(s.name).id
        assert int(mj.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_SPHERE)
        bottom = data.geom_xpos[g] - np.array([0.0, 0.0, mj.geom_size[g, 0]])
        np.testing.assert_allclose(s.point_m, bottom, atol=1e-9)
        assert abs(bottom[2]) < 1e-6  # set down: on the floor
        assert np.linalg.norm(s.point_m - data.geom_xpos[g]) == pytest.approx(mj.geom_size[g, 0])


def test_h1_sole_corners_are_its_capsules_bottoms() -> None:
    """H1's sole: the three capsules' end points, less the radius (an independent sum)."""
    found = _init("h1")
    mj, data = _posture_data(found)
    sole = found.supports[0]
    body = mj.body(sole.body).id
    caps = [g for g in range(mj.ngeom) if mj.geom_bodyid[g] == body and mj.geom_contype[g]]
    expected = []
    for g in caps:
        axis = data.geom_xmat[g].reshape(3, 3)[:, 2] * mj.geom_size[g, 1]
        for end in (data.geom_xpos[g] + axis, data.geom_xpos[g] - axis):
            expected.append(end - [0.0, 0.0, mj.geom_size[g, 0]])
    np.testing.assert_allclose(
        np.sort(sole.corners_m, axis=0), np.sort(np.array(expected), axis=0), atol=1e-9
    )


@pytest.mark.parametrize("robot", ["h1", "g1", "go2"])
def test_the_posture_is_out_of_jlims_zone(robot: str) -> None:
    found = _init(robot)
    scene = parse_scene_text(found.text)
    margin = scene.attractors["jlim"].params["margin"]
    mj, data = _posture_data(found)
    for j in range(mj.njnt):
        if not mj.jnt_limited[j] or int(mj.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_HINGE):
            continue
        lo, hi = mj.jnt_range[j]
        q = data.qpos[mj.jnt_qposadr[j]]
        band = margin * (hi - lo)
        assert lo + band < q < hi - band, f"{mj.joint(j).name} = {q} in [{lo}, {hi}]"


def test_zone_violations_refuses_a_joint_at_its_limit_or_in_the_zone() -> None:
    lo, hi, margin = np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0]), np.full(3, 0.1)
    bad = zone_violations(np.array([0.0, 0.05, 0.5]), lo, hi, margin)
    assert bad.tolist() == [True, True, False]


@pytest.mark.parametrize("robot", ["g1", "go2"])
def test_the_com_sits_over_the_support_polygons_centre(robot: str) -> None:
    found = _init(robot)
    mj, data = _posture_data(found)
    root = mj.body(found.robot.root_body).id
    corners = np.vstack([s.corners_m for s in found.supports])
    assert np.linalg.norm(data.subtree_com[root][:2] - polygon_centroid(corners)) < 2.5e-3


def test_polygon_centroid_of_an_l_free_rectangle_and_a_triangle() -> None:
    square = np.array([[0, 0], [2, 0], [2, 1], [0, 1], [1, 0.5]], dtype=float)
    np.testing.assert_allclose(polygon_centroid(square), [1.0, 0.5])
    np.testing.assert_allclose(polygon_centroid(np.array([[0, 0], [3, 0], [0, 3.0]])), [1, 1])


def test_comans_reference_size_is_comans() -> None:
    """The scaling's reference numbers, from COMAN's model and stand keyframe."""
    from wbmc.model import load_robot

    robot = load_robot(effort_limit=50.0)
    data = mujoco.MjData(robot.mj)
    mujoco.mj_resetDataKeyframe(robot.mj, data, robot.mj.key("stand").id)
    mujoco.mj_forward(robot.mj, data)
    root = robot.mj.body(robot.root_body).id
    assert COMAN.mass_kg == pytest.approx(robot.total_mass, abs=1e-3)
    assert COMAN.com_height_m == pytest.approx(data.subtree_com[root][2], abs=2e-3)
    assert COMAN.leg_length_m == pytest.approx(data.xpos[root][2], abs=2e-3)
    assert COMAN.leg_torque_nm == pytest.approx(float(np.min(robot.tau_limit)))


def test_the_scaling_gives_comans_values_for_coman_and_scales_by_the_rule() -> None:
    same = scaled_params(COMAN)
    assert same["min_eff"]["gain"] == pytest.approx(0.1)
    assert same["mom_j"]["gain"] == pytest.approx(10.0)
    assert same["jlim"]["k_spring"] == pytest.approx(3000.0)
    assert same["foot_land"]["max_force"] == pytest.approx(300.0)
    double = RobotSize(2 * COMAN.mass_kg, 4 * COMAN.com_height_m, 4 * COMAN.leg_length_m, 100.0)
    p = scaled_params(double)
    assert p["mom_j"]["gain"] == pytest.approx(10.0 / 2)  # omega halves
    assert p["min_eff"]["gain"] == pytest.approx(0.1 * 8**2)  # (m g L) x 8, squared
    assert p["min_eff"]["tau_max"] == pytest.approx(20.0)
    assert p["ee"]["k_spring"] == pytest.approx(200.0 * 2 / 4)
    assert p["ee"]["max_force"] == pytest.approx(80.0)
    assert p["jlim"]["margin"] == JLIM_MARGIN
    assert p["lin_mom_com"]["com_gain"] == pytest.approx(
        0.5 * math.sqrt(9.81 / COMAN.com_height_m) / 2
    )
    assert p["foot_land"]["slide_speed"] == pytest.approx(0.03 * math.sqrt(9.81 * 4 * 0.515))


@pytest.mark.parametrize("robot", ["h1", "g1", "go2"])
def test_the_init_scene_stands_ten_seconds(robot: str) -> None:
    from wbmc.app.init_robot import MAX_SLIP_M, stand_check

    result = stand_check(_init(robot).text)
    assert result.fell_at_s is None
    assert result.max_foot_slip_m <= MAX_SLIP_M
    assert result.stands


def test_the_stand_check_refuses_feet_that_slide() -> None:
    """Go2 with the dimensional MinEff gain (0.34) stands but its feet slide 8 cm: refused."""
    from wbmc.app.init_robot import stand_check

    text = _init("go2").text
    gain = scaled_params(_init("go2").size)["min_eff"]["gain"]
    slid = text.replace(f"gain = {gain!r}", "gain = 0.34", 1)
    assert slid != text
    result = stand_check(slid)
    assert result.fell_at_s is None and result.max_foot_slip_m > 0.01 and not result.stands


def test_the_capture_limit_is_m_omega_d() -> None:
    """Go2's forward capture limit from its CoM and its front feet (an independent sum)."""
    from wbmc.app.init_robot import _sim

    from wbmc.push import capture_limit, settle

    found = _init("go2")
    sim = settle(_sim(found.text))
    root = sim.model.body(sim.robot.root_body).id
    com = sim.data.subtree_com[root]
    front = max(
        sim.data.geom_xpos[sim.model.geom(n).id][0] for n in ("FL", "FR")
    )  # a sphere's bottom is below its centre
    omega = math.sqrt(9.81 / com[2])
    expected = sim.robot.total_mass * omega * (front - com[0])
    assert capture_limit(sim, 0.0)["limit_Ns"] == pytest.approx(expected, rel=2e-2)


def test_a_body_sole_is_the_support_polygon_and_its_slip_point() -> None:
    """G1's soles (bodies of four spheres) in the push bench's polygon and foot positions."""
    from wbmc.app.init_robot import _sim

    from wbmc.push import feet_positions, support_corners

    sim = _sim(_init("g1").text)
    m, d = sim.model, sim.data
    feet = [m.body(s).id for s in ("left_ankle_roll_link", "right_ankle_roll_link")]
    spheres = [g for g in range(m.ngeom) if m.geom_bodyid[g] in feet and m.geom_contype[g]]
    expected = d.geom_xpos[spheres] - np.outer(m.geom_size[spheres, 0], [0, 0, 1])
    np.testing.assert_allclose(np.sort(support_corners(sim), axis=0), np.sort(expected, axis=0))
    feet = feet_positions(sim)
    np.testing.assert_allclose(feet["left_ankle_roll_link"], d.body("left_ankle_roll_link").xpos)


def test_the_scene_writes_and_reads_back(tmp_path: Path) -> None:
    found = _init("go2")
    path = found.write(tmp_path / "go2.toml")
    from wbmc.scene import load_scene

    scene = load_scene(path)
    assert scene.model == found.model_path
    assert "swing_foot" not in scene.attractors


def _run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*WBMC, "init", *args], capture_output=True, text=True, cwd=cwd or REPO_ROOT, timeout=600
    )


@pytest.mark.slow  # ~27 s
def test_wbmc_init_json_has_the_fields(tmp_path: Path) -> None:
    out = tmp_path / "g1.toml"
    done = _run(str(publisher_scene("g1")), "--out", str(out), "--json")
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["stands"] is True
    assert isinstance(report["max_foot_slip_m"], float)
    assert set(report["capture_limit_Ns"]) == {"0", "45", "90", "135", "180", "225", "270", "315"}
    assert all(isinstance(v, float) for v in report["capture_limit_Ns"].values())
    assert set(report["push_fraction"]) == set(report["capture_limit_Ns"])
    assert all(isinstance(v, float) and v >= 0 for v in report["push_fraction"].values())
    assert isinstance(report["reach_error_m"], float)
    assert out.is_file() and "Traceback" not in done.stderr
    # G1 stands on full soles: the press is measured, and kept (0.53 -> 0.81 when measured)
    press = report["press"]
    before, after = press["push_fraction_min"]
    assert press["kept"] is True and after > before, press
    assert math.isclose(press["press_m"], PRESS_FRACTION * _init("g1").size.leg_length_m)
    written = parse_scene_text(out.read_text()).attractors["foot_land"].params["press"]
    assert written == pytest.approx(press["press_m"], rel=1e-3)
    assert min(report["push_fraction"].values()) == after  # the report is the kept scene's


@pytest.mark.parametrize(("robot", "tried"), [("g1", True), ("h1", False), ("go2", False)])
def test_the_press_is_tried_on_full_soles_only(robot: str, tried: bool) -> None:
    """G1's soles are full; H1's are line soles and Go2 has point feet (the press harmed
    both when measured)."""
    found = _init(robot)
    press = press_to_try(found)
    if tried:
        assert press == pytest.approx(PRESS_FRACTION * found.size.leg_length_m)
    else:
        assert press is None


def test_with_press_writes_the_foot_landing_table_and_reads_back() -> None:
    text = _init("g1").text
    pressed = with_press(text, 0.05)
    assert parse_scene_text(pressed).attractors["foot_land"].params["press"] == 0.05
    again = with_press(pressed, 0.02)  # replaced, not added
    assert again.count("\npress =") == 1
    assert parse_scene_text(again).attractors["foot_land"].params["press"] == 0.02
    rest = [line for line in again.splitlines() if not line.startswith("press =")]
    assert rest == text.splitlines()  # nothing else changed
    with pytest.raises(ValueError, match=r"press: must be a number >= 0"):
        with_press(text, -0.01)
    without = text.replace("[attractors.foot_land]", "[attractors.other]")
    with pytest.raises(ValueError, match=r"no \[attractors.foot_land\] table"):
        with_press(without, 0.05)


@pytest.mark.parametrize(
    ("with_min", "stands", "kept"),
    [(0.8, True, True), (0.6, True, False), (0.5, True, False), (0.9, False, False)],
)
def test_the_press_is_kept_only_if_it_stands_and_is_stronger(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, with_min: float, stands: bool, kept: bool
) -> None:
    from wbmc.app import init_robot

    found = dataclasses.replace(_init("g1"))  # (a copy: choose_press may change its text)
    path = found.write(tmp_path / "g1.toml")
    before = {"stands": True, "push_fraction": {"0": 0.6, "90": 0.7}}
    seen = []

    def measure(text: str, hands: tuple[str, ...]) -> dict:
        seen.append(text)
        return {"stands": stands, "push_fraction": {"0": with_min, "90": 1.0}}

    monkeypatch.setattr(init_robot, "measure", measure)
    press = choose_press(found, path, before)
    assert press is not None and press["kept"] is kept
    assert press["push_fraction_min"] == [0.6, with_min]
    assert len(seen) == 1 and "press =" in seen[0]
    assert ("press =" in path.read_text()) is kept and ("press =" in found.text) is kept
    # not tried: a robot on point feet, or a scene that did not stand
    assert choose_press(_init("go2"), path, before) is None
    assert choose_press(found, path, {"stands": False}) is None
    assert len(seen) == 1


def test_wbmc_init_without_hands_reports_a_null_reach() -> None:
    from wbmc.app.init_robot import reach_error

    assert reach_error(_init("go2").text, None) == (None, True)
    assert _init("go2").hands == ()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["/no/such/model.xml"], "no such model file"),
        ([str(REPO_ROOT / "assets" / "one_link" / "one_link.xml")], "fixed base"),
    ],
)
def test_wbmc_init_refuses_bad_input_with_one_line(args: list[str], message: str) -> None:
    if not Path(args[0]).exists() and "no such" not in message:
        pytest.skip(f"{args[0]} not in the repository")
    done = _run(*args)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in done.stderr


def test_wbmc_init_refuses_an_out_that_is_a_folder(tmp_path: Path) -> None:
    done = _run(str(publisher_scene("go2")), "--out", str(tmp_path))
    assert done.returncode == 2 and "is a folder" in done.stderr


def test_a_model_without_a_floor_is_refused(tmp_path: Path) -> None:
    xml = tmp_path / "nofloor.xml"
    xml.write_text(
        '<mujoco><worldbody><body name="b"><freejoint/><geom type="sphere" size="0.1"/>'
        '<body name="c"><joint name="j" axis="0 1 0" range="-1 1"/><geom type="sphere" '
        'size="0.05" pos="0 0 -0.2"/></body></body></worldbody>'
        '<actuator><motor joint="j" ctrlrange="-1 1"/></actuator></mujoco>'
    )
    with pytest.raises(ValueError, match="floor"):
        init_scene(xml)


def test_the_tune_spec_is_a_valid_wbmc_tune_spec(tmp_path: Path) -> None:
    from wbmc.app.init_robot_tune import TRIALS, spec_text
    from wbmc.app.tune.spec import load_spec

    scene = _init("go2").write(tmp_path / "go2.toml")
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(spec_text(scene, soles=False))
    spec = load_spec(spec_path)
    assert spec.trials == TRIALS
    assert {v.field for v in spec.vary} == {
        "min_eff.weight", "mom_j.weight", "lin_mom_com.weight", "ang_mom_com.weight",
        "foot_land.weight",  # FootLanding returns point feet too
    }  # fmt: skip
    assert len(spec.episodes.push_directions) == 8


def _fake_tune(monkeypatch: pytest.MonkeyPatch, figures: dict, returncode: int = 0) -> None:
    """``wbmc tune`` replaced by one that writes ``best.toml`` (MomJ's weight 2), and the
    measurement by ``figures``."""
    import wbmc.app.init_robot as init_robot

    def run(cmd, **kwargs):  # noqa: ANN001, ANN003, ANN202
        out = Path(cmd[cmd.index("--out") + 1])
        if returncode == 0:
            out.mkdir(parents=True)
            scene = Path(cmd[cmd.index("tune") + 1]).read_text().split('scene = "')[1]
            text = Path(scene.split('"')[0]).read_text()
            (out / "best.toml").write_text(
                text.replace(
                    "[attractors.mom_j]   # MomJ, Eqs. 7-8\nweight = 1.0",
                    "[attractors.mom_j]   # MomJ, Eqs. 7-8\nweight = 2.0",
                )  # fmt: skip
            )
        return subprocess.CompletedProcess(cmd, returncode, "", "wbmc tune: error: boom")

    monkeypatch.setattr(subprocess, "run", run)
    monkeypatch.setattr(init_robot, "measure", lambda text, hands: dict(figures))


@pytest.mark.parametrize(("tuned_min", "stands", "kept"), [(0.6, True, True),
                                                           (0.4, True, False),
                                                           (0.9, False, False)])  # fmt: skip
def test_tune_keeps_the_tuned_scene_only_if_it_stands_and_is_better(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, tuned_min: float, stands: bool, kept: bool
) -> None:
    from wbmc.app.init_robot_tune import tune_scene

    found = _init("go2")
    path = found.write(tmp_path / "go2.toml")
    before = {"stands": True, "push_fraction": {"0": 0.5, "90": 0.7}}
    _fake_tune(monkeypatch, {"stands": stands, "push_fraction": {"0": tuned_min, "90": 1.0}})
    tuned = tune_scene(found, path, before)
    assert tuned["kept"] is kept
    assert tuned["weights"]["mom_j"] == 2.0
    if kept:
        assert "weight = 2.0" in path.read_text()
        assert (tmp_path / "go2_init.toml").read_text() == found.text
    else:
        assert path.read_text() == found.text
        assert "weight = 2.0" in (tmp_path / "go2_tuned.toml").read_text()


def test_a_failed_tune_is_reported_not_raised(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from wbmc.app.init_robot_tune import tune_scene

    found = _init("go2")
    path = found.write(tmp_path / "go2.toml")
    _fake_tune(monkeypatch, {}, returncode=2)
    tuned = tune_scene(found, path, {"stands": True, "push_fraction": {"0": 0.5}})
    assert tuned["error"] == "wbmc tune: error: boom"
    assert path.read_text() == found.text


def test_the_push_bench_takes_body_soles() -> None:
    """bench/push_recovery.py's capture limit on G1's body soles (it refused them: "no geom
    'left_ankle_roll_link'"): the CoM's distance to the front edge of the four spheres."""
    from wbmc.app.init_robot import _sim

    from bench.push_recovery import capture_limit
    from wbmc.push import settle, support_corners

    sim = settle(_sim(_init("g1").text))
    lim = capture_limit(sim, 0.0)
    com = sim.data.subtree_com[sim.model.body(sim.robot.root_body).id]
    assert lim["edge_m"] == pytest.approx(support_corners(sim)[:, 0].max() - com[0], abs=1e-4)


TWO_LEGS = """<mujoco model="two_legs">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="trunk" pos="0 0 1.0">
      <freejoint/>
      <geom type="box" size="0.1 0.15 0.05" mass="5"/>
      <body name="lleg" pos="0 0.1 -0.05">
        <joint name="lhip" axis="0 1 0" range="0 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" mass="1"/>
        <body name="lfoot" pos="0 0 -0.45">
          <joint name="lank" axis="0 1 0" range="-0.5 0.5"/>
          <geom type="box" size="0.08 0.04 0.01" mass="0.5"/>
        </body>
      </body>
      <body name="rleg" pos="0 -0.1 -0.05">
        <joint name="rhip" axis="0 1 0" range="0 1"/>
        <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.02" mass="1"/>
        <body name="rfoot" pos="0 0 -0.45">
          <joint name="rank" axis="0 1 0" range="-0.5 0.5"/>
          <geom type="box" size="0.08 0.04 0.01" mass="0.5"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="lhip" ctrlrange="-50 50"/><motor joint="lank" ctrlrange="-50 50"/>
    <motor joint="rhip" ctrlrange="-50 50"/><motor joint="rank" ctrlrange="-50 50"/>
  </actuator>
</mujoco>
"""


def test_without_a_keyframe_qpos0_is_moved_out_of_the_zone_and_set_down(tmp_path: Path) -> None:
    """qpos0 puts both hips at their lower limit: moved out of JLim's zone (3 % of the range,
    then 1 % more), the root set down from 1 m until a foot touches the floor."""
    xml = tmp_path / "two_legs.xml"
    xml.write_text(TWO_LEGS)
    found = init_scene(xml)
    assert found.posture.keyframe is None
    assert set(found.posture.moved) == {"lhip", "rhip"}
    assert all(a == 0.0 and b == pytest.approx(0.04) for a, b in found.posture.moved.values())
    assert [s.name for s in found.supports] == ["lfoot", "rfoot"]
    mj, data = _posture_data(found)
    assert data.qpos[2] < 0.6  # set down from the file's 1 m
    bottoms = [data.geom_xpos[g] - data.geom_xmat[g].reshape(3, 3) @ [0, 0, 0.01]
               for g in (mj.body("lfoot").geomadr[0], mj.body("rfoot").geomadr[0])]  # fmt: skip
    corners = np.vstack([s.corners_m for s in found.supports])
    assert abs(corners[:, 2].min()) < 1e-6  # the lowest corner on the floor
    assert all(b[2] > -1e-6 for b in bottoms)
    assert "\nkeyframe = " not in found.text and "\nbase_height = " in found.text


def test_an_attractor_file_declares_its_own_scaling_and_the_scene_writes_it() -> None:
    """A new attractor that says it belongs in an init scene is written with its own scaled
    parameters, no bringup code edited; one that says nothing keeps its defaults and is left
    out (as the stepping attractor is)."""
    from dataclasses import dataclass
    from typing import ClassVar

    from wbmc.attractors import Attractor, param, registered
    from wbmc.bringup import scene_text_for

    found = _init("g1")
    with registered():

        @dataclass
        class Scaled(Attractor):
            kind: ClassVar[str] = "scaled_probe"
            in_init_scene: ClassVar[bool] = True
            init_comment: ClassVar[str] = "a probe"
            gain: float = param(1.0, lo=0.0, unit="1/s")

            @classmethod
            def scaled(cls, robot: RobotSize) -> dict[str, float]:
                return {"gain": cls.default_value("gain") * robot.mass_kg}

            def generalized_force(self, state):  # noqa: ANN001, ANN202
                return 0.0 * state.v

        @dataclass
        class Silent(Attractor):
            kind: ClassVar[str] = "silent_probe"

            def generalized_force(self, state):  # noqa: ANN001, ANN202
                return 0.0 * state.v

        params = scaled_params(found.size)
        assert params["scaled_probe"] == {"gain": found.size.mass_kg}
        assert "silent_probe" not in params and Silent.scaled(found.size) == {}
        text = scene_text_for(
            found.model_path, found.supports, found.posture, found.hands, params, found.size, "p"
        )
        scene = parse_scene_text(text)
    assert scene.attractors["scaled_probe"].params["gain"] == pytest.approx(found.size.mass_kg)
    assert "[attractors.scaled_probe]  # a probe" in text
    assert "silent_probe" not in text and "[attractors.swing_foot]" not in text
