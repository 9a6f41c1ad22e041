"""ContactShare (the feet's forces inside their friction cones) on Go2, the scene ``wbmc init``
writes: its least-cost forces against the KKT system solved whole, its force map against
finite differences of the rigid contact model, its measured forces against MuJoCo's contact
forces under a push, its internal torque that moves nothing, its cap, and what it is for: the
standing squeeze gone (MuJoCo's forces) and pushes of 0.65 of the capture limit survived
backward and diagonally behind, which the scene without it and Upright does not."""

from __future__ import annotations

import math
from functools import lru_cache

import mujoco
import numpy as np
import pytest

from tests.robots import publisher_scene
from wbmc.attractors.contact_share import (
    ContactShare,
    clip_to_cones,
    force_map,
    joint_row_forces,
    least_cost_forces,
    rigid_contact_forces,
    velocity_terms,
)
from wbmc.bringup import init_scene
from wbmc.effort import effort_gradient
from wbmc.gravity import ContactProjection, projector_eq3_basis
from wbmc.push import capture_limit, push_body, settle, survives_push
from wbmc.scene import parse_scene_text, simulation_from_scene
from wbmc.sim import Simulation
from wbmc.state import RobotState

GOAL = 0.65  # x the capture limit: the feet-in-place goal of bench/push_recovery.py


@lru_cache(maxsize=1)
def _go2_text() -> str:
    return init_scene(publisher_scene("go2")).text


def _sim(without: tuple[str, ...] = ()) -> Simulation:
    """Go2's init scene, settled 1 s, the attractors ``without`` switched off."""
    sim = simulation_from_scene(parse_scene_text(_go2_text()))
    for name in without:
        sim.attractor(name).enabled = False
    return settle(sim)


def _feet_forces(sim: Simulation) -> dict[str, np.ndarray]:
    """MuJoCo's contact force on each foot (world axes) [N], from its last step."""
    m, d = sim.model, sim.data
    body_site = {m.body(sim.robot.contact_points[s].body).name: s for s in sim.robot.contact_sites}
    out = {s: np.zeros(3) for s in sim.robot.contact_sites}
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        mujoco.mj_contactForce(m, d, i, f6)
        for g in (c.geom1, c.geom2):
            name = m.body(m.geom_bodyid[g]).name
            if name in body_site:  # the floor pushes on the foot: frame's normal from geom1
                sign = 1.0 if g == c.geom2 else -1.0
                out[body_site[name]] += sign * (c.frame.reshape(3, 3).T @ f6[:3])
    return out


def _feet_rows(state: RobotState) -> tuple[tuple[str, ...], np.ndarray]:
    sites = tuple(state.contacts)
    return sites, np.vstack([state.frame_jacobian(s)[:3] for s in sites])


def test_least_cost_forces_solve_the_kkt_system(rng) -> None:
    """The closed form equals the KKT system ``[[W, A^T], [A, 0]] [x; y] = [W ref; b]`` solved
    whole, and meets the constraint, for a full-rank A and one of rank 5 (two point feet)."""
    for rank in (6, 5):
        a = rng.normal(size=(6, 12))
        if rank == 5:
            a[5] = a[:5].T @ rng.normal(size=5)
        w = rng.uniform(0.1, 10.0, size=12)
        ref = rng.normal(size=12)
        b = a @ rng.normal(size=12)  # in A's range
        x = least_cost_forces(a, b, w, ref)
        kkt = np.block([[np.diag(w), a.T], [a, np.zeros((6, 6))]])
        whole = np.linalg.lstsq(kkt, np.concatenate([w * ref, b]), rcond=1e-12)[0][:12]
        assert np.allclose(x, whole, atol=1e-9)
        assert np.allclose(a @ x, b, atol=1e-9)


def test_clip_to_cones_caps_the_tangential_force_only() -> None:
    lam = np.array([3.0, 4.0, 20.0, 1.0, 0.0, 20.0, 5.0, 0.0, -1.0])
    out = clip_to_cones(lam, np.array([0.2, 0.2, 0.2]), margin=5.0)
    assert np.hypot(out[0], out[1]) == pytest.approx(0.2 * 15.0)  # 5 N capped to 3 N
    assert out[0] / out[1] == pytest.approx(3.0 / 4.0)  # in the same direction
    assert np.array_equal(out[3:6], lam[3:6])  # inside: untouched
    assert np.array_equal(out[6:8], [0.0, 0.0])  # a foot that pulls: none
    assert np.array_equal(out[2::3], lam[2::3])  # normal forces kept


def test_the_force_map_is_the_rigid_models_derivative(rng) -> None:
    """``lambda(tau + h e_k) - lambda(tau) = -G e_k h`` (the model is affine in tau)."""
    sim = _sim()
    state = sim.read_state()
    sites, jc = _feet_rows(state)
    b = velocity_terms(state)
    tau = rng.normal(size=state.n)
    lam0 = rigid_contact_forces(state, sites, jc, tau, b)
    g = force_map(state, jc)
    for k in range(state.n):
        dtau = np.zeros(state.n)
        dtau[k] = 1e-3
        b = velocity_terms(state)  # (each call leaves the drift in data.a)
        diff = (rigid_contact_forces(state, sites, jc, tau + dtau, b) - lam0) / 1e-3
        assert np.allclose(diff, -g[:, k], atol=1e-6)


