"""One validation engine (wbmc/validation.py) decides what a number, vector, choice,
flag or joint table may be and writes the message; the scene loader, ``Attractor.validate`` /
``update``, the playground's checks and ``wbmc tune``'s spec all give the same one. Atomic
``Attractor.update``, the per-site attractor name, and scene events discovered like attractors.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
import pytest
from wbmc.app.playground.commands import Commands, Notices, gui_problem, gui_refusal, in_range
from wbmc.app.tune.spec import SpecError, parse_spec

from wbmc.attractors import (
    AngularMomentum,
    EndEffector,
    JointLimits,
    JointMomentum,
    LinearMomentum,
    MinEffort,
    site_attractor_name,
)
from wbmc.attractors.base import assignments
from wbmc.loop import Ticket, attractor_views
from wbmc.scene import SceneError, parse_scene_text, simulation_from_scene
from wbmc.scene.events import EVENT_TYPES, SceneEvent, event_types, registered
from wbmc.scene.schema import name_of
from wbmc.validation import (
    Choice,
    Flag,
    JointTable,
    Number,
    Text,
    ValidationError,
    Vector,
)

REPO = Path(__file__).resolve().parent.parent
BASE = 'name = "t"\nkeyframe = "stand"\nduration = 5.0\n'
NAN, INF = float("nan"), float("inf")


def refused(rule: Any, value: Any, path: tuple = ("f",)) -> ValidationError:
    with pytest.raises(ValidationError) as info:
        rule.check(value, path)
    return info.value


# --------------------------------------------------------------------------------------
# Number
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("rule", "inside", "outside"),
    [
        (Number(0.0, 10.0), [0.0, 10.0, 5, 1e-300], [-1e-12, 10.000001, -1, 11]),
        (Number(0.0, 10.0, lo_open=True), [1e-300, 10.0], [0.0, -0.0, 10.5]),
        (Number(0.0, 10.0, hi_open=True), [0.0, 9.999999], [10.0, -1e-9]),
        (Number(0.0), [0.0, 1e300], [-1e-300]),
        (Number(hi=1.0, hi_open=True), [-1e300, 0.999], [1.0, 2.0]),
        (Number(), [-1e300, 0.0, 1e300, np.float64(2.5), np.int64(3)], []),
    ],
)
def test_number_bounds_open_and_closed(rule: Number, inside: list, outside: list) -> None:
    for x in inside:
        got = rule.check(x)
        assert isinstance(got, float) and got == float(x), x
    for x in outside:
        refused(rule, x)


@pytest.mark.parametrize(
    "bad", [NAN, INF, -INF, True, False, np.bool_(True), "1", None, [1.0], np.array([1.0]), {}]
)
def test_number_refuses_non_finite_bool_and_wrong_types(bad: Any) -> None:
    err = refused(Number(), bad)
    assert err.problem.startswith("must be a finite number, got ")


def test_number_huge_int_is_refused_with_a_short_message() -> None:
    err = refused(Number(0.0), 10**400)
    assert "<1329-bit integer>" in err.problem and len(str(err)) < 200


def test_integer_rule() -> None:
    rule = Number(1, 20, integer=True)
    assert rule.check(1) == 1 and isinstance(rule.check(20), int)
    for bad in (0, 21, 2.0, True, NAN, "3"):
        err = refused(rule, bad)
        assert err.problem.startswith("must be an integer in [1, 20], got ")
    assert str(refused(Number(0, integer=True), -1, ("seed",))) == (
        "seed: must be an integer >= 0, got -1; allowed: [0, inf)"
    )


@pytest.mark.parametrize(
    ("rule", "requirement", "interval"),
    [
        (Number(0.0, 10.0, unit="1/s"), "must be a finite number in [0, 10]", "[0, 10] 1/s"),
        (Number(0.0, 5.0, lo_open=True, unit="s"), "must be a finite number > 0 and <= 5",
         "(0, 5] s"),
        (Number(0.0, 1.0, hi_open=True), "must be a finite number >= 0 and < 1", "[0, 1)"),
        (Number(0.0), "must be a finite number >= 0", "[0, inf)"),
        (Number(0.0, lo_open=True, unit="N m"), "must be a finite number > 0", "(0, inf) N m"),
        (Number(hi=3.0), "must be a finite number <= 3", "(-inf, 3]"),
        (Number(), "must be a finite number", "(-inf, inf)"),
    ],
)  # fmt: skip
def test_number_message_names_the_field_the_value_and_the_range(
    rule: Number, requirement: str, interval: str
) -> None:
    err = refused(rule, NAN, ("attractors", "probe", "gain"))
    assert err.path == ("attractors", "probe", "gain") and err.field == "attractors.probe.gain"
    assert err.allowed == interval
    assert str(err) == f"attractors.probe.gain: {requirement}, got nan; allowed: {interval}"


# --------------------------------------------------------------------------------------
# Vector, Choice, Flag, Text, JointTable
# --------------------------------------------------------------------------------------


def test_vector_accepts_three_finite_numbers_as_a_tuple() -> None:
    rule = Vector(3, unit="m")
    for value in ([0, 1.5, -2], (0.0, 1.5, -2.0), np.array([0.0, 1.5, -2.0])):
        got = rule.check(value)
        assert got == (0.0, 1.5, -2.0) and all(type(x) is float for x in got)


@pytest.mark.parametrize(
    ("value", "path", "word"),
    [
        ([0.1, 0.2], ("target",), "must be a list of 3 finite numbers"),
        ([0.1, 0.2, 0.3, 0.4], ("target",), "must be a list of 3 finite numbers"),
        (np.zeros((3, 1)), ("target",), "must be a list of 3 finite numbers"),
        ("abc", ("target",), "must be a list of 3 finite numbers"),
        (5.0, ("target",), "must be a list of 3 finite numbers"),
        ([0.1, "a", 0.3], ("target", 1), "must be a finite number, got 'a'"),
        ([0.0, 0.0, NAN], ("target", 2), "must be a finite number, got nan"),
        ([INF, 0.0, 0.0], ("target", 0), "must be a finite number, got inf"),
        ([True, 0.0, 0.0], ("target", 0), "must be a finite number, got True"),
    ],
)
def test_vector_refuses_wrong_length_type_and_non_finite(
    value: Any, path: tuple, word: str
) -> None:
    err = refused(Vector(3, unit="m"), value, ("target",))
    assert err.path == path and err.problem.startswith(word), err
    assert err.allowed == "[x, y, z] of finite numbers, world frame [m]"


def test_vector_component_bounds() -> None:
    rule = Vector.of(Number(-5.0, 5.0, unit="N"))
    assert rule.check([-5, 5, 0]) == (-5.0, 5.0, 0.0)
    err = refused(rule, [0.0, 5.001, 0.0], ("force",))
    assert str(err) == "force[1]: must be a finite number in [-5, 5], got 5.001; allowed: [-5, 5] N"
    short = refused(rule, [0.0], ("force",))
    assert short.allowed == "[x, y, z] of finite numbers, each in [-5, 5], world frame [N]"


def test_choice_flag_and_text() -> None:
    choice = Choice(("eq2", "eq3", "kkt"))
    assert choice.check("kkt") == "kkt"
    for bad in ("eq4", 3, None, ["eq2"]):
        err = refused(choice, bad, ("gc_method",))
        assert err.field == "gc_method" and err.allowed == '"eq2", "eq3", "kkt"'
    assert str(refused(choice, "eq4", ("gc_method",))) == (
        'gc_method: must be one of the choices, got \'eq4\'; allowed: "eq2", "eq3", "kkt"'
    )
    assert Flag().check(True) is True and Flag().check(np.bool_(False)) is False
    for bad in (1, 0, "true", None):
        assert refused(Flag(), bad).allowed == "true, false"
    assert Text().check("") == "" and Text(allow_empty=False).check(" x") == " x"
    for bad in ("  ", 3):
        assert "non-empty string" in str(refused(Text(allow_empty=False), bad))


def test_joint_table() -> None:
    rule = JointTable(Number(0.0, 0.5), joints=("LKneeSag", "RKneeSag"))
    assert rule.check({"RKneeSag": 0.5, "LKneeSag": 0}) == {"RKneeSag": 0.5, "LKneeSag": 0.0}
    err = refused(rule, {"RKneeSag": 0.7}, ("attractors", "jlim", "margins"))
    assert str(err) == (
        "attractors.jlim.margins.RKneeSag: must be a finite number in [0, 0.5], got 0.7; "
        "allowed: [0, 0.5]"
    )
    err = refused(rule, {"RKnee": 0.1}, ("margins",))
    assert err.field == "margins.RKnee" and "unknown joint" in err.problem
    assert '"RKneeSag"' in err.allowed
    assert "joints must be strings" in refused(rule, {1: 0.1}).problem
    assert "must be a table" in refused(rule, 2).problem
    assert JointTable(Number(0.0)).check({"any name": 3}) == {"any name": 3.0}  # no model


# --------------------------------------------------------------------------------------
# An attractor field's rule comes from its metadata
# --------------------------------------------------------------------------------------


def params(cls: type) -> dict:
    return {p.name: p for p in cls.params()}


def test_rules_are_derived_from_field_metadata() -> None:
    assert params(JointMomentum)["gain"].rule == Number(0.0, None, unit="1/s")
    assert params(JointMomentum)["weight"].rule == Number(0.0)
    assert params(JointMomentum)["enabled"].rule == Flag()
    assert params(LinearMomentum)["eps"].rule == Number(0.0, lo_open=True, unit="kg m/s")
    assert params(LinearMomentum)["v_ref"].rule == Vector(3, unit="m/s")
    assert params(JointLimits)["margin"].rule == Number(0.0, 0.5)
    assert params(JointLimits)["margins"].rule == JointTable(Number(0.0, 0.5))
    assert params(MinEffort)["reading"].rule == Choice(
        ("gradient", "effort_direction", "sign_effort")
    )
    assert params(EndEffector)["target"].rule == Vector(3, unit="m")


# --------------------------------------------------------------------------------------
# The four users give the same message
# --------------------------------------------------------------------------------------

SAME = [
    # (attractor, field, bad value, a [[vary]] table with it, the message after the field)
    (
        "mom_j", "gain", -1.0, {"lo": -1.0, "hi": 3.0},
        "must be a finite number >= 0, got -1.0; allowed: [0, inf) 1/s",
    ),
    (
        "jlim", "margin", 0.9, {"lo": 0.1, "hi": 0.9},
        "must be a finite number in [0, 0.5], got 0.9; allowed: [0, 0.5]",
    ),
    (
        "min_eff", "weight", -0.5, {"lo": -0.5, "hi": 2.0, "log": False},
        "must be a finite number >= 0, got -0.5; allowed: [0, inf)",
    ),
]  # fmt: skip


@pytest.mark.parametrize(("name", "field", "bad", "vary", "detail"), SAME)
def test_the_four_users_give_the_same_message(
    name: str, field: str, bad: float, vary: dict, detail: str
) -> None:
    expected = f"{name}.{field}: {detail}"
    sim = simulation_from_scene(REPO / "scenes" / "stand.toml")
    attractor = sim.attractor(name)
    p = params(type(attractor))[field]

    # 1. the scene loader
    with pytest.raises(SceneError) as scene_err:
        parse_scene_text(BASE + f"[attractors.{name}]\n{field} = {bad!r}\n", "x.toml")
    assert str(scene_err.value) == f"x.toml: attractors.{expected}"

    # 2. Attractor.update (refused, nothing changes) and Attractor.validate
    with pytest.raises(ValidationError) as update_err:
        attractor.update(**{field: bad})
    assert str(update_err.value) == expected
    object.__setattr__(attractor, field, bad)  # set from code, past the checks
    with pytest.raises(ValueError) as validate_err:
        attractor.validate()
    assert str(validate_err.value) == expected

    # 3. the playground's check of a control's value (a log slider sends log10 of the value:
    # it cannot send a negative one, the check is of 10 ** raw)
    if p.log:
        assert gui_refusal(name, p, math.log10(1e-6)) is not None
    else:
        assert gui_refusal(name, p, bad) == expected
        assert gui_problem(p, bad) == detail

    # 4. wbmc tune's spec: a [[vary]] range outside the field's range
    spec = {
        "name": "t", "scene": "stand", "objective": {"fell": -1.0},
        "vary": [{"field": f"{name}.{field}", **vary}],
    }  # fmt: skip
    key = "lo" if vary["lo"] == bad else "hi"
    with pytest.raises(SpecError) as spec_err:
        parse_spec(spec, "spec.toml")
    assert str(spec_err.value) == (
        f"spec.toml: vary[0].{key}: outside the range of {name}.{field}: {detail}"
    )


def test_the_gui_refuses_what_its_control_does_not_offer() -> None:
    """Allowed by the field, beyond the slider: the slider's range is the message."""
    gain = params(JointMomentum)["gain"]  # lo = 0, unbounded; slider [0, 50]
    assert gui_problem(gain, 20.0) is None
    assert gui_refusal("mom_j", gain, 60.0) == (
        "mom_j.gain: must be a finite number in [0, 50], got 60.0; allowed: [0, 50] 1/s"
    )
    weight = params(JointMomentum)["weight"]  # log slider: the raw value is log10(weight)
    assert gui_problem(weight, 0.5) is None
    assert "got 1e-05; allowed: [0.001, 10]" in gui_problem(weight, -5.0)
    assert gui_problem(weight, 400.0).startswith("must be a finite number >= 0, got inf")
    l_ref = params(AngularMomentum)["l_ref"]  # slider [-5, 5] per component
    assert gui_problem(l_ref, (0.0, 50.0, 0.0)).startswith("[1]: must be a finite number in")
    assert gui_problem(l_ref, (NAN, 0.0, 0.0)).startswith("[0]: must be a finite number, got")
    reading = params(MinEffort)["reading"]
    assert "must be one of the choices, got 'bogus'" in gui_problem(reading, "bogus")
    assert in_range(5.0, 0.0, 2.0) == "must be a finite number in [0, 2], got 5.0; allowed: [0, 2]"
    assert in_range(1.0, 0.0, 2.0) is None and in_range("1", 0.0, 2.0) is not None


