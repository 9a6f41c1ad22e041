"""A quiet rest: once the robot stands still, MinEff and JLim no longer hold each
other off. Before, COMAN's effort minimum (straight knees) lay beyond JLim's threshold and
both knees rested between MinEff (-3.2 N m) and JLim (+3.2 N m) for good; now MinEff's
torque toward a limit fades before JLim's threshold (wbmc/attractors/min_effort.py), the
knee rests at the threshold, and the board shows a cancellation where one remains."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from wbmc import compiled
from wbmc.attractors.attractor_set import AttractorSet
from wbmc.attractors.joint_limits import JointLimits
from wbmc.attractors.min_effort import MinEffort, fade_toward_limits
from wbmc.controller import WbmcController, compute_torques
from wbmc.effort import effort_gradient
from wbmc.scene import simulation_from_scene
from wbmc.scene.build import default_robot
from wbmc.scene.loader import load_scene
from wbmc.state import RobotState, Workspace
from wbmc.teaching import CANCEL_MIN_NM, torque_cancellations, torque_shares

SCENES = Path(__file__).resolve().parent.parent / "scenes"
KNEES = ("RKneeSag", "LKneeSag")
OPPOSED_NM = 0.5  # [N m] the "held between opposing attractors by more than"
RUN_S = 8.0  # [s] of simulated time; the rest is judged on the last second
REST_S = 1.0


@dataclass
class Rest:
    """One headless run: the last second's weighted attractor torques (ticks x n, by name),
    joint velocities, and the knees' whole path after the WBMC took over."""

    joint_names: tuple[str, ...]
    tau: dict[str, np.ndarray]
    v_joints: np.ndarray
    knee_path: np.ndarray  # [rad] (ticks x 2) after the WBMC start
    jlim_knee_peak: float  # [N m] JLim's largest knee torque after the start
    thresholds: tuple[np.ndarray, np.ndarray]  # JLim's (theta-, theta+) [rad]
    q_lower: np.ndarray
    shares: np.ndarray  # the board's shares at the last tick, in `names` order
    cancelled: tuple[np.ndarray, np.ndarray]  # (fractions, peaks [N m]) at the last tick
    names: tuple[str, ...]  # attractor names

    def knee(self, name: str) -> int:
        return self.joint_names.index(name)


def rest_of(scene: str, limit_fade: float | None = None) -> Rest:
    sim = simulation_from_scene(SCENES / f"{scene}.toml")
    if limit_fade is not None:
        sim.attractor("min_eff").limit_fade = limit_fade
    names = tuple(a.name for a in sim.attractors)
    joints = tuple(sim.robot.joint_names)
    knees = [joints.index(k) for k in KNEES]
    taus: dict[str, list[np.ndarray]] = {n: [] for n in names}
    vs, path, peak = [], [], 0.0
    out = None
    while sim.time < RUN_S - 1e-9:
        res = sim.step()
        assert res is not None, sim.status.message
        out = res.out
        if sim.time > sim.wbmc_start:
            path.append(res.state.q_joints[knees].copy())
            peak = max(peak, float(np.abs(out.tau_attractors["jlim"][knees]).max()))
        if sim.time > RUN_S - REST_S:
            for n in names:
                taus[n].append(np.array(out.tau_attractors[n]))
            vs.append(np.array(res.state.v_joints))
    assert out is not None and sim.status.ok
    jlim = sim.attractor("jlim")
    assert isinstance(jlim, JointLimits)
    return Rest(
        joint_names=joints,
        tau={n: np.array(t) for n, t in taus.items()},
        v_joints=np.array(vs),
        knee_path=np.array(path),
        jlim_knee_peak=peak,
        thresholds=jlim.zone_bounds(sim.robot),
        q_lower=np.array(sim.robot.q_lower),
        shares=torque_shares(out.tau_attractors, names),
        cancelled=torque_cancellations(out.tau_attractors, names),
        names=names,
    )


def worst_opposition(tau: dict[str, np.ndarray]) -> tuple[float, int, int]:
    """The largest torque [N m] by which two attractors push one joint opposite ways (the
    smaller of the pair), over every tick: (torque, tick, joint)."""
    stack = np.array(list(tau.values()))  # (attractors, ticks, n)
    pos = np.where(stack > 0, stack, 0.0).max(axis=0)
    neg = np.where(stack < 0, -stack, 0.0).max(axis=0)
    held = np.minimum(pos, neg)
    tick, joint = np.unravel_index(int(np.argmax(held)), held.shape)
    return float(held[tick, joint]), int(tick), int(joint)


@pytest.fixture(scope="module", params=["stand", "bent_knees"])
def rest(request) -> Rest:
    return rest_of(request.param)


@pytest.fixture(scope="module")
def before() -> Rest:
    """bent_knees with the fade off: the paper's MinEff, the rest this issue was about."""
    return rest_of("bent_knees", limit_fade=0.0)


