"""Scene files: every shipped scene loads, malformed input fails with a located message."""

from __future__ import annotations

import copy
import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wbmc.attractors import (
    AngularMomentum,
    EndEffector,
    FootLanding,
    JointLimits,
    JointMomentum,
    LinearMomentum,
    MinEffort,
    SwingFoot,
    Upright,
    attractor_class,
    kinds,
)
from wbmc.scene import (
    EVENT_TYPES,
    SCENES_DIR,
    HoldEvent,
    ModelInfo,
    MoveTargetEvent,
    PushEvent,
    Scene,
    SceneError,
    SetWeightEvent,
    StartWbmcEvent,
    SwitchEvent,
    attractor_checkers,
    format_path,
    list_scenes,
    load_scene,
    parse_scene,
    parse_scene_text,
    resolve_scene,
)

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

REPO = Path(__file__).resolve().parent.parent
ATTRACTOR_KINDS = kinds()
ATTRACTOR_CLASSES = {kind: attractor_class(kind) for kind in ATTRACTOR_KINDS}
COMMON = ("weight", "enabled")
ATTRACTOR_PARAMS = {
    kind: {k: c for k, c in attractor_checkers(cls).items() if k not in COMMON}
    for kind, cls in ATTRACTOR_CLASSES.items()
}
END_EFFECTOR_PARAMS = {k: c for k, c in attractor_checkers(EndEffector).items() if k not in COMMON}
FIVE = ("min_eff", "mom_j", "lin_mom_com", "ang_mom_com", "jlim")
KINDS = (*FIVE, "foot_land", "swing_foot", "upright")
ORDER = (*KINDS, "ee_l_wrist", "ee_r_wrist")

# Which attractors each shipped scene starts with enabled.
EXPECTED_ENABLED: dict[str, set[str]] = {
    "stand": {*FIVE, "foot_land", "swing_foot", "upright"},
    "bent_knees": set(FIVE),
    "waist_push": {"min_eff", "mom_j"},
    "reach": {*FIVE, "foot_land", "ee_r_wrist"},
    "push_recovery": {*FIVE, "foot_land"},
}

# A scene using every feature, the base of the malformed cases and of the fuzz tests.
FULL = """
name = "full"
description = "every feature"
keyframe = "stand"
duration = 5.0
wbmc_start = 1
wbmc_joints = ["WaistSag", "WaistLat", "RKneeSag"]
effort_limit = 40
gc_method = "kkt"

[hold]
kp = 300
kd = 3.5

[attractors.min_eff]
enabled = true
weight = 1.0
gain = 0.1
reading = "effort_direction"
joint_weights = { RKneeSag = 2.0 }
tau_max = 10.0

[attractors.mom_j]
gain = 10

[attractors.lin_mom_com]
v_ref = [0.0, 0.0, 0.0]
form = "squared"
eps = 0.05

[attractors.ang_mom_com]
enabled = false
l_ref = [0, 0, 0]

[attractors.jlim]
margin = 0.174
margins = { RKneeSag = 0.17 }
k_spring = 3000
k_damper = 2

[end_effectors.r_wrist]
enabled = true
weight = 2.0
mode = "position"
target = [0.40, -0.16, 0.80]
target_velocity = [0, 0, 0]
k_spring = 200
k_damper = 20
force = [0, 0, 0]
max_force = 40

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
t = 2.5
site = "r_wrist"
target = [0.3, -0.3, 0.7]

[[events]]
type = "set_weight"
t = 2.0
attractor = "ee_r_wrist"
weight = 0.5

[[events]]
type = "switch"
t = 2.0
attractor = "ang_mom_com"
enabled = true

[[events]]
type = "start_wbmc"
t = 0.5

[[events]]
type = "hold"
t = 4.0
joints = ["WaistSag"]
duration = 0.5
"""

BASE = 'name = "t"\nkeyframe = "stand"\nduration = 5.0\n'


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------
# The shipped scenes
# --------------------------------------------------------------------------------------


def test_scenes_dir_has_the_five_scenes() -> None:
    assert SCENES_DIR == REPO / "scenes"
    names = [p.stem for p in list_scenes()]
    assert names == sorted(names)
    assert set(EXPECTED_ENABLED) <= set(names)