# --------------------------------------------------------------------------------------
# Typed, atomic updates
# --------------------------------------------------------------------------------------


def test_update_with_a_bad_field_changes_nothing() -> None:
    a = JointMomentum(gain=2.0, weight=1.5)
    version, epoch = a.version, assignments()
    with pytest.raises(ValidationError) as info:
        a.update(gain=5.0, weight=-1.0)
    assert info.value.field == "mom_j.weight" and "got -1.0" in str(info.value)
    with pytest.raises(ValidationError) as info:
        a.update(gain=5.0, gian=1.0)
    assert str(info.value) == 'mom_j.gian: unknown field; allowed: "weight", "enabled", "gain"'
    assert (a.gain, a.weight) == (2.0, 1.5)
    assert a.version == version and assignments() == epoch  # nothing for the compiled tick


def test_a_good_update_assigns_all_and_bumps_the_version_once() -> None:
    a = JointMomentum()
    version, epoch = a.version, assignments()
    a.update(gain=5, weight=2.0, enabled=False)
    assert (a.gain, a.weight, a.enabled) == (5.0, 2.0, False) and type(a.gain) is float
    assert a.version == version + 1 and assignments() == epoch + 1
    a.update()  # nothing asked: nothing changes
    assert a.version == version + 1

    ee = EndEffector(site="r_wrist")
    ee.update(target=(0.4, -0.2, 0.8), mode="force")
    assert isinstance(ee.target, np.ndarray) and ee.target.dtype == float
    np.testing.assert_array_equal(ee.target, [0.4, -0.2, 0.8])
    with pytest.raises(ValueError, match="read-only"):
        ee.target[0] = 1.0
    with pytest.raises(ValidationError, match=r"ee_r_wrist\.target\[2\]: must be a finite"):
        ee.update(target=(0.0, 0.0, NAN))
    with pytest.raises(ValidationError, match="ee_r_wrist.site: unknown field"):
        ee.update(site="l_wrist")  # the site names the instance: not a parameter