# --------------------------------------------------------------------------------------
# At rest no joint is held between opposing attractors
# --------------------------------------------------------------------------------------


def test_at_rest_no_joint_is_held_between_opposing_attractors(rest) -> None:
    # settled: the last second is still (the shoulder yaws creep at ~0.03 rad/s, as before)
    assert np.abs(rest.v_joints).max() < 0.05
    assert np.ptp(rest.knee_path[-int(REST_S * 1000) :], axis=0).max() < 1e-3
    held, tick, joint = worst_opposition(rest.tau)
    assert held < OPPOSED_NM, (rest.joint_names[joint], tick, held)
    for k in KNEES:
        i = rest.knee(k)
        assert abs(rest.tau["min_eff"][-1, i]) < 0.05 and abs(rest.tau["jlim"][-1, i]) < 0.05


def test_the_knee_settles_at_jlims_threshold_and_never_reaches_its_limit(rest) -> None:
    """Sec. III: the knee stops near the 0.19 rad threshold and settles there (~0.18 rad in
    the paper); JLim acts only while it stops it (a small peak), never at the limit."""
    fade = MinEffort().limit_fade
    for col, k in enumerate(KNEES):
        i = rest.knee(k)
        theta = rest.thresholds[0][i]
        path = rest.knee_path[:, col]
        assert theta == pytest.approx(0.19, abs=0.005)
        assert theta - 0.005 < path[-1] < theta + fade  # within the fade, not in JLim's zone
        assert path.min() > 0.15 and path.min() - rest.q_lower[i] > 0.3  # the limit: -0.17 rad
        back = path[int(np.argmin(path)) :]  # from the stop: eased back, no bounce
        assert np.diff(back, append=back[-1]).max() < 1e-4  # back up at < 0.1 rad/s
        assert back.max() - path.min() < 0.015
    assert rest.jlim_knee_peak < 3.0  # [N m] a peak while stopping, below the old rest's 3.2


def test_the_fade_off_gives_back_the_old_tug_of_war(before) -> None:
    """limit_fade = 0: the paper's MinEff; both knees rest at 0.178 rad, MinEff -3.2 N m and
    JLim +3.2 N m for good (the numbers of the issue), and the test above would fail."""
    held, _, joint = worst_opposition(before.tau)
    assert held > 3.0 and before.joint_names[joint] in KNEES
    for k in KNEES:
        i = before.knee(k)
        assert before.tau["min_eff"][-1, i] == pytest.approx(-3.2, abs=0.1)
        assert before.tau["jlim"][-1, i] == pytest.approx(3.2, abs=0.1)
    assert before.knee_path[-1] == pytest.approx(0.178, abs=0.002)


# --------------------------------------------------------------------------------------
# The board shows a cancellation where one remains
# --------------------------------------------------------------------------------------


def test_the_board_shows_the_old_cancellation_and_none_at_the_quiet_rest(rest, before) -> None:
    share = dict(zip(before.names, before.shares, strict=True))
    fraction, peak = (dict(zip(before.names, x, strict=True)) for x in before.cancelled)
    assert share["min_eff"] == pytest.approx(0.49, abs=0.02)  # "MinEff 49%, JLim 49%"
    assert share["jlim"] == pytest.approx(0.49, abs=0.02)
    for name in ("min_eff", "jlim"):  # ... and both nearly all cancelled: now visible
        assert fraction[name] > 0.9 and peak[name] > CANCEL_MIN_NM
    _, peaks = rest.cancelled
    assert peaks.max() < CANCEL_MIN_NM  # the quiet rest: no cancellation to show


def test_cancellations_by_hand() -> None:
    tau = {
        "a": np.array([-3.0, 1.0, 0.0]),
        "b": np.array([2.0, 1.0, 0.0]),
        "c": np.array([2.0, 0.0, 4.0]),
    }
    fraction, peak = torque_cancellations(tau, ["a", "b", "c"])
    # joint 0: -3 against +2 +2: 3 cancelled, a's 3 all, b's and c's 1.5 each; joint 1: none
    np.testing.assert_allclose(fraction, [3.0 / 4.0, 1.5 / 3.0, 1.5 / 6.0])
    np.testing.assert_allclose(peak, [3.0, 1.5, 1.5])
    fraction, peak = torque_cancellations({"a": np.zeros(3)}, ["a"])
    assert fraction[0] == 0.0 and peak[0] == 0.0


# --------------------------------------------------------------------------------------
# The definition, by an independent computation; the twins agree
# --------------------------------------------------------------------------------------