@pytest.mark.parametrize("path", list_scenes(), ids=lambda p: p.stem)
def test_every_scene_loads(path: Path) -> None:
    scene = load_scene(path)
    assert scene.name == path.stem
    assert scene.description
    assert scene.path == path and scene.source == str(path)
    assert 0.0 <= scene.wbmc_start <= scene.duration
    assert all(0.0 <= e.t < scene.duration for e in scene.events)
    assert [e.t for e in scene.events] == sorted(e.t for e in scene.events)
    attractors = scene.build_attractors()
    if scene.model is None:  # COMAN: every attractor, both hands
        assert [a.name for a in attractors][: len(ORDER)] == list(ORDER)
    else:  # another robot: the attractors its sites allow (a fixed base: no foot landing;
        # point feet: foot landing, off unless the scene's file names it)
        assert [a.name for a in attractors][: len(FIVE)] == list(FIVE)
        landing = [a for a in attractors if a.name == "foot_land"]
        assert bool(landing) == bool(scene.contacts), scene.contacts
        on_in_file = "foot_land" in tomllib.loads(path.read_text()).get("attractors", {})
        assert [a.enabled for a in landing] == [on_in_file] * len(landing), path.name
    assert tuple(a.name for a in attractors) == scene.attractor_names


@pytest.mark.parametrize("name", sorted(EXPECTED_ENABLED))
def test_enabled_attractors(name: str) -> None:
    scene = load_scene(SCENES_DIR / f"{name}.toml")
    enabled = {a.name for a in scene.build_attractors() if a.enabled}
    assert enabled == EXPECTED_ENABLED[name]


def test_stand_parameters() -> None:
    scene = load_scene(SCENES_DIR / "stand.toml")
    assert (scene.keyframe, scene.duration, scene.wbmc_start) == ("stand", 30.0, 0.0)
    assert len(scene.wbmc_joints) == 23
    me, mj, lm, am, jl, fl, step, up, el, er = scene.build_attractors()
    assert isinstance(me, MinEffort) and (me.gain, me.tau_max) == (0.1, 10.0)
    assert isinstance(mj, JointMomentum) and mj.gain == 10.0
    assert isinstance(lm, LinearMomentum) and lm.gain == 1.0
    assert isinstance(am, AngularMomentum) and am.gain == 0.5
    assert isinstance(jl, JointLimits)
    assert (jl.margin, jl.k_spring, jl.k_damper) == (0.174, 3000.0, 2.0)
    assert isinstance(up, Upright) and up.enabled and up.site == "torso"
    assert (up.k_rot, up.k_rot_damper, up.free_tilt) == (500.0, 5.0, 0.15)
    assert isinstance(fl, FootLanding) and (fl.k_spring, fl.press) == (4000.0, 0.04)
    assert isinstance(step, SwingFoot) and step.enabled
    assert (step.max_step, step.swing_s, step.region_margin, step.front_margin) == (
        0.35,
        0.25,
        0.03,
        0.02,
    )
    for ee, site in ((el, "l_wrist"), (er, "r_wrist")):
        assert isinstance(ee, EndEffector) and ee.site == site and not ee.enabled
        assert scene.end_effectors[site].listed
        np.testing.assert_array_equal(ee.target, np.zeros(3))


def test_bent_knees_and_waist_push() -> None:
    bent = load_scene(SCENES_DIR / "bent_knees.toml")
    assert (bent.keyframe, bent.wbmc_start, bent.duration) == ("bent_knees", 2.0, 6.0)
    assert not any(cfg.listed for cfg in bent.end_effectors.values())
    waist = load_scene(SCENES_DIR / "waist_push.toml")
    assert waist.wbmc_joints == ("WaistLat", "WaistSag")
    push, hold = waist.events
    assert isinstance(push, PushEvent) and push.body == "DWYTorso"
    assert push.force[0] > 0 and push.force[1:] == (0.0, 0.0)
    assert (push.t, push.duration, push.end) == (2.0, 1.0, 3.0)
    assert isinstance(hold, HoldEvent) and set(hold.joints) == {"WaistSag", "WaistLat"}
    assert (hold.t, hold.duration) == (push.end, 0.5)  # held where the push left it
    assert not waist.attractors["jlim"].listed


