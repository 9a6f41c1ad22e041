"""scene_text: a running simulation's settings written as a scene file that loads back into
the same attractors with the same values; its TOML emitter; ``wbmc run`` on the output."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from wbmc.app.cli import main as wbmc_main

from wbmc.scene import (
    SCENES_DIR,
    Scene,
    list_scenes,
    load_scene,
    parse_scene_text,
    scene_text,
    simulation_from_scene,
)
from wbmc.scene.build import default_robot
from wbmc.scene.writer import toml_float, toml_string, toml_value
from wbmc.sim import Simulation, default_attractors

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ODD_TEXT = 'He said "stop" \\ C:\\path\\n\n\ttab, \x1b[31m, \x7f, é ü 中文 🤖 \u2028 end'

# every event type, a partial set of WBMC joints, an extra end-effector site, a start event
EVERY_FEATURE = """
name = "every_feature"
description = "every feature"
keyframe = "stand"
duration = 5.0
wbmc_start = 1.5
wbmc_joints = ["WaistSag", "WaistLat", "RKneeSag"]
effort_limit = 40
gc_method = "eq2"

[hold]
kp = 300
kd = 3.5

[attractors.min_eff]
reading = "effort_direction"
joint_weights = { RKneeSag = 2.0 }

[attractors.jlim]
margins = { RKneeSag = 0.17 }

[end_effectors.torso]
enabled = false
mode = "force"
force = [0.0, 0.0, 5.0]

[[events]]
type = "push"
t = 3.0
body = "DWYTorso"
force = [40.0, 0.0, 0.0]
duration = 0.1

[[events]]
type = "move_target"
t = 2.0
site = "r_wrist"
target = [0.3, -0.3, 0.7]

[[events]]
type = "set_weight"
t = 2.5
attractor = "mom_j"
weight = 0.5

[[events]]
type = "switch"
t = 2.5
attractor = "ee_torso"
enabled = true

[[events]]
type = "start_wbmc"
t = 1.0

