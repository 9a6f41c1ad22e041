"""Issue 4: the simulation thread, its pacing, requests and snapshots."""

from __future__ import annotations

import time

import numpy as np
import pytest

from wbmc.loop import SimLoop
from wbmc.sim import Simulation, default_attractors


def wait_until(pred, timeout=10.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture
def loop(coman):
    lp = SimLoop(Simulation(coman, default_attractors()), pacing="fast")
    lp.start()
    yield lp
    lp.stop()


def test_fast_loop_steps_and_publishes(loop) -> None:
    assert wait_until(lambda: loop.snapshot().sim_time > 0.2)
    snap = loop.snapshot()
    assert snap.xpos.shape == (loop.sim.model.nbody, 3)
    assert snap.status.ok and snap.step_us > 0 and snap.tick_us > 0
    assert snap.contacts == ("l_sole", "r_sole")


def test_requests_run_in_the_loop_thread_and_errors_do_not_kill_it(loop) -> None:
    def set_weight(sim):
        sim.attractor("mom_j").weight = 2.5
        return sim.attractor("mom_j").weight

    assert loop.submit(set_weight, wait=True) == 2.5
    with pytest.raises(KeyError):
        loop.submit(lambda sim: sim.attractor("nope"), wait=True)
    t = loop.snapshot().sim_time
    assert wait_until(lambda: loop.snapshot().sim_time > t + 0.05)
    assert "nope" in loop.snapshot().error
    assert loop.running


def test_pause_single_step_resume_reset(loop) -> None:
    assert wait_until(lambda: loop.snapshot().sim_time > 0.05)
    loop.pause()
    assert wait_until(lambda: loop.snapshot().paused)
    t = loop.submit(lambda sim: sim.time, wait=True)
    time.sleep(0.1)
    assert loop.submit(lambda sim: sim.time, wait=True) == t
    loop.step_once(5)
    assert wait_until(lambda: loop.submit(lambda sim: sim.time, wait=True) >= t + 0.005 - 1e-9)
    assert loop.submit(lambda sim: sim.time, wait=True) == pytest.approx(t + 0.005)
    loop.reset()
    assert wait_until(lambda: loop.snapshot().resets >= 1)
    assert loop.submit(lambda sim: sim.time, wait=True) == 0.0
    loop.resume()
    assert wait_until(lambda: loop.snapshot().sim_time > 0.05)


def test_realtime_pacing_keeps_sim_time_on_wall_time(coman) -> None:
    lp = SimLoop(Simulation(coman, default_attractors()), pacing="realtime")
    lp.start()
    try:
        time.sleep(1.5)
        snap = lp.snapshot()
        assert 1.0 < snap.sim_time < 1.6
        assert snap.realtime_factor == pytest.approx(1.0, abs=0.15)
    finally:
        lp.stop()


def test_step_exception_pauses_and_reports(coman) -> None:
    sim = Simulation(coman, default_attractors())
    lp = SimLoop(sim, pacing="fast")
    lp.start()
    try:
        lp.submit(lambda s: setattr(s.attractor("mom_j"), "gain", "bad"), wait=True)
        assert wait_until(lambda: "step failed" in lp.snapshot().error)
        assert lp.snapshot().paused and lp.running and lp.exceptions >= 1
        lp.submit(lambda s: setattr(s.attractor("mom_j"), "gain", 10.0), wait=True)
        lp.reset()
        lp.resume()
        t = lp.snapshot().sim_time
        assert wait_until(lambda: lp.snapshot().sim_time > t + 0.05)
        assert np.all(np.isfinite(lp.snapshot().xpos))
    finally:
        lp.stop()