def test_reach_and_push_recovery() -> None:
    reach = load_scene(SCENES_DIR / "reach.toml")
    hand = reach.build_attractors({"l_wrist": [0.1, 0.2, 0.5], "r_wrist": [9.0, 9.0, 9.0]})
    el, er = hand[-2], hand[-1]
    np.testing.assert_allclose(el.target, [0.1, 0.2, 0.5])  # filled: no target in the file
    shoulder = np.array([0.005, -0.156, 0.839])
    assert np.linalg.norm(er.target - shoulder) > 0.37  # beyond the arm (given target kept)
    assert er.target[0] > 0.35
    (move,) = reach.events_of(MoveTargetEvent)
    assert move.site == "r_wrist" and move.t > 0
    pushes = load_scene(SCENES_DIR / "push_recovery.toml").events_of(PushEvent)
    directions = {tuple(np.sign(p.force).astype(int)) for p in pushes}
    assert len(pushes) >= 4 and len(directions) >= 4
    assert all(p.body == "DWYTorso" for p in pushes)


# --------------------------------------------------------------------------------------
# Semantics
# --------------------------------------------------------------------------------------


def test_full_scene() -> None:
    scene = parse_scene_text(FULL, "full.toml")
    assert scene.wbmc_start == 0.5  # the earlier start_wbmc event wins
    assert scene.wbmc_joints == ("WaistLat", "WaistSag", "RKneeSag")  # model order
    assert scene.effort_limit == 40.0 and isinstance(scene.effort_limit, float)
    assert (scene.hold.kp, scene.hold.kd, scene.gc_method) == (300.0, 3.5, "kkt")
    assert [type(e) for e in scene.events] == [
        StartWbmcEvent,
        SetWeightEvent,
        SwitchEvent,
        MoveTargetEvent,
        PushEvent,
        HoldEvent,
    ]  # sorted by t, file order among equal t
    names = [a.name for a in scene.build_attractors()]
    assert names == [*ORDER, "ee_torso"]
    built = {a.name: a for a in scene.build_attractors()}
    assert built["min_eff"].joint_weights == {"RKneeSag": 2.0}
    assert built["min_eff"].reading == "effort_direction"
    assert built["jlim"].margins == {"RKneeSag": 0.17}
    assert built["lin_mom_com"].form == "squared"
    assert not built["ang_mom_com"].enabled
    assert built["ee_r_wrist"].weight == 2.0 and built["ee_r_wrist"].enabled
    assert built["ee_torso"].mode == "force" and built["ee_torso"].site == "torso"
    np.testing.assert_array_equal(built["ee_torso"].force, [0.0, 0.0, 5.0])


def test_build_attractors_fresh_objects() -> None:
    scene = parse_scene_text(FULL, "full.toml")
    a = {x.name: x for x in scene.build_attractors()}
    b = {x.name: x for x in scene.build_attractors()}
    with pytest.raises(ValueError, match="read-only"):  # vectors change by assignment only
        a["ee_r_wrist"].target[0] = 99.0
    a["ee_r_wrist"].target = np.array([99.0, 0.0, 0.0])
    a["min_eff"].joint_weights["RKneeSag"] = 5.0
    assert b["ee_r_wrist"].target[0] == pytest.approx(0.40)
    assert b["min_eff"].joint_weights == {"RKneeSag": 2.0}
    assert scene.end_effectors["r_wrist"].params["target"] == (0.40, -0.16, 0.80)


def test_listed_empty_table_enables_defaults() -> None:
    scene = parse_scene_text(BASE + "[attractors.lin_mom_com]\n[end_effectors.l_wrist]\n")
    built = {a.name: a for a in scene.build_attractors()}
    assert built["lin_mom_com"].enabled and built["lin_mom_com"].gain == LinearMomentum().gain
    assert built["ee_l_wrist"].enabled
    assert not built["ee_r_wrist"].enabled
    for kind in ("min_eff", "mom_j", "ang_mom_com", "jlim"):
        ref = ATTRACTOR_CLASSES[kind](enabled=False)
        assert not built[kind].enabled and built[kind].weight == ref.weight
    assert scene.wbmc_start == 0.0 and scene.gc_method == "eq3" and scene.events == ()


def test_start_wbmc_without_wbmc_start() -> None:
    text = BASE + '[[events]]\ntype = "start_wbmc"\nt = 1.5\n'
    assert parse_scene_text(text).wbmc_start == 1.5
    assert parse_scene_text(text.replace("duration", "wbmc_start = 1.0\nduration")).wbmc_start == 1


