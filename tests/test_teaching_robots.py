"""Any MJCF robot; the paper's 1-link (Fig. 4) and 2-link (Fig. 3) fixed-base robots.

A fixed base is a free-flyer root held by a permanent 6D contact (wbmc.model.load_robot): the
checks here compare it with MuJoCo's own fixed-base dynamics (the other engine), Fig. 4 with
the closed form of the effort, and each Fig. 3 case with the same start under gravity
compensation alone.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from wbmc.app.cli import main as wbmc_main

from wbmc.compiled import available
from wbmc.controller import WbmcController
from wbmc.measures import measures
from wbmc.model import BASE_SITE, REPO_ROOT, load_robot
from wbmc.scene import SCENES_DIR, SceneError, load_scene, parse_scene_text, simulation_from_scene
from wbmc.sim import Simulation, default_attractors
from wbmc.state import RobotState, Workspace

ONE_LINK = REPO_ROOT / "assets" / "one_link" / "one_link.xml"
TWO_LINK = REPO_ROOT / "assets" / "two_link" / "two_link.xml"


def mj_at(model: mujoco.MjModel, qpos, qvel=None) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    if qvel is not None:
        data.qvel[:] = qvel
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.parametrize("xml", [ONE_LINK, TWO_LINK], ids=["one_link", "two_link"])
def test_a_fixed_base_is_mujocos_fixed_base(xml: Path, tmp_path: Path) -> None:
    """P = S, the gravity compensation is MuJoCo's gravity torque, M's joint block and the
    sites are MuJoCo's: on random states."""
    robot = load_robot(xml)
    assert not robot.floating and robot.contact_sites == (BASE_SITE,)
    ws = Workspace(robot)
    rng = np.random.default_rng(7)
    n = robot.n
    for _ in range(10):
        qpos = rng.uniform(robot.q_lower, robot.q_upper)
        data = mj_at(robot.mj, qpos)
        q = robot.q_from_mj(data.qpos)
        v = robot.v_from_mj(data.qpos, np.zeros(robot.mj.nv))
        state = RobotState.compute(ws, q, v, robot.contact_sites)
        s = np.hstack([np.zeros((n, 6)), np.eye(n)])
        np.testing.assert_allclose(state.p, s, atol=1e-12)  # Eq. 3 with the base held: P = S
        np.testing.assert_allclose(state.tau_gc, data.qfrc_bias, atol=1e-10)  # GC = g
        m_mj = np.zeros((robot.mj.nv, robot.mj.nv))
        mujoco.mj_fullM(robot.mj, data, m_mj)
        np.testing.assert_allclose(state.mass_matrix[6:, 6:], m_mj, atol=1e-12)
        assert site_error(robot.mj, state, data) < 1e-12  # every site: position, orientation
    # the comparison sees a site 0.1 m off: pinocchio's sites from a copy with one shifted
    moved = load_robot(shifted_copy(xml, tmp_path / xml.name, "tip", 0.1))
    data = mj_at(robot.mj, rng.uniform(robot.q_lower, robot.q_upper))
    state = RobotState.compute(
        Workspace(moved), moved.q_from_mj(data.qpos), np.zeros(moved.nv), moved.contact_sites
    )
    assert site_error(robot.mj, state, data) == pytest.approx(0.1, abs=1e-9)


def shifted_copy(xml: Path, out: Path, site: str, dx_m: float) -> Path:
    """A copy of a model with one site moved ``dx_m`` [m] along its body's x."""
    pattern = rf'(<site name="{site}" pos=")([-+\d.eE]+)'
    text, count = re.subn(pattern, lambda m: f"{m[1]}{float(m[2]) + dx_m:.12g}", xml.read_text())
    assert count == 1, f"{xml}: no site {site!r} with a pos"
    out.write_text(text)
    return out


def site_error(model: mujoco.MjModel, state: RobotState, data: mujoco.MjData) -> float:
    """The largest disagreement between pinocchio's site frames and MuJoCo's: position [m],
    and orientation (the largest entry of R_pin - R_mj, as metres at 1 m)."""
    worst = 0.0
    for i in range(model.nsite):
        placement = state.ws.data.oMf[state.ws.frame_id(model.site(i).name)]
        worst = max(
            worst,
            float(np.linalg.norm(placement.translation - data.site_xpos[i])),
            float(np.abs(placement.rotation - data.site_xmat[i].reshape(3, 3)).max()),
        )
    return worst