class FakeLoop:
    """The loop's interface the commands use, running each request at once."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim

    def submit(self, fn: Any, wait: bool = False, robots: str = "edited") -> Any:
        out = fn(self.sim)
        if wait:
            return out
        ticket = Ticket()  # what the loop returns: the request's ticket, applied
        ticket.mark_applied(0)
        return ticket

    def snapshot(self) -> Any:
        views = attractor_views(self.sim)
        return SimpleNamespace(attractor=lambda n: next((v for v in views if v.name == n), None))


def test_the_gui_commands_update_through_the_engine() -> None:
    sim = simulation_from_scene(REPO / "scenes" / "stand.toml")
    notices = Notices()
    commands = Commands(FakeLoop(sim), notices, REPO / "scenes" / "stand.toml", REPO / "scenes")
    mom_j = sim.attractor("mom_j")
    version = mom_j.version
    assert not commands.set_attractor("mom_j", "gain", -1.0)
    assert list(notices)[-1] == (
        "Value refused: mom_j.gain: must be a finite number >= 0, got -1.0; allowed: [0, inf) 1/s"
    )
    assert not commands.set_attractor("mom_j", "gian", 1.0)
    assert "mom_j.gian: unknown field" in list(notices)[-1]
    assert mom_j.version == version
    assert commands.set_attractor("mom_j", "gain", 5.0)
    assert mom_j.gain == 5.0 and mom_j.version == version + 1

    ee = sim.attractor(site_attractor_name("l_wrist"))
    version = ee.version
    assert commands.set_target(ee.name, np.array([0.3, 0.2, 0.8]))
    assert ee.enabled and ee.version == version + 1  # target and enabled: one update
    np.testing.assert_array_equal(ee.target, [0.3, 0.2, 0.8])
    commands.release_target(ee.name)
    assert not ee.enabled and ee.version == version + 2
    assert not commands.set_target(ee.name, np.array([NAN, 0.0, 0.5]))
    assert "target[0]: must be a finite number, got nan" in list(notices)[-1]


def test_one_helper_names_the_per_site_attractors() -> None:
    assert site_attractor_name("r_wrist") == "ee_r_wrist"
    assert EndEffector(site="torso").name == site_attractor_name("torso") == "ee_torso"
    scene = parse_scene_text(BASE + "[end_effectors.torso]\n")
    assert [cfg.name for cfg in scene.end_effectors.values()] == [
        site_attractor_name(s) for s in ("l_wrist", "r_wrist", "torso")
    ]


# --------------------------------------------------------------------------------------
# Scene events are discovered like attractors
# --------------------------------------------------------------------------------------


def define_beep() -> type[SceneEvent]:
    @dataclass(frozen=True)
    class BeepEvent(SceneEvent):
        """Sets an attractor's weight to 0 (a test event)."""

        type: ClassVar[str] = "beep"
        keys: ClassVar[tuple[str, ...]] = ("attractor",)
        attractor: str

        @classmethod
        def parse(cls, ec, path, t, table):  # noqa: ANN001, ANN206
            where = (*path, "attractor")
            return cls(t=t, attractor=name_of(ec.ctx, where, table["attractor"],
                                              ec.attractor_names, "attractor"))  # fmt: skip

        def apply(self, sim) -> None:  # noqa: ANN001
            sim.attractor(self.attractor).update(weight=0.0)

    return BeepEvent