def test_params_match_the_dataclasses() -> None:
    """The loader knows exactly the attractors' own fields (no more, no fewer)."""
    common = {"weight", "enabled"}
    for kind in ATTRACTOR_KINDS:
        fields = dataclasses.fields(ATTRACTOR_CLASSES[kind])
        names = {f.name for f in fields if f.init} - common  # init=False: runtime memory
        assert names == set(ATTRACTOR_PARAMS[kind]), kind
        assert ATTRACTOR_CLASSES[kind].kind == kind
    names = {f.name for f in dataclasses.fields(EndEffector) if f.init} - common - {"site"}
    assert names == set(END_EFFECTOR_PARAMS)
    assert set(EVENT_TYPES) == {
        "push", "known_force", "move_target", "set_weight", "switch", "start_wbmc", "hold"
    }  # fmt: skip


def test_model_info_injected() -> None:
    info = ModelInfo(keyframes=("crouch",), joints=("A", "B"), bodies=("Body",), sites=("tip",))
    scene = parse_scene(
        {"name": "x", "keyframe": "crouch", "duration": 1, "wbmc_joints": ["B"]}, model_info=info
    )
    assert scene.wbmc_joints == ("B",) and list(scene.end_effectors) == []
    with pytest.raises(SceneError, match="keyframe"):
        parse_scene({"name": "x", "keyframe": "stand", "duration": 1}, model_info=info)


def test_dict_input_with_numpy_values() -> None:
    data = tomllib.loads(FULL)
    data["end_effectors"]["r_wrist"]["target"] = np.array([0.3, -0.2, 0.8])
    data["attractors"]["mom_j"]["gain"] = np.float64(5.0)
    data["effort_limit"] = np.int64(30)
    scene = parse_scene(data)
    assert scene.end_effectors["r_wrist"].params["target"] == (0.3, -0.2, 0.8)
    assert scene.effort_limit == 30.0


def test_message_format() -> None:
    with pytest.raises(SceneError) as info:
        parse_scene_text(BASE + "[attractors.min_eff]\ngain = nan\n", "scenes/x.toml")
    err = info.value
    assert str(err) == (
        "scenes/x.toml: attractors.min_eff.gain: must be a finite number >= 0, got nan; "
        "allowed: [0, inf)"
    )
    assert (err.source, err.field) == ("scenes/x.toml", "attractors.min_eff.gain")
    assert isinstance(err, ValueError)
    assert format_path(("events", 2, "force", 0)) == "events[2].force[0]"
    assert format_path(("attractors", "a b")) == 'attractors."a b"'
    assert format_path(()) == "(top level)"


def test_resolve_scene_and_missing_file(tmp_path: Path) -> None:
    assert resolve_scene("reach") == SCENES_DIR / "reach.toml"
    with pytest.raises(SceneError, match="no such scene"):
        resolve_scene("no_such_scene")
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "missing.toml")
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'name = "caf\xe9"\n')
    with pytest.raises(SceneError, match="TOML syntax error"):
        load_scene(bad)


def test_scene_module_imports_no_ui() -> None:
    code = "import sys, wbmc.scene; assert not {'viser', 'rerun'} & set(sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


# --------------------------------------------------------------------------------------
# Malformed input: SceneError naming the file and the field
# --------------------------------------------------------------------------------------

AT = "[attractors.min_eff]\n"
JL = "[attractors.jlim]\n"
RW = "[end_effectors.r_wrist]\n"
PUSH = '[[events]]\ntype = "push"\nt = 1.0\nbody = "DWYTorso"\nduration = 0.1\n'