def test_fade_law_by_hand() -> None:
    lo, hi = np.array([0.2, -np.inf, 0.0]), np.array([1.0, np.inf, 0.5])
    q = np.array([0.21, -5.0, 0.49])
    tau = np.array([-2.0, -2.0, 3.0])  # toward the lower, toward nothing guarded, toward upper
    np.testing.assert_allclose(fade_toward_limits(tau, q, lo, hi, 0.02), [-1.0, -2.0, 1.5])
    away = -tau  # away from the limit: untouched
    np.testing.assert_array_equal(fade_toward_limits(away, q, lo, hi, 0.02), away)
    inside = np.array([0.15, 0.0, 0.6])  # in JLim's zone: nothing toward the limit
    np.testing.assert_array_equal(fade_toward_limits(tau, inside, lo, hi, 0.02), [0.0, -2.0, 0.0])


@pytest.fixture(scope="module")
def ws() -> Workspace:
    return Workspace(default_robot(float(load_scene(SCENES / "stand.toml").effort_limit)))


def knees_in_the_fade(ws: Workspace) -> RobotState:
    """Standing with the knees 5 mm above JLim's threshold (a quarter into the fade)."""
    sim = simulation_from_scene(SCENES / "stand.toml")
    for _ in range(200):
        assert sim.step() is not None
    c = ws.robot
    q = c.q_from_mj(sim.data.qpos)
    theta, _ = JointLimits().zone_bounds(c)
    for k in KNEES:
        i = c.joint_names.index(k)
        q[7 + i] = theta[i] + 0.005
    return RobotState.compute(ws, q, np.zeros(c.nv))


def test_mineff_torque_is_the_faded_projection_with_jlim_on(ws) -> None:
    state = knees_in_the_fade(ws)
    c = ws.robot
    me, jlim = MinEffort(tau_max=0.0), JointLimits()
    paper = state.p_attractors @ (-me.gain * effort_gradient(state))  # Eqs. 5-6, tau = P f
    np.testing.assert_allclose(me.torque(state), paper, atol=1e-12)  # unlinked: the paper's
    AttractorSet([me, jlim])
    theta_lo, theta_hi = jlim.thresholds(state)
    expected = paper.copy()
    for i in range(c.n):  # by hand: only a torque toward the nearer limit fades
        if paper[i] < 0:
            expected[i] *= min(max((state.q_joints[i] - theta_lo[i]) / me.limit_fade, 0.0), 1.0)
        elif paper[i] > 0:
            expected[i] *= min(max((theta_hi[i] - state.q_joints[i]) / me.limit_fade, 0.0), 1.0)
    faded = me.torque(state)
    np.testing.assert_allclose(faded, expected, atol=1e-12)
    for k in KNEES:  # the knees push toward their lower limit: a quarter of it is left
        i = c.joint_names.index(k)
        assert paper[i] < -1.0 and faded[i] == pytest.approx(0.25 * paper[i], rel=1e-9)
    for off in ({"enabled": False}, {"weight": 0.0}):  # JLim off: the paper's MinEff again
        AttractorSet([me, JointLimits(**off)])
        np.testing.assert_allclose(me.torque(state), paper, atol=1e-12)
    AttractorSet([me])
    assert me.limits is None


def test_a_change_of_jlim_moves_mineffs_version(ws) -> None:
    me, jlim = MinEffort(), JointLimits()
    v0 = me.version
    AttractorSet([me, jlim])
    v1 = me.version
    AttractorSet([me, jlim])  # the same JLim again: nothing changes
    assert me.version == v1 > v0
    jlim.enabled = False
    v2 = me.version
    jlim.margin = 0.2
    assert v1 < v2 < me.version
    AttractorSet([me])  # unlinked: still never back to an earlier value
    assert me.version > v2 + 1


@pytest.mark.skipif(not compiled.available(), reason="the compiled tick is not installed")
def test_the_twins_agree_in_the_fade(ws) -> None:
    """The compiled MinEff (cpp/attractors/min_effort.hpp) equals the Python one with the knees
    in the fade, and follows JLim switched off and on."""
    state = knees_in_the_fade(ws)
    ctrls = []
    for tick in ("compiled", "python"):
        ctrl = WbmcController(ws.robot, [MinEffort(), JointLimits()], tick=tick)
        ctrl.reset(state.q_joints)
        ctrls.append(ctrl)
    knee = ws.robot.joint_names.index("RKneeSag")
    for enabled in (True, False, True):
        outs = []
        for ctrl in ctrls:
            ctrl.attractor("jlim").enabled = enabled
            outs.append(ctrl(state.q, state.v, t=0.0))
        np.testing.assert_allclose(
            outs[0].tau_attractors["min_eff"], outs[1].tau_attractors["min_eff"], atol=1e-9
        )
        python = compute_torques(state, ctrls[1].attractors).tau_attractors["min_eff"]
        np.testing.assert_allclose(outs[1].tau_attractors["min_eff"], python, atol=1e-12)
        faded = abs(outs[0].tau_attractors["min_eff"][knee])
        full = abs(compute_torques(state, [MinEffort()]).tau_attractors["min_eff"][knee])
        assert faded == pytest.approx(0.25 * full if enabled else full, rel=1e-6)