@pytest.mark.skipif(not available(), reason="the compiled tick is not built here")
def test_the_compiled_tick_equals_the_python_tick_on_a_fixed_base() -> None:
    robot = load_robot(TWO_LINK)
    rng = np.random.default_rng(3)
    ticks = {
        tick: WbmcController(robot, default_attractors(robot), tick=tick)
        for tick in ("python", "compiled")
    }
    assert ticks["compiled"].tick_name == "compiled"
    for _ in range(10):
        qpos = rng.uniform(robot.q_lower, robot.q_upper)
        qvel = rng.normal(size=robot.n)
        outs = {k: c.from_mujoco(qpos, qvel, robot.contact_sites, 1.0) for k, c in ticks.items()}
        np.testing.assert_allclose(outs["compiled"].tau_total, outs["python"].tau_total, atol=1e-9)
        for name, tau in outs["python"].tau_attractors.items():
            np.testing.assert_allclose(outs["compiled"].tau_attractors[name], tau, atol=1e-9)


def test_one_link_ends_vertical(tmp_path: Path) -> None:
    """scenes/one_link.toml: GC + MinEff from 0.3 rad, the link ends vertical (pi/2)."""
    scene = load_scene(SCENES_DIR / "one_link.toml")
    assert [a.name for a in scene.build_attractors() if a.enabled] == ["min_eff"]
    out = tmp_path / "run"
    assert wbmc_main(["run", "one_link", "--out", str(out), "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert not metrics["fell"] and not metrics["diverged"]
    assert metrics["final_joint_angles_rad"]["shoulder"] == pytest.approx(math.pi / 2, abs=5e-3)


# ------------------------------------------------------------------------------ Fig. 4


@pytest.fixture(scope="module")
def fig4(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("fig4")
    assert wbmc_main(["figure", "fig4", "--out", str(out)]) == 0
    assert (out / "fig4.png").stat().st_size > 10_000
    data = json.loads((out / "fig4.json").read_text())
    return {k: np.array(v) for k, v in data.items()}


def closed_form_effort(theta: np.ndarray) -> np.ndarray:
    """E(q) = tau_GC(q)^2 from MuJoCo's gravity torque on the 1-link robot (the other engine)."""
    model = load_robot(ONE_LINK).mj
    return np.array([mj_at(model, [t]).qfrc_bias[0] ** 2 for t in theta])


def test_fig4_gradient_reading_is_minus_the_effort_slope(fig4) -> None:
    theta, tau = fig4["theta_rad"], fig4["tau_gradient"]
    assert theta[0] == pytest.approx(-math.pi) and theta[-1] == pytest.approx(math.pi)
    h = 1e-6
    slope = (closed_form_effort(theta + h) - closed_form_effort(theta - h)) / (2 * h)
    np.testing.assert_allclose(tau, -slope / np.abs(slope).max(), atol=1e-6)
    for x in (-math.pi, -math.pi / 2, 0.0, math.pi / 2, math.pi):  # vanishes at horizontal
        i = int(np.argmin(np.abs(theta - x)))  # and at vertical
        assert abs(tau[i]) < 1e-9, x


def test_fig4_effort_direction_grows_monotonically_away_from_vertical(fig4) -> None:
    theta, tau = fig4["theta_rad"], fig4["tau_effort_direction"]
    effort = closed_form_effort(theta)
    inside = np.abs(np.abs(theta) - math.pi / 2) > 1e-3  # off vertical
    inside &= (np.abs(theta) > 1e-3) & (np.abs(theta) < math.pi - 1e-3)  # and off horizontal
    ratio = np.abs(tau[inside]) / effort[inside]  # |tau| proportional to E (Fig. 4, red)
    np.testing.assert_allclose(ratio, ratio.mean(), rtol=1e-9)
    for lo, hi, sign in (  # towards the nearest vertical, larger the farther from it
        (0.0, math.pi / 2, 1.0),
        (math.pi / 2, math.pi, -1.0),
        (-math.pi / 2, 0.0, -1.0),
        (-math.pi, -math.pi / 2, 1.0),
    ):
        sel = inside & (theta > lo) & (theta < hi)
        assert np.all(np.sign(tau[sel]) == sign), (lo, hi)
        distance = np.abs(np.abs(theta[sel]) - math.pi / 2)
        order = np.argsort(distance)
        assert np.all(np.diff(np.abs(tau[sel])[order]) >= -1e-12), (lo, hi)


def test_wbmc_figure_refuses_a_file_as_out(tmp_path: Path, capsys) -> None:
    target = tmp_path / "file"
    target.write_text("x")
    assert wbmc_main(["figure", "fig4", "--out", str(target)]) == 2
    assert "is a file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        wbmc_main(["figure", "fig9", "--out", str(tmp_path)])
    assert info.value.code == 2


# ------------------------------------------------------------------------------ Fig. 3


def run(sim: Simulation, seconds: float) -> list:
    return [sim.step() for _ in range(int(round(seconds / sim.model.opt.timestep)))]


def gc_only(name: str) -> Simulation:
    """The scene's start under gravity compensation alone (every attractor off)."""
    sim = simulation_from_scene(SCENES_DIR / f"{name}.toml")
    for a in sim.attractors:
        a.enabled = False
    return sim


def test_fig3a_mineff_alone_brings_the_two_links_vertical() -> None:
    sim = simulation_from_scene(SCENES_DIR / "two_link_mineff.toml")
    assert [a.name for a in sim.attractors if a.enabled] == ["min_eff"]
    results = run(sim, sim.scene.duration)
    np.testing.assert_allclose(sim.data.qpos, [math.pi / 2, 0.0], atol=0.03)
    e0, e1 = measures(results[0].state).effort, measures(results[-1].state).effort
    assert e1 < 1e-3 * e0  # gravity costs (almost) nothing there


def test_fig3c_momj_opposes_a_joint_velocity_with_both_joints() -> None:
    sim = simulation_from_scene(SCENES_DIR / "two_link_momj.toml")
    assert sim.data.qvel[0] < 0 and sim.data.qvel[1] == 0  # w1 < 0
    first = sim.step()
    tau = first.out.tau_attractors["mom_j"]
    assert tau[0] > 0 and tau[1] > 0  # "a positive torque in both joints" (Fig. 3c)
    assert float(tau @ first.state.v_joints) < 0  # it brakes
    damped = measures(run(sim, 1.0)[-1].state).momentum_joint
    free = measures(run(gc_only("two_link_momj"), 1.0)[-1].state).momentum_joint
    assert damped < 0.05 * free


@pytest.mark.parametrize(
    ("name", "attractor", "measure"),
    [
        ("two_link_amomcom", "ang_mom_com", "momentum_angular"),  # Fig. 3d
        ("two_link_lmomcom", "lin_mom_com", "momentum_linear"),  # Fig. 3e
    ],
)
def test_fig3de_centroidal_momentum_opposed_with_every_joint(
    name: str, attractor: str, measure: str
) -> None:
    sim = simulation_from_scene(SCENES_DIR / f"{name}.toml")
    assert sim.data.qvel[0] == 0 and sim.data.qvel[1] > 0  # w2 > 0 moves the CoM
    first = sim.step()
    tau = first.out.tau_attractors[attractor]
    assert np.all(np.abs(tau) > 1e-3)  # "a torque in all joints"
    assert float(tau @ first.state.v_joints) < 0  # against the motion
    opposed = getattr(measures(run(sim, 1.0)[-1].state), measure)
    free = getattr(measures(run(gc_only(name), 1.0)[-1].state), measure)
    assert opposed < 0.2 * free, (opposed, free)


# ------------------------------------------------------------------------------ errors


def test_what_a_model_lacks_is_named(tmp_path: Path) -> None:
    no_motor = tmp_path / "no_motor.xml"
    no_motor.write_text(
        '<mujoco><worldbody><body name="b"><joint name="j" axis="0 1 0"/>'
        '<geom size="0.1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ValueError, match="no actuators"):
        load_robot(no_motor)
    with pytest.raises(ValueError, match="unknown contact site"):
        load_robot(contact_sites=("l_sole", "no_such_site"))
    text = (SCENES_DIR / "one_link.toml").read_text()
    with pytest.raises(SceneError, match="model: no MJCF file 'assets/nope.xml'"):
        parse_scene_text(text.replace("assets/one_link/one_link.xml", "assets/nope.xml"), "x")
    bad_site = text + "\n[end_effectors.no_such_site]\nenabled = true\n"
    with pytest.raises(SceneError, match="end_effectors"):
        parse_scene_text(bad_site, "x")


# ------------------------------------------------------------------------------ quadruped

QUADRUPED = REPO_ROOT / "assets" / "quadruped" / "quadruped.xml"
FEET = ("fl_foot", "fr_foot", "hl_foot", "hr_foot")


@pytest.fixture(scope="module")
def quadruped():
    robot = load_robot(QUADRUPED, 30.0, contact_sites=FEET)
    assert robot.floating and robot.n == 12 and robot.point_contacts == FEET
    return robot


def quadruped_state(robot, rng, contacts=FEET) -> RobotState:
    data = mujoco.MjData(robot.mj)
    mujoco.mj_resetDataKeyframe(robot.mj, data, robot.mj.key("stand").id)
    qpos = data.qpos.copy()
    qpos[7:] += rng.normal(scale=0.1, size=robot.n)
    qpos[3:7] = [0.99, 0.05, -0.04, 0.02]
    qpos[3:7] /= np.linalg.norm(qpos[3:7])
    q = robot.q_from_mj(qpos)
    v = robot.v_from_mj(qpos, rng.normal(scale=0.3, size=robot.mj.nv))
    return RobotState.compute(Workspace(robot), q, v, contacts)


def test_point_feet_are_3d_contacts_and_eq3_holds(quadruped) -> None:
    """Each point foot adds 3 rows (its velocity), and the gravity compensation is
    consistent with them: S^T tau_GC - h is a force the feet can take (in range(Jc^T))."""
    rng = np.random.default_rng(11)
    for contacts in (FEET, FEET[:3]):
        state = quadruped_state(quadruped, rng, contacts)
        assert state.jc.shape == (3 * len(contacts), quadruped.nv)
        f_c = np.concatenate([np.zeros(6), state.tau_gc]) - state.h
        lam, *_ = np.linalg.lstsq(state.jc.T, f_c, rcond=None)
        np.testing.assert_allclose(state.jc.T @ lam, f_c, atol=1e-9)
        # and the feet's velocities are what Jc says: the site Jacobian's linear rows
        for i, c in enumerate(contacts):
            world = state.frame_jacobian(c)[:3]  # LOCAL_WORLD_ALIGNED linear rows
            rot = state.ws.data.oMf[state.ws.frame_id(c)].rotation
            np.testing.assert_allclose(rot @ state.jc[3 * i : 3 * i + 3], world, atol=1e-12)


def test_the_effort_gradient_is_exact_with_point_feet(quadruped) -> None:
    """grad E (Eq. 5, the KKT adjoint with 3D contacts) against central differences."""
    import pinocchio as pin

    from wbmc.effort import effort, effort_gradient

    rng = np.random.default_rng(5)
    state = quadruped_state(quadruped, rng)
    ws = Workspace(quadruped)

    def e_at(q):
        return effort(RobotState.compute(ws, q, state.v, FEET))

    grad = effort_gradient(state)
    eps = 1e-6
    fd = np.empty(quadruped.nv)
    for k in range(quadruped.nv):
        dq = np.zeros(quadruped.nv)
        dq[k] = eps
        fd[k] = (
            e_at(pin.integrate(quadruped.pin, state.q, dq))
            - e_at(pin.integrate(quadruped.pin, state.q, -dq))
        ) / (2 * eps)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())


def test_the_quadruped_stands_under_eq17(quadruped) -> None:
    sim = simulation_from_scene(SCENES_DIR / "quadruped.toml")
    assert sim.controller.tick_name == ("compiled" if available() else sim.controller.tick_name)
    feet = [sim.model.site(s).id for s in FEET]
    results = run(sim, 1.0)
    start = sim.data.site_xpos[feet].copy()
    results += run(sim, sim.scene.duration - 1.0)
    assert sim.status.ok, sim.status.message
    assert results[-1].state.contacts == FEET  # all four feet down
    moved = np.abs(sim.data.site_xpos[feet][:, :2] - start[:, :2]).max()
    assert moved < 0.01  # no foot slides
    e0, e1 = measures(results[100].state).effort, measures(results[-1].state).effort
    assert e1 < 0.5 * e0  # MinEff straightens the legs: less effort


def test_the_quadruped_survives_its_pushes() -> None:
    sim = simulation_from_scene(SCENES_DIR / "quadruped_push.toml")
    pushes = [e for e in sim.scene.events if type(e).__name__ == "PushEvent"]
    assert len(pushes) == 3
    feet = [sim.model.site(s).id for s in FEET]
    run(sim, 1.5)
    start = sim.data.site_xpos[feet].copy()
    results = run(sim, sim.scene.duration - 1.5)
    assert sim.status.ok, sim.status.message  # no fall
    assert all(r is not None and r.state.contacts == FEET for r in results)
    assert np.abs(sim.data.site_xpos[feet][:, :2] - start[:, :2]).max() < 0.02


def test_fig3b_mineff_minimises_every_known_disturbance() -> None:
    """With a known 1.5 N backward pull at the tip, MinEff leans the arm to the posture where
    gravity and the pull cancel at both joints (the closed form below), not to vertical."""
    sim = simulation_from_scene(SCENES_DIR / "two_link_force.toml")
    (known,) = [e for e in sim.scene.events if type(e).__name__ == "KnownForceEvent"]
    f = -known.force[0]  # [N] backward
    m1 = m2 = 1.0
    l1, l1c, l2, l2c, g = 0.4, 0.2, 0.4, 0.2, 9.81
    q1 = math.atan((m1 * l1c + m2 * l1) * g / (f * l1))
    phi2 = math.atan(m2 * g * l2c / (f * l2))
    results = run(sim, sim.scene.duration)
    np.testing.assert_allclose(sim.data.qpos, [q1, phi2 - q1], atol=0.01)
    assert measures(results[-1].state).effort < 1e-3  # every disturbance cancelled
    vertical = RobotState.compute(
        Workspace(sim.robot),
        sim.robot.q_from_mj(np.array([math.pi / 2, 0.0])),
        np.zeros(sim.robot.nv),
        sim.robot.contact_sites,
        external=[("tip", np.array(known.force))],
    )
    assert measures(vertical).effort > 0.05  # Fig. 3a's optimum is no optimum here
    # the gravity compensation compensates the pull too: tau_GC = g - J_tip^T F at the start,
    # against MuJoCo's gravity torque and tip Jacobian (the other engine)
    data = mj_at(sim.model, [0.3, 0.4])  # the keyframe "start", at rest
    jacp = np.zeros((3, sim.model.nv))
    mujoco.mj_jacSite(sim.model, data, jacp, None, sim.model.site("tip").id)
    expected = data.qfrc_bias - jacp.T @ np.array(known.force)
    np.testing.assert_allclose(results[0].out.tau_gc, expected, atol=1e-9)


@pytest.mark.skipif(not available(), reason="the compiled tick is not built here")
@pytest.mark.parametrize("feet", [FEET, FEET[:3], FEET[1:]], ids=["four", "three", "other_three"])
def test_the_compiled_tick_equals_the_python_tick_with_point_feet(quadruped, feet) -> None:
    """3D point contacts in the C++ tick (Jc rows, the effort gradient's lambda as a force
    without a moment) against the Python reference, on random moving states."""
    rng = np.random.default_rng(17)
    ticks = {
        tick: WbmcController(quadruped, default_attractors(quadruped), tick=tick)
        for tick in ("python", "compiled")
    }
    assert ticks["compiled"].tick_name == "compiled"
    data = mujoco.MjData(quadruped.mj)
    mujoco.mj_resetDataKeyframe(quadruped.mj, data, quadruped.mj.key("stand").id)
    for _ in range(8):
        qpos = data.qpos.copy()
        qpos[7:] += rng.normal(scale=0.1, size=quadruped.n)
        qpos[3:7] = rng.normal(size=4) * 0.05 + np.array([1.0, 0.0, 0.0, 0.0])
        qpos[3:7] /= np.linalg.norm(qpos[3:7])
        qvel = rng.normal(scale=0.3, size=quadruped.mj.nv)
        outs = {k: c.from_mujoco(qpos, qvel, feet, 1.0) for k, c in ticks.items()}
        for name, tau in outs["python"].tau_attractors.items():
            np.testing.assert_allclose(
                outs["compiled"].tau_attractors[name], tau, atol=1e-9, err_msg=name
            )
        np.testing.assert_allclose(outs["compiled"].tau_gc, outs["python"].tau_gc, atol=1e-9)
        np.testing.assert_allclose(outs["compiled"].tau_total, outs["python"].tau_total, atol=1e-9)