MALFORMED: list[tuple[str, str, str | None, str]] = [
    # (id, the file's text, the field named (None: syntax error), a word of the message)
    ("toml_syntax", BASE + "gc_method = = 3\n", None, "TOML syntax error"),
    ("toml_duplicate_key", BASE + 'name = "u"\n', None, "TOML syntax error"),
    ("unknown_top_key", BASE + "colour = 1\n", "colour", "unknown key"),
    ("unknown_attractor", BASE + "[attractors.foo]\n", "attractors.foo", "min_eff"),
    ("unknown_param", BASE + AT + "gian = 0.1\n", "attractors.min_eff.gian", '"gain"'),
    ("unknown_hold_key", BASE + "[hold]\nki = 1\n", "hold.ki", '"kp"'),
    ("unknown_ee_key", BASE + RW + "pos = [0, 0, 0]\n", "end_effectors.r_wrist.pos", "target"),
    ("weight_string", BASE + AT + 'weight = "1"\n', "attractors.min_eff.weight", "got '1'"),
    ("weight_nan", BASE + AT + "weight = nan\n", "attractors.min_eff.weight", "got nan"),
    ("gain_inf", BASE + "[attractors.mom_j]\ngain = inf\n", "attractors.mom_j.gain", "inf"),
    ("gain_negative", BASE + AT + "gain = -0.1\n", "attractors.min_eff.gain", ">= 0"),
    ("gain_huge_int", BASE + AT + "gain = 1" + "0" * 400 + "\n", "attractors.min_eff.gain", "int"),
    ("weight_bool", BASE + AT + "weight = true\n", "attractors.min_eff.weight", "got True"),
    ("enabled_number", BASE + AT + "enabled = 1\n", "attractors.min_eff.enabled", "boolean"),
    ("duration_negative", BASE.replace("5.0", "-1.0"), "duration", "> 0"),
    ("duration_zero", BASE.replace("5.0", "0"), "duration", "> 0"),
    ("duration_string", BASE.replace("5.0", '"5"'), "duration", "finite number"),
    ("duration_missing", 'name = "t"\nkeyframe = "stand"\n', "duration", "missing"),
    ("name_missing", 'keyframe = "stand"\nduration = 1\n', "name", "missing"),
    ("name_empty", BASE.replace('"t"', '""'), "name", "non-empty"),
    ("keyframe_unknown", BASE.replace('"stand"', '"crouch"'), "keyframe", "bent_knees"),
    ("wbmc_start_late", BASE + "wbmc_start = 9.0\n", "wbmc_start", "[0, 5]"),
    ("wbmc_joints_word", BASE + 'wbmc_joints = "some"\n', "wbmc_joints", '"all"'),
    ("wbmc_joints_empty", BASE + "wbmc_joints = []\n", "wbmc_joints", "non-empty"),
    (
        "wbmc_joints_unknown",
        BASE + 'wbmc_joints = ["WaistSag", "Neck"]\n',
        "wbmc_joints[1]",
        "unknown joint",
    ),
    ("effort_limit_zero", BASE + "effort_limit = 0\n", "effort_limit", "> 0"),
    ("gc_method_unknown", BASE + 'gc_method = "eq4"\n', "gc_method", '"eq3"'),
    ("reading_unknown", BASE + AT + 'reading = "fast"\n', "attractors.min_eff.reading", "gradient"),
    ("hold_kp_negative", BASE + "[hold]\nkp = -1\n", "hold.kp", ">= 0"),
    ("margin_too_big", BASE + JL + "margin = 0.7\n", "attractors.jlim.margin", "[0, 0.5]"),
    (
        "margins_too_big",
        BASE + JL + "margins = { RKneeSag = 0.7 }\n",
        "attractors.jlim.margins.RKneeSag",
        "[0, 0.5]",
    ),
    (
        "margins_unknown_joint",
        BASE + JL + "margins = { RKnee = 0.1 }\n",
        "attractors.jlim.margins.RKnee",
        "unknown joint",
    ),
    (
        "joint_weights_not_table",
        BASE + AT + "joint_weights = 2\n",
        "attractors.min_eff.joint_weights",
        "table",
    ),
    (
        "eps_zero",
        BASE + "[attractors.lin_mom_com]\neps = 0\n",
        "attractors.lin_mom_com.eps",
        "> 0",
    ),
    ("attractor_not_table", BASE + "attractors = { min_eff = 3 }\n", "attractors.min_eff", "table"),
    ("unknown_site", BASE + "[end_effectors.r_hand]\n", "end_effectors.r_hand", "r_wrist"),
    ("sole_not_an_ee", BASE + "[end_effectors.l_sole]\n", "end_effectors.l_sole", "unknown site"),
    (
        "vector_short",
        BASE + RW + "target = [0.1, 0.2]\n",
        "end_effectors.r_wrist.target",
        "3 finite numbers",
    ),
    (
        "vector_long",
        BASE + RW + "target = [0.1, 0.2, 0.3, 0.4]\n",
        "end_effectors.r_wrist.target",
        "3 finite numbers",
    ),
    (
        "vector_item_string",
        BASE + RW + 'target = [0.1, "a", 0.3]\n',
        "end_effectors.r_wrist.target[1]",
        "finite number",
    ),
    (
        "vector_item_nan",
        BASE + RW + "force = [0, 0, nan]\n",
        "end_effectors.r_wrist.force[2]",
        "nan",
    ),
    ("vector_bool", BASE + PUSH + "force = [true, 0, 0]\n", "events[0].force[0]", "True"),
    ("mode_unknown", BASE + RW + 'mode = "both"\n', "end_effectors.r_wrist.mode", '"force"'),
    ("events_not_list", BASE + "events = 3\n", "events", "list"),
    (
        "event_t_beyond",
        BASE + PUSH.replace("1.0", "7.0") + "force = [1, 0, 0]\n",
        "events[0].t",
        "before the end",
    ),
    (
        "event_t_at_end",
        BASE + PUSH.replace("1.0", "5.0") + "force = [1, 0, 0]\n",
        "events[0].t",
        "5",
    ),
    (
        "event_t_negative",
        BASE + PUSH.replace("1.0", "-1") + "force = [1, 0, 0]\n",
        "events[0].t",
        "0",
    ),
    ("event_type_unknown", BASE + '[[events]]\ntype = "kick"\nt = 1\n', "events[0].type", "push"),
    ("event_type_missing", BASE + "[[events]]\nt = 1\n", "events[0].type", "missing"),
    ("event_field_missing", BASE + PUSH, "events[0].force", "missing"),
    (
        "event_unknown_key",
        BASE + PUSH + "force = [1, 0, 0]\npoint = [0, 0, 0]\n",
        "events[0].point",
        "body",
    ),
    (
        "event_unknown_body",
        BASE + PUSH.replace("DWYTorso", "Head") + "force = [1, 0, 0]\n",
        "events[0].body",
        "unknown body",
    ),
    (
        "event_duration_zero",
        BASE + PUSH.replace("0.1", "0") + "force = [1, 0, 0]\n",
        "events[0].duration",
        "> 0",
    ),
    (
        "move_target_unknown_site",
        BASE + '[[events]]\ntype = "move_target"\nt = 1\nsite = "nose"\ntarget = [0, 0, 1]\n',
        "events[0].site",
        "end-effector site",
    ),
    (
        "set_weight_unknown_attractor",
        BASE + '[[events]]\ntype = "set_weight"\nt = 1\nattractor = "foo"\nweight = 1\n',
        "events[0].attractor",
        "ee_r_wrist",
    ),
    (
        "set_weight_negative",
        BASE + '[[events]]\ntype = "set_weight"\nt = 1\nattractor = "mom_j"\nweight = -1\n',
        "events[0].weight",
        ">= 0",
    ),
    (
        "switch_enabled_int",
        BASE + '[[events]]\ntype = "switch"\nt = 1\nattractor = "mom_j"\nenabled = 1\n',
        "events[0].enabled",
        "boolean",
    ),
    (
        "start_wbmc_extra_key",
        BASE + '[[events]]\ntype = "start_wbmc"\nt = 1\njoints = ["WaistSag"]\n',
        "events[0].joints",
        "unknown key",
    ),
    (
        "hold_duplicate_joint",
        BASE
        + '[[events]]\ntype = "hold"\nt = 1\njoints = ["WaistSag", "WaistSag"]\nduration = 1\n',
        "events[0].joints[1]",
        "duplicate",
    ),
    (
        "hold_unknown_joint",
        BASE + '[[events]]\ntype = "hold"\nt = 1\njoints = ["Neck"]\nduration = 1\n',
        "events[0].joints[0]",
        "unknown joint",
    ),
]


