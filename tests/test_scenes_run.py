"""Scenes run headless; the paper's Sec. III and IV behaviours, measured from the
recording; malformed scene files rejected by the command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from wbmc.app.recording import (
    COM_PATH,
    PUSHES_PATH,
    Q_PATH,
    channel_paths,
    read_rrd,
    scalar_series,
    tau_path,
)

from wbmc.model import JOINT_NAMES
from wbmc.scene import list_scenes, simulation_from_scene

REPO = Path(__file__).resolve().parent.parent
ATTRACTORS = ("min_eff", "mom_j", "lin_mom_com", "ang_mom_com", "jlim", "ee_l_wrist", "ee_r_wrist")


def wbmc_cli(*args: str, tmp: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp / "xdg"))
    return subprocess.run(
        [sys.executable, "-m", "wbmc.app.cli", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        env=env,
        timeout=600,
    )


@pytest.mark.parametrize("path", list_scenes(), ids=lambda p: p.stem)
def test_every_scene_runs_without_a_fall(path: Path) -> None:
    sim = simulation_from_scene(path)
    seconds = min(sim.scene.duration, max(1.0, sim.wbmc_start + 1.0))
    while sim.time < seconds:
        assert sim.step() is not None, f"{path.name}: {sim.status.message}"
    assert sim.status.ok
    assert np.all(np.isfinite(sim.data.qpos))


@pytest.fixture(scope="module")
def bent_knees_run(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("bent_knees")
    res = wbmc_cli("run", "scenes/bent_knees.toml", "--out", str(out), "--quiet", tmp=out)
    assert res.returncode == 0, res.stderr
    for name in ("recording.rrd", "metrics.json", "figure.png"):
        assert (out / name).stat().st_size > 1000, name
    return out, json.loads((out / "metrics.json").read_text())


def test_bent_knees_metrics_file(bent_knees_run) -> None:
    _, metrics = bent_knees_run
    for key in ("fell", "sim_time_s", "wall_time_s", "wbmc_start_s", "final_joint_angles_rad"):
        assert key in metrics
    assert metrics["fell"] is False and metrics["sim_time_s"] == pytest.approx(6.0)
    assert set(metrics["final_joint_angles_rad"]) == set(JOINT_NAMES)
    assert metrics["effort_start"] > 5 * metrics["effort_end"]


def test_bent_knees_reproduces_section_iii_from_the_recording(bent_knees_run) -> None:
    """Paper Sec. III: legs straighten in about 1 s, knee gravity torque falls several-fold,
    the knee stops short of its limit, effort falls several-fold, momenta rise then decay."""
    out, metrics = bent_knees_run
    temporal, _, _ = read_rrd(out / "recording.rrd")
    start = metrics["wbmc_start_s"]
    knee_i = JOINT_NAMES.index("RKneeSag")
    t, knee = scalar_series(temporal, Q_PATH, knee_i)
    before = knee[t < start]
    assert np.all(np.abs(before - 1.0) < 0.02)  # held bent at ~1 rad until WBMC starts
    after = t >= start
    # legs straighten: 90 % of the travel within about a second
    final = knee[-1]
    travel = knee[after][0] - final
    assert travel > 0.6
    reached = t[after][np.argmax(knee[after] <= knee[after][0] - 0.9 * travel)]
    assert reached - start < 1.2
    # stops short of the 0 rad... the model's lower limit -0.1745 rad, near the JLim threshold
    assert knee[after].min() > 0.15 and final > 0.15
    # right knee gravity torque falls several-fold
    _, tau_gc = scalar_series(temporal, tau_path("gc"), knee_i)
    assert abs(tau_gc[after][0]) > 4 * abs(tau_gc[-1])
    # effort falls several-fold
    _, effort = scalar_series(temporal, "/measures/effort")
    assert effort[after][0] > 5 * effort[-1]
    # momenta rise, then decay
    for m in ("momentum_joint", "momentum_linear", "momentum_angular"):
        tm, series = scalar_series(temporal, f"/measures/{m}")
        peak_i = int(np.argmax(series))
        assert tm[peak_i] > start and series[peak_i] > 0.1, m
        assert series[-1] < 0.05 * series[peak_i], m


def test_bent_knees_recording_holds_every_channel(bent_knees_run) -> None:
    out, _ = bent_knees_run
    temporal, static, _ = read_rrd(out / "recording.rrd")
    expected = set(channel_paths(JOINT_NAMES, ATTRACTORS, "RKneeSag")) | {COM_PATH}
    missing = expected - set(temporal)
    assert not missing, sorted(missing)[:10]
    assert PUSHES_PATH in set(temporal) | static
    t, _ = scalar_series(temporal, tau_path("min_eff"), JOINT_NAMES.index("RKneeSag"))
    assert len(t) == pytest.approx(600, abs=3)  # 6 s at the default 100 Hz


def test_waist_push_returns_to_its_pre_push_angle() -> None:
    """Paper Sec. IV: pushed, held, released, the waist is back within about 1 s."""
    sim = simulation_from_scene(REPO / "scenes" / "waist_push.toml")
    push = sim.scene.events[0]
    hold = sim.scene.events[1]
    release = hold.t + hold.duration
    k = sim.robot.joint_names.index("WaistSag")
    samples: dict[str, float] = {}
    peak = 0.0
    while sim.time < release + 1.0 + 1e-9:
        res = sim.step()
        assert res is not None, sim.status.message
        q = res.state.q_joints[k]
        if res.state.time <= push.t:
            samples["pre"] = q
        elif res.state.time <= release:
            peak = max(peak, abs(q - samples["pre"]))
    back = sim.read_state().q_joints[k]
    assert peak > 0.05  # the push really bent the waist
    assert abs(back - samples["pre"]) < 0.01
    others = [i for i, n in enumerate(sim.robot.joint_names) if n not in sim.scene.wbmc_joints]
    q0 = simulation_from_scene(REPO / "scenes" / "waist_push.toml").read_state().q_joints
    assert np.abs(sim.read_state().q_joints[others] - q0[others]).max() < 0.02  # held


MALFORMED = {
    "syntax": "name = 'x'\nkeyframe = \n",
    "unknown_attractor": "name='x'\nkeyframe='stand'\nduration=1.0\n[attractors.warp_drive]\n",
    "wrong_type": "name='x'\nkeyframe='stand'\nduration='long'\n",
    "nan_weight": "name='x'\nkeyframe='stand'\nduration=1.0\n[attractors.mom_j]\nweight=nan\n",
    "negative_duration": "name='x'\nkeyframe='stand'\nduration=-2.0\n",
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_scene_rejected_by_the_cli(tmp_path: Path, case: str) -> None:
    path = tmp_path / f"{case}.toml"
    path.write_text(MALFORMED[case])
    res = wbmc_cli("run", str(path), "--out", str(tmp_path / "out"), "--quiet", tmp=tmp_path)
    assert res.returncode != 0
    assert "Traceback" not in res.stderr + res.stdout
    assert f"{case}.toml" in res.stderr
    if case != "syntax":
        field = {
            "unknown_attractor": "attractors",
            "wrong_type": "duration",
            "nan_weight": "attractors.mom_j.weight",
            "negative_duration": "duration",
        }[case]
        assert field in res.stderr


def test_reach_gets_the_hand_to_a_target_beyond_the_arm() -> None:
    """The paper's motivating case: a target the arm cannot reach from the shoulder alone."""
    sim = simulation_from_scene(REPO / "scenes" / "reach.toml")
    ee = sim.attractor("ee_r_wrist")
    target = np.array(ee.target)
    m = sim.model
    shoulder = sim.data.xpos[m.body("RShr").id].copy()
    # the straight arm: shoulder roll -> yaw -> elbow -> wrist, the links' lengths summed
    arm = sum(np.linalg.norm(m.body(b).pos) for b in ("RShy", "RElb"))
    arm += np.linalg.norm(m.site("r_wrist").pos)
    assert np.linalg.norm(target - shoulder) > arm + 0.03  # out of the arm's reach
    soles = {s: sim.data.site(s).xpos.copy() for s in ("l_sole", "r_sole")}
    while sim.time < 5.0:
        assert sim.step() is not None, sim.status.message
    assert np.linalg.norm(sim.data.site("r_wrist").xpos - target) < 0.03
    for s, p0 in soles.items():
        assert np.linalg.norm(sim.data.site(s).xpos - p0) < 0.01, s  # without stepping
