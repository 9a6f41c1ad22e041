"""The preset scenes teach by contrast with Eq. 17 (bent_knees): each claim of a preset's
header measured headless in simulated time; the ``preset`` key and :func:`list_presets`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from wbmc.measures import measures
from wbmc.scene import (
    PRESET_MAX_CHARS,
    SCENES_DIR,
    Scene,
    SceneError,
    list_presets,
    load_scene,
    parse_scene_text,
    simulation_from_scene,
)

FIVE = ("min_eff", "mom_j", "lin_mom_com", "ang_mom_com", "jlim")
PRESETS = [
    ("Eq. 17 (Sec. III)", "bent_knees"),
    ("Eq. 18 (Sec. IV)", "waist_push"),
    ("GC only", "gc_only"),
    ("MinEff alone", "mineff_alone"),
    ("no JLim", "no_jlim"),
    ("no MomJ", "no_momj"),
]
SWING = 0.005  # [rad] a reversal counts when the angle comes back by more than this


# --------------------------------------------------------------------------------------
# Running a scene, measuring it
# --------------------------------------------------------------------------------------


@dataclass
class Run:
    """One headless run: every tick's joint angles, the soles' highest point, the effort."""

    scene: Scene
    joints: tuple[str, ...]
    t: np.ndarray  # [s], after each step
    q: np.ndarray  # [rad] (steps, n)
    sole_z_max: float  # [m] the higher sole's highest point after the WBMC starts
    effort_start: float  # [N^2 m^2] when the WBMC takes over
    effort_end: float
    fell: bool
    q_lower: np.ndarray
    q_upper: np.ndarray

    def angle(self, joint: str, t0: float = 0.0, t1: float = np.inf) -> np.ndarray:
        mask = (self.t >= t0) & (self.t <= t1)
        return self.q[mask, self.joints.index(joint)]

    def at(self, joint: str, t: float) -> float:
        return float(self.q[int(np.argmin(np.abs(self.t - t))), self.joints.index(joint)])


def run_scene(scene: Scene | Path) -> Run:
    """Run a scene to its end (or a fall), in simulated time."""
    sim = simulation_from_scene(scene)
    scene = sim.scene
    assert scene is not None
    idx = sim.robot.mj_qpos_idx
    ts, qs = [], []
    sole_z = 0.0
    effort_start = float("nan")
    while sim.time < scene.duration - 1e-9:
        if np.isnan(effort_start) and sim.time >= scene.wbmc_start - 1e-9:
            effort_start = measures(sim.read_state()).effort
        if sim.step() is None:
            break
        ts.append(sim.time)
        qs.append(sim.data.qpos[idx].copy())
        if sim.time > scene.wbmc_start:
            z = max(sim.data.site("l_sole").xpos[2], sim.data.site("r_sole").xpos[2])
            sole_z = max(sole_z, float(z))
    return Run(
        scene=scene,
        joints=tuple(sim.robot.joint_names),
        t=np.array(ts),
        q=np.array(qs),
        sole_z_max=sole_z,
        effort_start=effort_start,
        effort_end=measures(sim.read_state()).effort,
        fell=sim.status.fell,
        q_lower=np.array(sim.robot.q_lower),
        q_upper=np.array(sim.robot.q_upper),
    )


def reversals(x: np.ndarray, swing: float = SWING) -> int:
    """How many times ``x`` changes direction by more than ``swing`` (the velocity's sign
    changes whose swing between successive extremes is above the threshold)."""
    count, trend, ext = 0, 0, 0
    for i in range(1, len(x)):
        if trend == 0:
            if abs(x[i] - x[0]) > swing:
                trend, ext = (1 if x[i] > x[0] else -1), i
        elif trend * (x[i] - x[ext]) > 0:
            ext = i
        elif trend * (x[ext] - x[i]) > swing:
            count, trend, ext = count + 1, -trend, i
    return count


def test_reversals_counts_swings_above_the_threshold() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    assert reversals(np.exp(-5 * t)) == 0  # monotone: none
    assert reversals(0.1 * np.sin(2 * np.pi * 3 * t)) == 6  # 3 periods: 3 maxima, 3 minima
    assert reversals(0.001 * np.sin(2 * np.pi * 3 * t)) == 0  # below the threshold


_RUNS: dict[str, Run] = {}


def run_of(name: str) -> Run:
    """The run of a shipped scene, once per test session."""
    if name not in _RUNS:
        _RUNS[name] = run_scene(SCENES_DIR / f"{name}.toml")
    return _RUNS[name]


@pytest.fixture(scope="module")
def eq17() -> Run:
    run = run_of("bent_knees")
    assert not run.fell
    return run


# --------------------------------------------------------------------------------------
# The preset key and list_presets
# --------------------------------------------------------------------------------------


def test_list_presets_labels_and_order() -> None:
    presets = list_presets()
    assert [(label, path.stem) for label, path in presets] == PRESETS
    for label, path in presets:
        assert path.parent == SCENES_DIR
        assert load_scene(path).preset == label
        assert len(label) <= PRESET_MAX_CHARS
    assert load_scene(SCENES_DIR / "stand.toml").preset is None


def test_list_presets_sorts_equations_by_number_then_file_names(tmp_path: Path) -> None:
    base = 'keyframe = "stand"\nduration = 1.0\n'
    files = {
        "a.toml": 'preset = "zeta"\n',
        "b.toml": 'preset = "Eq. 10"\n',
        "c.toml": 'preset = "Eq. 2 (Sec. I)"\n',
        "d.toml": 'preset = "alpha"\n',
        "e.toml": "",  # not a preset
    }
    for file, extra in files.items():
        (tmp_path / file).write_text(f'name = "{file[0]}"\n{extra}{base}')
    labels = [label for label, _ in list_presets(tmp_path)]
    assert labels == ["Eq. 2 (Sec. I)", "Eq. 10", "zeta", "alpha"]
    (tmp_path / "f.toml").write_text('name = "f"\npreset = 3\n' + base)  # a broken file
    assert [label for label, _ in list_presets(tmp_path)] == labels  # is no preset, no error


@pytest.mark.parametrize(
    ("value", "problem"),
    [
        ('"' + "x" * (PRESET_MAX_CHARS + 1) + '"', "at most 40 characters, got 41"),
        ('""', "must be a non-empty string"),
        ("12", "must be a non-empty string, got 12"),
        ('"two\\nlines"', "one line"),
    ],
)
def test_preset_validated_with_the_field_named(value: str, problem: str) -> None:
    text = f'name = "x"\nkeyframe = "stand"\nduration = 1.0\npreset = {value}\n'
    with pytest.raises(SceneError) as info:
        parse_scene_text(text, "scenes/x.toml")
    err = info.value
    assert err.field == "preset" and problem in err.problem
    assert str(err).startswith("scenes/x.toml: preset: ")
    assert "40 characters" in err.allowed
    ok = parse_scene_text(text.replace(f"preset = {value}", 'preset = "' + "é" * 40 + '"'))
    assert ok.preset == "é" * 40


@pytest.mark.parametrize("name", [stem for _, stem in PRESETS[2:]])
def test_new_presets_start_like_bent_knees(name: str) -> None:
    scene = load_scene(SCENES_DIR / f"{name}.toml")
    base = load_scene(SCENES_DIR / "bent_knees.toml")
    assert (scene.keyframe, scene.wbmc_start, scene.wbmc_joints) == (
        base.keyframe,
        base.wbmc_start,
        base.wbmc_joints,
    )
    assert scene.duration <= 8.0
    assert (SCENES_DIR / f"{name}.toml").read_text().startswith("# ")  # a header comment
    for kind in FIVE:  # the paper's gains kept, switched on or off
        assert scene.attractors[kind].params == base.attractors[kind].params, kind


# --------------------------------------------------------------------------------------
# GC only: no posture of its own, no damping: a tap sets it drifting
# --------------------------------------------------------------------------------------


def test_gc_only_holds_no_posture_and_drifts_after_a_tap(eq17: Run) -> None:
    scene = load_scene(SCENES_DIR / "gc_only.toml")
    assert all(not a.enabled or a.weight == 0.0 for a in scene.build_attractors())
    (tap,) = scene.events
    assert tap.t > scene.wbmc_start
    run = run_of("gc_only")
    assert not run.fell
    knee = run.angle("RKneeSag", scene.wbmc_start)
    # the WBMC's takeover changes nothing: no attractor, no posture to go to
    assert np.ptp(run.angle("RKneeSag", scene.wbmc_start, tap.t)) < 1e-3
    # the knees stay far from straight (Eq. 17 takes them to ~0.18 rad), the effort high
    assert knee.min() > 0.8 and eq17.at("RKneeSag", 5.9) < 0.2
    assert run.effort_end > run.effort_start > 10 * eq17.effort_end
    # drifts: after the tap the knee keeps moving the same way, > 0.01 rad in every second,
    # to the end (no settling); it has moved > 0.05 rad in all
    steps = [run.at("RKneeSag", t + 1.0) - run.at("RKneeSag", t) for t in (4.0, 5.0, 6.0, 6.9)]
    assert all(s < -0.01 for s in steps), steps
    assert run.at("RKneeSag", tap.t) - knee[-1] > 0.05
    end = run.q[-1] - run.q[-101]  # the last 0.1 s
    assert np.abs(end).max() / 0.1 > 0.01  # [rad/s] still moving when the scene ends


def test_the_same_tap_is_absorbed_by_the_eq17_attractors() -> None:
    scene = load_scene(SCENES_DIR / "gc_only.toml")
    for kind in FIVE:
        scene.attractors[kind].enabled = True
    run = run_scene(scene)
    assert not run.fell
    for t in (4.0, 5.0, 6.0, 6.9):
        assert abs(run.at("RKneeSag", t + 1.0) - run.at("RKneeSag", t)) < 1e-3, t
    assert run.at("RKneeSag", 7.9) < 0.2  # and it straightened the legs first


# --------------------------------------------------------------------------------------
# no MomJ: the straightening is not damped: the joints oscillate
# --------------------------------------------------------------------------------------


def test_no_momj_oscillates_where_eq17_does_not(eq17: Run) -> None:
    run = run_of("no_momj")
    assert not run.fell
    start = run.scene.wbmc_start
    counts = {}
    for joint in ("RKneeSag", "RAnkSag", "WaistSag"):
        without, with_ = run.angle(joint, start), eq17.angle(joint, start)
        counts[joint] = (reversals(without), reversals(with_))
    # (Eq. 17's one knee reversal: the slow return from JLim's small peak to its threshold,
    # where MinEff's torque has faded: the quiet rest, wbmc/attractors/min_effort.py)
    assert counts["RKneeSag"][0] >= 4 and counts["RKneeSag"][1] <= 1, counts
    assert counts["RAnkSag"][0] >= 4 and counts["RAnkSag"][1] <= 1, counts
    assert counts["WaistSag"][0] >= 4 and counts["WaistSag"][1] <= 1, counts
    # the knee overshoots and bounces back off JLim's threshold; Eq. 17's does not
    knee = run.angle("RKneeSag", start)
    first_min = int(np.argmax(np.diff(knee) > 0))  # where it first turns back up
    assert knee[first_min:].max() - knee[first_min] > 0.03
    knee17 = eq17.angle("RKneeSag", start)
    assert np.all(np.diff(knee17) < 1e-4)  # down to its rest, never back up at > 0.1 rad/s
    # and it straightens faster without the damping
    assert run.at("RKneeSag", 2.2) < eq17.at("RKneeSag", 2.2) - 0.1
    # both end at the same stance
    assert abs(run.at("RKneeSag", 5.9) - eq17.at("RKneeSag", 5.9)) < 0.005


# --------------------------------------------------------------------------------------
# no JLim: the knees run into the band next to their limit and lock straight
# --------------------------------------------------------------------------------------


def test_no_jlim_knee_runs_toward_its_limit(eq17: Run) -> None:
    run = run_of("no_jlim")
    assert not run.fell
    k = run.joints.index("RKneeSag")
    lower, upper = run.q_lower[k], run.q_upper[k]  # the model's: [-0.1745, 1.9199] rad
    margin = run.scene.attractors["jlim"].params["margin"]
    band = margin * (upper - lower)  # JLim acts within this distance of the limit
    threshold = lower + band
    start = run.scene.wbmc_start
    # with JLim the knee stops at the threshold (within 10 % of the band)
    assert eq17.angle("RKneeSag", start).min() > threshold - 0.1 * band
    # without it the knee goes more than halfway into the band, to straight (0 rad)
    knee = run.angle("RKneeSag", start)
    assert knee.min() - lower < 0.5 * band
    assert abs(knee[-1]) < 0.01
    assert run.angle("LKneeSag", start).min() - run.q_lower[run.joints.index("LKneeSag")] < (
        0.5 * band
    )
    # the effort is lower there: JLim's stop costs effort
    assert run.effort_end < eq17.effort_end


# --------------------------------------------------------------------------------------
# MinEff alone: straight legs, the effort's true minimum, large undamped swings
# --------------------------------------------------------------------------------------


def test_mineff_alone_straightens_fully_with_undamped_swings(eq17: Run) -> None:
    run = run_of("mineff_alone")
    assert not run.fell
    start = run.scene.wbmc_start
    knee = run.angle("RKneeSag", start)
    # the legs straighten fully, even past straight (Eq. 17's JLim stops them at ~0.18 rad)
    assert abs(knee[-1]) < 0.01 and knee.min() < -0.02
    assert eq17.angle("RKneeSag", start)[-1] > 0.15
    # faster than under Eq. 17
    assert run.at("RKneeSag", 2.2) < eq17.at("RKneeSag", 2.2) - 0.2
    # the effort's true minimum: more than 100-fold down, below Eq. 17's end
    assert run.effort_end < run.effort_start / 100 and run.effort_end < eq17.effort_end
    # undamped: many reversals, ankles swinging by > 0.3 rad, a foot rolling onto its edge
    assert reversals(knee) >= 10 and reversals(eq17.angle("RKneeSag", start)) <= 1
    straight = run.t[run.t >= start][int(np.argmax(knee < 0.2))]
    ankle = run.angle("RAnkSag", straight)
    assert np.ptp(ankle) > 0.3 and np.ptp(eq17.angle("RAnkSag", 2.6)) < 0.05
    assert run.sole_z_max > 0.01 and eq17.sole_z_max < 0.001  # [m]
    # and friction settles it in the end
    assert np.ptp(run.angle("RKneeSag", run.scene.duration - 1.0)) < 0.005