@pytest.mark.parametrize(
    ("text", "field", "word"), [c[1:] for c in MALFORMED], ids=[c[0] for c in MALFORMED]
)
def test_malformed(tmp_path: Path, text: str, field: str | None, word: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    err, msg = info.value, str(info.value)
    assert msg.startswith(f"{path}: "), msg
    assert err.field == field, msg
    if field is not None:
        assert msg.startswith(f"{path}: {field}: "), msg
        assert "; allowed: " in msg, msg
    assert word in msg, msg


def test_second_error_is_not_masked_by_the_first_key_order(tmp_path: Path) -> None:
    """Fields are checked in a fixed order, whatever the file's order."""
    text = BASE + "[attractors.jlim]\nmargin = 0.9\n[hold]\nkp = -1\n"
    with pytest.raises(SceneError) as info:
        load_scene(write(tmp_path, text))
    assert info.value.field == "hold.kp"


def test_non_table_top_level() -> None:
    for data in (None, [], "x", 3):
        with pytest.raises(SceneError, match=r"^<scene>: \(top level\): must be a table"):
            parse_scene(data)
    with pytest.raises(SceneError, match=r"keys must be strings"):
        parse_scene({1: 2})


# --------------------------------------------------------------------------------------
# Fuzz: nothing escapes but SceneError
# --------------------------------------------------------------------------------------

FULL_DICT = tomllib.loads(FULL)
DELETE = object()  # a patch value that removes the key


def _vocab() -> list[str]:
    words = set(FULL_DICT) | set(ATTRACTOR_KINDS) | set(END_EFFECTOR_PARAMS) | set(EVENT_TYPES)
    for params in ATTRACTOR_PARAMS.values():
        words |= set(params)
    words |= {"enabled", "weight", "kp", "kd", "type", "t", "body", "site", "attractor"}
    words |= {"joints", "target", "duration", "l_wrist", "r_wrist", "torso", "l_sole", "RKneeSag"}
    return sorted(words)


VOCAB = _vocab()
STRINGS = [*VOCAB, "all", "stand", "bent_knees", "DWYTorso", "WaistSag", "ee_r_wrist", "eq2"]
KEYS = st.sampled_from(VOCAB) | st.text(max_size=6)
LEAVES = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.just(2**1100)
    | st.floats()
    | st.text(max_size=8)
    | st.sampled_from(STRINGS)
    | st.just(DELETE)
)
VALUES = st.recursive(
    LEAVES, lambda c: st.lists(c, max_size=4) | st.dictionaries(KEYS, c, max_size=4), max_leaves=12
)
PATCH = st.recursive(
    st.dictionaries(KEYS, VALUES, max_size=3),
    lambda c: st.dictionaries(KEYS, c, max_size=3),
    max_leaves=6,
)