def test_measured_forces_match_mujocos_contact_forces_under_a_push() -> None:
    """The legs' joint rows with the acceleration MuJoCo integrated give its contact forces
    within 4 N (joint friction and damping, 0.2 N m and 0.1 N m s, are not in pinocchio's
    model; measured: 2.9 N at most) through a 0.6-limit push to the front-left."""
    sim = _sim()
    lim = capture_limit(sim, 45.0)["limit_Ns"]
    a = math.radians(45.0)
    sim.add_push(push_body(sim), 0.6 * lim / 0.1 * np.array([math.cos(a), math.sin(a), 0]), 0.1)
    worst = 0.0
    for _ in range(100):
        state = sim.read_state()
        v0 = state.v.copy()
        b = velocity_terms(state)
        sites, jc = _feet_rows(state)
        result = sim.step()
        assert result is not None
        if set(sites) != set(sim.contacts.touching(sim.data)):
            continue
        qdd = (sim.read_state().v - v0) / sim.model.opt.timestep
        est = joint_row_forces(state, jc, qdd, b, result.out.tau_cmd).reshape(-1, 3)
        ref = _feet_forces(sim)
        worst = max(worst, float(np.abs(est - np.array([ref[s] for s in sites])).max()))
    assert 0.5 < worst < 4.0  # (> 0.5: the estimate is not MuJoCo's own forces read back)


def test_the_shared_torque_moves_nothing_and_caps_the_model_forces(rng) -> None:
    """Without a cap the change is an internal force: the rigid model's accelerations are those
    of the total torque (to 1e-9) and the base wrench is kept; with ``cone_fraction`` the
    model's tangential forces are inside ``cone_fraction mu (n - load_margin n_bar)``."""
    sim = _sim()
    state = sim.read_state()
    sites, jc = _feet_rows(state)
    tau = state.tau_gc + rng.normal(scale=2.0, size=state.n)  # a tangential load
    share = ContactShare(enabled=True, cone_fraction=0.0, measured=False)
    out = share.limit_total(state, tau)
    b = velocity_terms(state)
    lam, lam_new = (rigid_contact_forces(state, sites, jc, t, b) for t in (tau, out))

    def qdd(t: np.ndarray, f: np.ndarray) -> np.ndarray:
        rhs = jc.T @ f - b
        rhs[6:] += t
        return np.linalg.solve(state.mass_matrix, rhs)

    assert np.abs(out - tau).max() > 0.1  # it acts
    assert np.allclose(qdd(out, lam_new), qdd(tau, lam), atol=1e-9)
    assert np.allclose(jc[:, :6].T @ lam_new, jc[:, :6].T @ lam, atol=1e-8)
    capped = ContactShare(enabled=True, cone_fraction=0.5, load_margin=0.25, measured=False)
    b = velocity_terms(state)
    lam_cap = rigid_contact_forces(state, sites, jc, capped.limit_total(state, tau), b)
    mu = capped.friction(state, sites)
    n_bar = float(lam[2::3].mean())
    cap = 0.5 * mu * np.maximum(lam_cap[2::3] - 0.25 * n_bar, 0.0)
    assert np.all(np.hypot(lam_cap[0::3], lam_cap[1::3]) <= cap + 0.05 * n_bar)
    assert np.hypot(lam[0::3], lam[1::3]).max() > cap.max()  # (the cap had work to do)


def test_standing_go2_no_longer_squeezes_its_feet() -> None:
    """MuJoCo's forces after 1 s standing: Eq. 3 alone presses each foot ~8 N sideways for
    ~37 N down; with ContactShare, under 1.5 N."""
    for without, low, high in ((("contact_share",), 6.0, 12.0), ((), 0.0, 1.5)):
        forces = _feet_forces(_sim(without))
        sideways = [float(np.hypot(f[0], f[1])) for f in forces.values()]
        assert all(low <= s <= high for s in sideways), (without, sideways)
        assert all(30.0 < f[2] < 45.0 for f in forces.values())


@pytest.mark.parametrize("direction", [180.0, 135.0])
def test_go2_survives_the_goals_push_with_it_and_not_without(direction: float) -> None:
    """0.65 of the feet-in-place capture limit, 0.1 s on the trunk: survived by the init scene
    (feet within 2 cm, at rest); with ContactShare and Upright off, not (before them: 0.47 and
    0.53 backward and diagonally behind)."""
    for without, survived in (((), True), (("contact_share", "upright"), False)):
        sim = _sim(without)
        impulse = GOAL * capture_limit(sim, direction)["limit_Ns"]
        assert survives_push(sim, direction, impulse, 0.1) is survived, without


def test_go2_init_scene_has_it_and_soles_do_not() -> None:
    """``wbmc init`` writes ContactShare and Upright (on the trunk's ``imu`` site) on for Go2's
    point feet, neither for H1's and G1's soles."""
    go2 = parse_scene_text(_go2_text())
    assert go2.attractors["contact_share"].enabled
    assert go2.attractors["upright"].enabled
    assert go2.attractors["upright"].params["site"] == "imu"
    for robot in ("h1", "g1"):
        text = init_scene(publisher_scene(robot)).text
        assert "[attractors.contact_share]" not in text and "[attractors.upright]" not in text


def test_the_python_state_stands_on_one_point_foot() -> None:
    """A lone point foot cannot hold the base: Eq. 3's Woodbury form has no inverse
    (ContactProjection raises) and the Python state falls back to the explicit basis (the
    Python state ContactShare and Upright ask for when a push leaves one foot down)."""
    sim = _sim()
    state = sim.read_state()
    lone = RobotState.compute(sim.ws, state.q, state.v, ("FL",))
    with pytest.raises(np.linalg.LinAlgError):
        ContactProjection(lone.jc, state.n)
    assert np.allclose(lone.p, projector_eq3_basis(lone.jc, state.n), atol=1e-12)
    assert lone.solver is None  # (no KKT solver: the effort gradient takes the flight form)
    assert np.isfinite(effort_gradient(lone)).all()
