"""The controller closing the loop on MuJoCo's COMAN."""

from __future__ import annotations

import numpy as np
import pytest

from wbmc.attractors import EndEffector
from wbmc.sim import Simulation, default_attractors


def run(sim: Simulation, seconds: float, every=None) -> None:
    for _ in range(int(round(seconds / sim.model.opt.timestep))):
        res = sim.step()
        assert res is not None, sim.status.message
        if every is not None:
            every(sim, res)


def test_gravity_compensation_alone_holds_stand(robot) -> None:
    sim = Simulation(robot, [], keyframe="stand")
    base0 = sim.data.qpos[:3].copy()
    q0 = sim.data.qpos[robot.mj_qpos_idx].copy()
    run(sim, 5.0)
    drift = np.linalg.norm(sim.data.qpos[:3] - base0)
    assert drift < 5e-3, drift
    assert np.abs(sim.data.qpos[robot.mj_qpos_idx] - q0).max() < 0.05
    assert sim.status.ok


def test_full_controller_holds_stand_under_small_random_pushes(robot, rng) -> None:
    sim = Simulation(robot, default_attractors(), keyframe="stand")
    soles0 = {s: sim.data.site(s).xpos.copy() for s in ("l_sole", "r_sole")}
    peak_tau = np.zeros(robot.n)

    def track(sim, res):
        np.maximum(peak_tau, np.abs(res.out.tau_cmd), out=peak_tau)

    for _ in range(6):
        angle = rng.uniform(0, 2 * np.pi)
        force = rng.uniform(5.0, 15.0) * np.array([np.cos(angle), np.sin(angle), 0.0])
        sim.add_push("DWYTorso", force, duration=0.1)
        run(sim, 0.6, track)
    run(sim, 1.0, track)
    assert sim.status.ok
    for s, p0 in soles0.items():
        assert np.linalg.norm(sim.data.site(s).xpos - p0) < 5e-3, s  # feet stay put
    com = sim.read_state().com_world
    assert abs(com[2] - 0.54) < 0.05
    assert np.all(np.isfinite(sim.data.qvel)) and np.abs(sim.data.qvel).max() < 0.5
    assert np.all(peak_tau <= robot.tau_limit)


def test_end_effector_target_is_approached_and_held(robot) -> None:
    atts = default_attractors()
    sim = Simulation(robot, atts, keyframe="stand")
    x0 = sim.data.site("r_wrist").xpos.copy()
    target = x0 + np.array([0.08, -0.03, 0.06])
    ee = sim.attractor("ee_r_wrist")
    assert isinstance(ee, EndEffector)
    ee.target = target
    ee.enabled = True
    run(sim, 2.0)
    err_2s = np.linalg.norm(sim.data.site("r_wrist").xpos - target)
    errors = []
    run(sim, 1.0, lambda s, r: errors.append(np.linalg.norm(s.data.site("r_wrist").xpos - target)))
    initial = np.linalg.norm(x0 - target)
    assert err_2s < 0.25 * initial, (err_2s, initial)
    assert max(errors) < 0.25 * initial  # held
    assert sim.status.ok


@pytest.mark.parametrize("method", ["eq2", "kkt"])
def test_other_gc_methods_close_the_loop(robot, method) -> None:
    sim = Simulation(robot, default_attractors(), keyframe="stand", gc_method=method)
    run(sim, 0.5)
    assert sim.status.ok and np.abs(sim.data.qvel).max() < 0.5