[[events]]
type = "hold"
t = 4.0
joints = ["WaistSag"]
duration = 0.5
"""


def modify(sim: Simulation) -> None:
    """Change values of every kind: weights, enabled flags, a gain, choices, vectors, a hand
    target, joint-map entries (floats chosen so that a lossy writer would show)."""
    for i, att in enumerate(sim.attractors):
        att.weight = 0.1 + i / 3.0
    sim.attractor("min_eff").gain = 0.1 + 0.2  # 0.30000000000000004
    sim.attractor("min_eff").reading = "sign_effort"
    sim.attractor("min_eff").joint_weights = {"RKneeSag": 1 / 3, "WaistSag": 2.5}
    sim.attractor("mom_j").gain = math.pi
    sim.attractor("mom_j").enabled = False
    sim.attractor("lin_mom_com").form = "squared"
    sim.attractor("lin_mom_com").v_ref = np.array([1e-17, -0.0, 123456.789])
    sim.attractor("jlim").margins = {"LKneeSag": 0.123456789012345678}
    sim.attractor("jlim").k_spring = 2999.9999999999995
    right = sim.attractor("ee_r_wrist")
    right.enabled = True
    right.target = np.array([0.1 + 0.2, -1 / 7, 0.8])
    left = sim.attractor("ee_l_wrist")
    left.mode = "force"
    left.force = np.array([1.5e-8, 2.0, -3.25])


def assert_same_attractors(a: Simulation, b: Simulation) -> None:
    assert [x.name for x in a.attractors] == [x.name for x in b.attractors]
    for x, y in zip(a.attractors, b.attractors, strict=True):
        assert type(x) is type(y)
        assert x.values() == y.values(), x.name  # exact, floats included


def assert_same_scene_fields(text: str, scene: Scene, original: Scene | None) -> None:
    assert "preset" not in tomllib.loads(text)
    if original is None:
        return
    for key in ("keyframe", "duration", "wbmc_start", "wbmc_joints", "effort_limit"):
        assert getattr(scene, key) == getattr(original, key), key
    assert scene.gc_method == original.gc_method and scene.hold == original.hold
    assert scene.events == original.events


@pytest.mark.parametrize("path", list_scenes(), ids=lambda p: p.stem)
def test_every_scene_round_trips_unchanged(path: Path) -> None:
    sim = simulation_from_scene(path)
    text = scene_text(sim, name=sim.scene.name, description=sim.scene.description)
    scene = parse_scene_text(text, "<written>")
    assert (scene.name, scene.description) == (sim.scene.name, sim.scene.description)
    assert_same_scene_fields(text, scene, sim.scene)
    assert_same_attractors(sim, simulation_from_scene(scene))


COMAN_SCENES = [p for p in list_scenes() if load_scene(p).model is None]  # (COMAN's names)


@pytest.mark.parametrize("path", COMAN_SCENES, ids=lambda p: p.stem)
def test_every_scene_round_trips_changed_values(path: Path) -> None:
    sim = simulation_from_scene(path)
    modify(sim)
    text = scene_text(sim, name="variant", description=ODD_TEXT)
    scene = parse_scene_text(text, "<written>")
    assert (scene.name, scene.description) == ("variant", ODD_TEXT)
    assert_same_scene_fields(text, scene, sim.scene)
    rebuilt = simulation_from_scene(scene)
    assert_same_attractors(sim, rebuilt)
    assert rebuilt.attractor("min_eff").gain == 0.30000000000000004
    assert rebuilt.attractor("ee_r_wrist").enabled
    assert tuple(rebuilt.attractor("ee_r_wrist").target) == (0.1 + 0.2, -1 / 7, 0.8)
    assert rebuilt.attractor("jlim").margins == {"LKneeSag": 0.123456789012345678}
    assert not rebuilt.attractor("mom_j").enabled


def test_another_robots_scene_keeps_its_model() -> None:
    """A scene of another robot than COMAN writes its ``model`` (repository-relative) and
    loads back onto that robot."""
    sim = simulation_from_scene(SCENES_DIR / "one_link.toml")
    sim.attractor("min_eff").gain = 0.1 + 0.2
    text = scene_text(sim, name="variant")
    assert 'model = "assets/one_link/one_link.xml"' in text
    rebuilt = simulation_from_scene(parse_scene_text(text, "<written>"))
    assert rebuilt.robot.joint_names == ("shoulder",)
    assert rebuilt.attractor("min_eff").gain == 0.30000000000000004
    assert_same_attractors(sim, rebuilt)


def test_the_start_posture_round_trips() -> None:
    """initial_q and base_height are written exactly and load back: on top of a
    keyframe (COMAN), and without one (the geared arm, whose file has no keyframe: no
    ``keyframe`` line is written)."""
    text = (
        'name = "p"\nduration = 2.0\nkeyframe = "bent_knees"\nbase_height = 0.5123456789\n'
        'initial_q = { RKneeSag = 0.1234567890123, "WaistYaw" = -0.2 }\n'
    )
    sim = simulation_from_scene(parse_scene_text(text))
    written = scene_text(sim, name="variant")
    scene = parse_scene_text(written, "<written>")
    assert scene.keyframe == "bent_knees" and scene.base_height == 0.5123456789
    assert scene.initial_q == {"RKneeSag": 0.1234567890123, "WaistYaw": -0.2}
    rebuilt = simulation_from_scene(scene)
    np.testing.assert_array_equal(rebuilt.data.qpos, sim.data.qpos)
    assert "base_height = 0.5123456789  # [m]" in written.splitlines()

    arm = (
        'name = "a"\nduration = 2.0\nmodel = "assets/test_models/arm3_gear.xml"\n'
        "initial_q = { shoulder = 0.8, elbow = -0.6 }\n"
    )
    sim = simulation_from_scene(parse_scene_text(arm))
    written = scene_text(sim, name="variant")
    assert "keyframe" not in written and "base_height" not in written
    scene = parse_scene_text(written, "<written>")
    assert (scene.keyframe, scene.initial_q) == (None, {"shoulder": 0.8, "elbow": -0.6})
    np.testing.assert_array_equal(simulation_from_scene(scene).data.qpos, [0.8, -0.6, 0.0])
    bare = parse_scene_text(written.replace("initial_q", "# initial_q"), "<written>")
    assert (bare.keyframe, bare.initial_q) == (None, {})


def test_every_feature_round_trips() -> None:
    original = parse_scene_text(EVERY_FEATURE, "<every feature>")
    sim = simulation_from_scene(original)
    sim.attractor("ee_torso").force = np.array([0.0, 0.25, 7.0])
    text = scene_text(sim, name="every_feature", description="every feature")
    scene = parse_scene_text(text, "<written>")
    assert_same_scene_fields(text, scene, original)
    assert scene.wbmc_start == 1.0  # the start event's, the earlier
    assert scene.wbmc_joints == ("WaistLat", "WaistSag", "RKneeSag")
    assert {type(e).type for e in scene.events} == {
        "push",
        "move_target",
        "set_weight",
        "switch",
        "start_wbmc",
        "hold",
    }
    assert_same_attractors(sim, simulation_from_scene(scene))
    assert "ee_torso" in scene.attractor_names


def test_text_has_units_header_and_the_events_note() -> None:
    sim = simulation_from_scene(SCENES_DIR / "push_recovery.toml")
    text = scene_text(sim, name="x")
    lines = text.splitlines()
    assert lines[0].startswith("# A variant of the scene push_recovery")
    assert "timed events below are the base scene's" in text
    assert "k_spring = 4000.0       # [N/m]" in lines
    assert "tau_max = 10.0          # [N m]" in lines
    assert "gain = 10.0             # [1/s]" in lines
    assert 'reading = "gradient"    # "gradient" | "effort_direction" | "sign_effort"' in lines
    assert "joint_weights = {}      # { <joint> = <value> }" in lines
    assert text.count("[[events]]") == 4
    assert 'description = ""' in lines


def test_a_simulation_without_a_scene_uses_the_defaults() -> None:
    sim = Simulation(default_robot(50.0), default_attractors(), keyframe="stand")
    sim.attractor("min_eff").gain = 0.2
    text = scene_text(sim, name="bare", description="no scene")
    scene = parse_scene_text(text)
    assert (scene.keyframe, scene.duration, scene.wbmc_start) == ("stand", 30.0, 0.0)
    assert scene.wbmc_joints == tuple(sim.robot.joint_names) and scene.events == ()
    assert (scene.effort_limit, scene.gc_method) == (50.0, "eq3")
    assert_same_attractors(sim, simulation_from_scene(scene))


def test_writes_only_what_loads() -> None:
    sim = simulation_from_scene(SCENES_DIR / "stand.toml")
    for bad in ("", "   "):
        with pytest.raises(ValueError, match="name"):
            scene_text(sim, name=bad)
    sim.attractor("mom_j").weight = float("nan")
    with pytest.raises(ValueError, match="mom_j.weight"):
        scene_text(sim, name="x")


@pytest.mark.parametrize(
    "name",
    ['quo"te', "back\\slash", "new\nline", "tab\t", "uni é 🤖", "\x00\x1f\x7f", "\ud800x"],
)
def test_odd_names_and_descriptions_round_trip(name: str) -> None:
    sim = simulation_from_scene(SCENES_DIR / "stand.toml")
    scene = parse_scene_text(scene_text(sim, name=name, description=name + ODD_TEXT))
    expected = name.replace("\ud800", "\ufffd")  # a lone surrogate is not writable as UTF-8
    assert (scene.name, scene.description) == (expected, expected + ODD_TEXT)


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_toml_string_round_trips_any_text(text: str) -> None:
    assert tomllib.loads(f"x = {toml_string(text)}\n")["x"] == text


@settings(max_examples=300, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_toml_float_round_trips_exactly(x: float) -> None:
    back = tomllib.loads(f"x = {toml_float(x)}\n")["x"]
    assert isinstance(back, float) and back == x
    assert math.copysign(1.0, back) == math.copysign(1.0, x)


def test_toml_values() -> None:
    value = {"a": [1.0, -0.0, 1e300], "b c": {"RKneeSag": 0.5}, "d": True, "e": ()}
    text = "\n".join(f"{toml_string(k)} = {toml_value(v)}" for k, v in value.items())
    assert tomllib.loads(text) == {**value, "e": []}
    for bad in (float("inf"), float("nan"), object()):
        with pytest.raises(ValueError):
            toml_value(bad)


def test_written_file_runs_with_the_cli(tmp_path: Path) -> None:
    sim = simulation_from_scene(load_scene(SCENES_DIR / "reach.toml"))
    modify(sim)
    path = tmp_path / "variant.toml"
    description = 'A "saved" variant: é\nsecond line \\ end'  # printable: it is the figure's title
    path.write_text(scene_text(sim, name="variant", description=description), encoding="utf-8")
    out = tmp_path / "out"
    code = wbmc_main(["run", str(path), "--out", str(out), "--duration", "0.05", "--quiet"])
    assert code == 0
    assert load_scene(path).description == description
    assert (out / "metrics.json").exists()