def merge(base: Any, patch: Any) -> Any:
    """``patch`` deep-merged into a copy of ``base`` (tables merge, DELETE removes a key)."""
    if not isinstance(base, dict) or not isinstance(patch, dict):
        return copy.deepcopy(patch)
    out = copy.deepcopy(base)
    for key, value in patch.items():
        if value is DELETE:
            out.pop(key, None)
        elif key in out:
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def check_outcome(run: Any, source: str, dict_input: bool) -> None:
    try:
        scene = run()
    except SceneError as err:
        msg = str(err)
        assert msg.startswith(f"{source}: "), msg
        if dict_input or err.field is not None:
            assert err.field, msg
            assert msg.startswith(f"{source}: {err.field}: "), msg
        else:
            assert msg.startswith(f"{source}: TOML syntax error: "), msg
    else:
        assert isinstance(scene, Scene)
        attractors = scene.build_attractors()
        assert [a.name for a in attractors][: len(ORDER)] == list(ORDER)


FUZZ = settings(
    max_examples=200,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)


@FUZZ
@given(patch=PATCH, event_patches=st.lists(PATCH, max_size=3))
def test_fuzz_dict(patch: dict[str, Any], event_patches: list[dict[str, Any]]) -> None:
    data = merge(FULL_DICT, patch)
    if isinstance(data.get("events"), list):
        events = data["events"]
        for i, ep in enumerate(event_patches[: len(events)]):
            events[i] = merge(events[i], ep)
    check_outcome(lambda: parse_scene(data, "fuzz.toml"), "fuzz.toml", dict_input=True)


@FUZZ
@given(value=VALUES)
def test_fuzz_any_value(value: Any) -> None:
    check_outcome(lambda: parse_scene(value, "fuzz.toml"), "fuzz.toml", dict_input=True)


@FUZZ
@given(
    text=st.text(max_size=200)
    | st.builds(
        lambda a, b, ins: FULL[: min(a, b)] + ins + FULL[max(a, b) :],
        st.integers(0, len(FULL)),
        st.integers(0, len(FULL)),
        st.text(max_size=20) | st.sampled_from(["=", "[", "]", '"', "nan", "true", "\n", "-1"]),
    )
)
def test_fuzz_text(text: str) -> None:
    check_outcome(lambda: parse_scene_text(text, "fuzz.toml"), "fuzz.toml", dict_input=False)


def test_pd_joints() -> None:
    waist = load_scene(SCENES_DIR / "waist_push.toml")
    assert len(waist.pd_joints) == 21 and "WaistSag" not in waist.pd_joints
    assert load_scene(SCENES_DIR / "stand.toml").pd_joints == ()