BEEP = BASE + '[[events]]\ntype = "beep"\nt = 1.0\nattractor = "mom_j"\n'


def test_an_event_class_defined_anywhere_is_read_by_the_loader() -> None:
    with pytest.raises(SceneError) as info:
        parse_scene_text(BEEP)
    assert info.value.field == "events[0].type" and '"push"' in info.value.allowed
    with registered():  # the registry is restored when the block ends
        beep = define_beep()
        assert event_types()["beep"] is beep
        scene = parse_scene_text(BEEP)
        (event,) = scene.events
        assert isinstance(event, beep) and (event.t, event.attractor) == (1.0, "mom_j")
        with pytest.raises(SceneError) as info:
            parse_scene_text(BEEP.replace('"mom_j"', '"nobody"'))
        assert info.value.field == "events[0].attractor"
        with pytest.raises(TypeError, match="already"):

            @dataclass(frozen=True)
            class Other(SceneEvent):
                type: ClassVar[str] = "push"

    assert "beep" not in EVENT_TYPES and "push" in EVENT_TYPES


def test_the_built_in_event_types_come_in_their_order() -> None:
    assert list(event_types()) == [
        "push", "known_force", "move_target", "set_weight", "switch", "start_wbmc", "hold"
    ]  # fmt: skip


def test_a_new_event_module_in_the_package_is_all_it_takes(tmp_path: Path) -> None:
    """A copy of the package with one new module in wbmc/scene/events/: the loader reads its
    type, with no other file edited."""
    shutil.copytree(REPO / "wbmc", tmp_path / "wbmc", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "assets").symlink_to(REPO / "assets")  # the model files, unchanged
    (tmp_path / "wbmc" / "scene" / "events" / "beep.py").write_text(
        '"""``beep``: an attractor off (a test event)."""\n\n'
        "from dataclasses import dataclass\n"
        "from typing import ClassVar\n\n"
        "from wbmc.scene.events.base import SceneEvent\n"
        "from wbmc.scene.schema import name_of\n\n\n"
        "@dataclass(frozen=True)\n"
        "class BeepEvent(SceneEvent):\n"
        '    type: ClassVar[str] = "beep"\n'
        '    keys: ClassVar[tuple[str, ...]] = ("attractor",)\n'
        "    attractor: str\n\n"
        "    @classmethod\n"
        "    def parse(cls, ec, path, t, table):\n"
        '        a = name_of(ec.ctx, (*path, "attractor"), table["attractor"],'
        ' ec.attractor_names, "attractor")\n'
        "        return cls(t=t, attractor=a)\n"
    )
    code = (
        # the editable install's import hook maps `wbmc` to the checkout: drop it, so that
        # PYTHONPATH (the copy) decides, as a plain path install would
        "import sys\n"
        "sys.meta_path[:] = [f for f in sys.meta_path"
        " if not type(f).__module__.startswith('_editable')]\n"
        "import wbmc, wbmc.scene.events as E\n"
        "from wbmc.scene import parse_scene_text\n"
        f"assert wbmc.__file__.startswith({str(tmp_path)!r}), wbmc.__file__\n"
        "assert E.event_types()['beep'] is E.BeepEvent\n"
        f"(e,) = parse_scene_text({BEEP!r}).events\n"
        "print(type(e).__name__, e.attractor)\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"},
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "BeepEvent mom_j"
