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
    steps, serial = loop.steps, loop.snapshot().serial
    assert wait_until(lambda: loop.snapshot().serial >= serial + 5)  # 5 paused publishes
    assert loop.submit(lambda sim: sim.time, wait=True) == t and loop.steps == steps
    loop.step_once(5)
    assert wait_until(lambda: loop.submit(lambda sim: sim.time, wait=True) >= t + 0.005 - 1e-9)
    assert loop.submit(lambda sim: sim.time, wait=True) == pytest.approx(t + 0.005)
    loop.reset()
    assert wait_until(lambda: loop.snapshot().resets >= 1)
    assert loop.submit(lambda sim: sim.time, wait=True) == 0.0
    loop.resume()
    assert wait_until(lambda: loop.snapshot().sim_time > 0.05)


def test_realtime_pacing_never_runs_ahead_of_wall_time(coman) -> None:
    """Paced in real time, the sim advances but never ahead of the wall clock.

    Only upper bounds on sim time: a loaded machine runs the loop slower than real time (see
    the next test), never faster. (Real-time factors under load: bench/playground.py.)
    """
    lp = SimLoop(Simulation(coman, default_attractors()), pacing="realtime")
    dt = lp.sim.model.opt.timestep
    sim0, wall0 = lp.sim.time, time.perf_counter()
    lp.start()
    try:

        def on_time() -> bool:
            snap = lp.snapshot()
            elapsed = time.perf_counter() - wall0  # read after the snapshot: an upper bound
            assert snap.sim_time - sim0 <= elapsed + dt, (snap.sim_time - sim0, elapsed)
            return snap.sim_time - sim0 >= 0.5

        assert wait_until(on_time, timeout=120.0)
        snap = lp.snapshot()
        assert snap.status.ok and lp.steps >= 500  # 0.5 s of 1 ms steps, counted
    finally:
        lp.stop()


def test_realtime_pacing_drops_a_stall_instead_of_catching_up(coman) -> None:
    """A stall of the loop thread longer than ``max_lag_s`` is lost, not made up in a burst:
    afterwards the sim is at most ``max_lag_s`` ahead of the wall time since the stall ended."""
    lp = SimLoop(Simulation(coman, default_attractors()), pacing="realtime", max_lag_s=0.1)
    dt = lp.sim.model.opt.timestep
    lp.start()
    try:
        assert wait_until(lambda: lp.snapshot().sim_time > 0.05, timeout=120.0)

        def stall(sim: Simulation) -> tuple[float, float]:  # in the loop thread: no stepping
            t = sim.time
            time.sleep(1.0)  # 10 x max_lag_s of debt
            return t, time.perf_counter()

        sim_stalled, wall_resumed = lp.submit(stall, wait=True, timeout=60.0)

        def no_burst() -> bool:
            ahead = lp.snapshot().sim_time - sim_stalled
            since = time.perf_counter() - wall_resumed  # read after the snapshot
            assert ahead <= since + lp.max_lag_s + dt, (ahead, since)
            return ahead >= 0.5

        assert wait_until(no_burst, timeout=120.0)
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
