"""Faults the loop survives, each ending in a clear status, and a reset that works."""

from __future__ import annotations

import urllib.request

import mujoco
import numpy as np
import pytest
from browser import free_port
from helpers import wait_until
from wbmc.app.playground import Playground, PlaygroundConfig

from wbmc.loop import SimLoop
from wbmc.sim import Simulation, default_attractors


def run(sim: Simulation, seconds: float) -> None:
    for _ in range(int(seconds / sim.model.opt.timestep)):
        if sim.step() is None:
            return


def test_nan_reaching_an_attractor_stops_before_the_plant(robot) -> None:
    """A NaN that bypassed validation (set on the object directly) never reaches MuJoCo."""
    sim = Simulation(robot, default_attractors())
    run(sim, 0.05)
    qpos = sim.data.qpos.copy()
    sim.attractor("lin_mom_com").v_ref = np.array([np.nan, 0.0, 0.0])
    assert sim.step() is None
    assert sim.status.diverged and "lin_mom_com" in sim.status.message
    np.testing.assert_array_equal(sim.data.qpos, qpos)  # nothing applied
    sim.reset()  # the scene's attractors come back (factory) or the user fixes the value
    sim.attractor("lin_mom_com").v_ref = np.zeros(3)
    run(sim, 0.1)
    assert sim.status.ok and np.all(np.isfinite(sim.data.qpos))


@pytest.mark.parametrize("weight", [1e6, 1e-9])
def test_extreme_weight_saturates_and_reports(robot, weight) -> None:
    """1e6: the torques are clipped to the actuator limits and the saturation is reported. 1e-9:
    the attractors' weighted torques are negligible, nothing saturates, the total is gravity
    compensation's, and gravity compensation alone holds the standing robot for 0.5 s."""
    sim = Simulation(robot, default_attractors())
    for a in sim.attractors:
        a.weight = weight
    peak_sat, peak_attractor_nm, steps = 0, 0.0, 0
    for _ in range(500):
        res = sim.step()
        if res is None:
            break
        steps += 1
        assert np.all(np.abs(res.out.tau_cmd) <= robot.tau_limit + 1e-12)
        peak_sat = max(peak_sat, res.out.n_saturated)
        for tau in res.out.tau_attractors.values():
            peak_attractor_nm = max(peak_attractor_nm, float(np.abs(tau).max()))
        if weight < 1:
            np.testing.assert_allclose(res.out.tau_total, res.out.tau_gc, atol=1e-6)
    if weight > 1:
        assert peak_sat > 0  # the limits engaged and were reported
        if not sim.status.ok:  # fell or diverged: said so, in words
            assert sim.status.fell or sim.status.diverged
            assert any(w in sim.status.message for w in ("fell", "diverged")), sim.status.message
    else:
        assert steps == 500 and sim.status.ok, sim.status.message  # it stands, it did not fall
        assert peak_sat == 0
        assert 0.0 < peak_attractor_nm < 1e-6  # [N m] the attractors still act, negligibly


def test_flight_and_landing(robot) -> None:
    """Dropped from 5 cm: no contact (flight), then landing; the controller handles both."""
    sim = Simulation(robot, default_attractors())
    sim.data.qpos[2] += 0.05
    mujoco.mj_forward(robot.mj, sim.data)
    seen = set()
    for _ in range(1500):
        res = sim.step()
        assert res is not None, sim.status.message
        seen.add(res.state.contacts)
        assert np.all(np.isfinite(res.out.tau_cmd))
    assert () in seen and ("l_sole", "r_sole") in seen
    assert sim.status.ok


def test_target_far_out_of_reach_is_bounded(robot) -> None:
    sim = Simulation(robot, default_attractors())
    ee = sim.attractor("ee_r_wrist")
    ee.target = np.array([5.0, -3.0, 4.0])
    ee.enabled = True
    steps = 0
    for _ in range(1000):
        res = sim.step()
        if res is None:
            break
        steps += 1
        force = ee.task_force(res.state)
        assert np.linalg.norm(force) <= ee.max_force + 1e-9
    assert steps == 1000 and sim.status.ok, sim.status.message  # bounded: it still stands


def test_divergence_and_fall_are_detected_and_reset(robot) -> None:
    sim = Simulation(robot, default_attractors())
    run(sim, 0.05)
    sim.data.qvel[0] = np.inf
    assert sim.step() is None or not sim.status.ok
    run(sim, 0.01)
    assert sim.status.diverged and "diverged" in sim.status.message
    sim.reset()
    assert sim.status.ok
    sim.add_push("DWYTorso", np.array([500.0, 0.0, 0.0]), 0.5)
    run(sim, 3.0)
    assert sim.status.fell and "fell" in sim.status.message and sim.status.fell_at is not None
    assert sim.step() is None  # stopped: nothing more happens until reset
    sim.reset()
    run(sim, 0.2)
    assert sim.status.ok


def test_loop_pauses_on_fault_and_server_keeps_serving(tmp_path) -> None:
    app = Playground(PlaygroundConfig(port=free_port(), rerun="off"))
    app.start()
    try:
        assert wait_until(lambda: app.loop.snapshot().sim_time > 0.1)
        app.loop.submit(lambda sim: sim.data.qvel.__setitem__(3, np.nan))
        assert wait_until(lambda: app.loop.snapshot().status.diverged)
        assert wait_until(lambda: "diverged" in app.gui.status.content)
        t = app.loop.submit(lambda sim: sim.time, wait=True)
        for _ in range(20):  # 20 turns of the loop
            app.loop.submit(lambda sim: None, wait=True)
        assert app.loop.submit(lambda sim: sim.time, wait=True) == t  # stopped stepping
        with urllib.request.urlopen(app.url, timeout=5) as resp:  # still serving the page
            assert resp.status == 200
        app.loop.reset()
        assert wait_until(lambda: app.loop.snapshot().status.ok)
        assert wait_until(lambda: app.loop.snapshot().sim_time > 0.1)
        assert app.loop.running and app.loop.exceptions == 0
    finally:
        app.stop()


def test_simloop_survives_a_raising_request_storm(robot) -> None:
    loop = SimLoop(Simulation(robot, default_attractors()), pacing="fast")
    loop.start()
    try:
        for i in range(200):
            loop.submit(lambda sim, i=i: 1 / 0 if i % 2 else sim.attractor("mom_j"))
        t = loop.snapshot().sim_time
        assert wait_until(lambda: loop.snapshot().sim_time > t + 0.05)
        assert loop.running
    finally:
        loop.stop()