# ---------------------------------------------------------------- the third reliability round
def _wbmc_run(scene: str, out: Path) -> subprocess.Popen[str]:
    """``wbmc run SCENE`` started in a real process, its address space capped at 4 GiB
    (reading /dev/zero to the end, as before, dies there instead of taking the machine)."""
    import resource

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))

    return subprocess.Popen(
        [sys.executable, "-m", "wbmc.app.cli", "run", scene, "--out", str(out), "--quiet"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=cap,
    )  # fmt: skip


def test_wbmc_run_refuses_what_is_not_a_regular_file(tmp_path: Path) -> None:
    """/dev/zero, a FIFO (no writer: an open that waited would hang), a directory: exit 2 at
    once, the message naming the file and what it is, no traceback."""
    import os

    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    cases = (("/dev/zero", "a character device"), (str(fifo), "a FIFO"),
             (str(folder), "a directory"))  # fmt: skip
    procs = [_wbmc_run(path, tmp_path / "out") for path, _ in cases]  # the three at once
    try:
        for (path, what), proc in zip(cases, procs, strict=True):
            _, stderr = proc.communicate(timeout=120)
            assert proc.returncode == 2, (path, stderr)
            assert f"{path}: is {what}" in stderr and "Traceback" not in stderr
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=30)


def test_scene_files_are_read_with_a_size_cap(tmp_path: Path) -> None:
    from wbmc.scene import SCENE_FILE_MAX_BYTES

    big = tmp_path / "big.toml"
    big.write_text(FULL + "#" * SCENE_FILE_MAX_BYTES)
    size = big.stat().st_size
    with pytest.raises(SceneError) as err:
        load_scene(big)
    assert (
        str(err.value) == f"{big}: {size} bytes; a scene file must be at most 1048576 bytes (1 MiB)"
    )
    ok = tmp_path / "ok.toml"
    ok.write_text(FULL + "#" * (SCENE_FILE_MAX_BYTES - len(FULL.encode()) - 1) + "\n")
    assert ok.stat().st_size == SCENE_FILE_MAX_BYTES
    assert load_scene(ok).name == parse_scene_text(FULL).name  # exactly the cap: read


def test_the_users_own_scene_may_name_any_model_a_browsers_only_the_offered(
    tmp_path: Path,
) -> None:
    """The trust parameter: a scene file of the user's (the default) runs a copy of
    one_link.xml next to it; the same text from a browser (``ModelPolicy.offered()``) is
    refused, listing the repository's models by their repository names."""
    import shutil

    from wbmc.scene import ModelPolicy

    shutil.copy(REPO / "assets" / "one_link" / "one_link.xml", tmp_path / "arm.xml")
    text = (SCENES_DIR / "one_link.toml").read_text()
    text = text.replace("assets/one_link/one_link.xml", "arm.xml")
    (tmp_path / "mine.toml").write_text(text)
    assert load_scene(tmp_path / "mine.toml").model == (tmp_path / "arm.xml").resolve()
    with pytest.raises(SceneError) as err:
        parse_scene_text(text, "upload", models=ModelPolicy.offered())
    assert err.value.field == "model" and str(tmp_path) not in str(err.value)
    listed = err.value.allowed.split(", ")  # the robots, and the project's test models
    assert listed == sorted(listed) and all(m.startswith("assets/") for m in listed)
    for m in ("coman", "one_link", "quadruped", "two_link"):
        assert f"assets/{m}/{m}.xml" in listed
    assert "assets/test_models/arm3_gear.xml" in listed
    offered = parse_scene_text(text.replace("arm.xml", "assets/one_link/one_link.xml"),
                               "upload", models=ModelPolicy.offered())  # fmt: skip
    assert offered.model == REPO / "assets" / "one_link" / "one_link.xml"


def test_a_symlink_out_of_the_offered_folders_is_not_offered(tmp_path: Path) -> None:
    """A link inside a --model-dir to a model outside it is resolved, and refused."""
    import shutil

    from wbmc.scene import ModelPolicy

    outside, folder = tmp_path / "outside", tmp_path / "models"
    outside.mkdir()
    folder.mkdir()
    shutil.copy(REPO / "assets" / "one_link" / "one_link.xml", outside / "arm.xml")
    (folder / "arm.xml").symlink_to(outside / "arm.xml")
    text = (SCENES_DIR / "one_link.toml").read_text()
    text = text.replace("assets/one_link/one_link.xml", "arm.xml")
    with pytest.raises(SceneError, match="is not one of the models this server offers"):
        parse_scene_text(text, "upload", models=ModelPolicy.offered([folder]))
    shutil.copy(outside / "arm.xml", folder / "real.xml")
    scene = parse_scene_text(text.replace("arm.xml", "real.xml"), "upload",
                             models=ModelPolicy.offered([folder]))  # fmt: skip
    assert scene.model == (folder / "real.xml").resolve()
