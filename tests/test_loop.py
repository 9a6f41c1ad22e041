"""The simulation thread, its pacing, requests and snapshots."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from helpers import wait_until

from wbmc.loop import SimLoop
from wbmc.sim import Simulation, default_attractors


@pytest.fixture
def loop(robot):
    lp = SimLoop(Simulation(robot, default_attractors()), pacing="fast")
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


class StepClock:
    """A wall clock the test sets: the loop's real-time pacing follows it, so the steps it
    grants are counted, not timed."""

    def __init__(self) -> None:
        self.now = 100.0
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self.now

    def advance(self, dt: float) -> None:
        with self._lock:
            self.now += dt


def sim_time(lp: SimLoop) -> float:
    return float(lp.submit(lambda sim: sim.time, wait=True, timeout=60.0))


def settle(lp: SimLoop, steps: int) -> float:
    """Wait until the loop has taken ``steps`` steps and no more are due (two quiet turns)."""
    assert wait_until(lambda: lp.steps >= steps, timeout=120.0), lp.steps
    lp.submit(lambda sim: None, wait=True, timeout=60.0)
    lp.submit(lambda sim: None, wait=True, timeout=60.0)
    return sim_time(lp)


def test_realtime_pacing_follows_its_clock_and_never_runs_ahead(robot) -> None:
    """Paced in real time, the loop steps exactly as much sim time as its clock advanced
    (times the speed), never more: with the clock stopped, nothing is stepped."""
    clock = StepClock()
    lp = SimLoop(Simulation(robot, default_attractors()), pacing="realtime", clock=clock)
    dt = lp.sim.model.opt.timestep
    lp.start()
    try:
        t0 = settle(lp, 0)
        steps = lp.steps
        for _ in range(5):
            lp.submit(lambda sim: None, wait=True)  # the clock stands still: no step is due
        assert lp.steps == steps and sim_time(lp) == t0
        clock.advance(0.2)  # 200 steps of 1 ms are due, and no more
        t1 = settle(lp, steps + 200)
        assert t1 - t0 == pytest.approx(0.2, abs=dt / 2) and lp.steps == steps + 200
        lp.set_speed(0.25)  # slow motion: a quarter of the clock's advance
        lp.submit(lambda sim: None, wait=True)
        t1, steps = sim_time(lp), lp.steps
        clock.advance(0.4)
        t2 = settle(lp, steps + 100)
        assert t2 - t1 == pytest.approx(0.1, abs=dt / 2) and lp.steps == steps + 100
        assert lp.snapshot().status.ok
    finally:
        lp.stop()


def test_realtime_pacing_drops_a_stall_instead_of_catching_up(robot) -> None:
    """A stall longer than ``max_lag_s`` (the clock jumps 1 s while nothing steps) is lost,
    not made up in a burst: the loop steps ``max_lag_s`` of sim time, then follows the clock."""
    clock = StepClock()
    lp = SimLoop(
        Simulation(robot, default_attractors()), pacing="realtime", max_lag_s=0.1, clock=clock
    )
    dt = lp.sim.model.opt.timestep
    lp.start()
    try:
        t0 = settle(lp, 0)

        def stall(sim: Simulation) -> None:  # in the loop thread: 10 x max_lag_s of debt
            clock.advance(1.0)

        lp.submit(stall, wait=True)
        t1 = settle(lp, round(0.1 / dt))
        assert t1 - t0 == pytest.approx(
            lp.pacer.max_lag_s, abs=dt / 2
        )  # the debt beyond it dropped
        clock.advance(0.05)
        t2 = settle(lp, round(0.15 / dt))
        assert t2 - t1 == pytest.approx(0.05, abs=dt / 2)  # then on the clock again
    finally:
        lp.stop()


def test_step_exception_pauses_and_reports(robot) -> None:
    sim = Simulation(robot, default_attractors())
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


def test_queued_steps_are_capped_and_dropped_by_reset_pause_and_resume(robot) -> None:
    """20,000 "Step 10 ms" clicks queue at most MAX_QUEUED_STEPS steps; Reset drops
    those waiting (the scene does not run on), and Resume is not overridden by them."""
    from wbmc.loop import MAX_QUEUED_STEPS

    clock = StepClock()  # frozen: only single steps advance the sim
    lp = SimLoop(Simulation(robot, default_attractors()), pacing="realtime", clock=clock)
    lp.start()
    try:
        settle(lp, 0)
        gate = threading.Event()
        lp.submit(lambda sim: gate.wait(60.0))  # the loop waits: every click queues behind
        for _ in range(2000):
            lp.step_once(10)  # 20,000 steps asked for
        gate.set()
        assert wait_until(lambda: lp.submit(lambda s: lp.queued_steps, wait=True) == 0, 120.0)
        assert lp.steps == MAX_QUEUED_STEPS  # the rest were dropped, not run later
        for _ in range(2000):
            lp.step_once(10)
        lp.reset()
        t = settle(lp, 0)
        assert t == 0.0 and lp.submit(lambda s: lp.queued_steps, wait=True) == 0
        steps = lp.steps
        for _ in range(5):
            lp.submit(lambda sim: None, wait=True)
        assert lp.steps == steps and sim_time(lp) == 0.0  # nothing left runs after the reset
        lp.step_once(500)
        lp.pause()  # drops what waits
        lp.submit(lambda sim: None, wait=True)
        assert lp.submit(lambda s: lp.queued_steps, wait=True) == 0
        assert lp.steps < steps + 500  # some ran before the pause, not all
        lp.step_once(500)
        lp.resume()  # runs on the clock: the queued steps do not override it
        lp.submit(lambda sim: None, wait=True)
        t0, steps = sim_time(lp), lp.steps
        clock.advance(0.1)
        t1 = settle(lp, steps + 100)
        assert lp.steps == steps + 100 and t1 - t0 == pytest.approx(0.1, abs=5e-4)
    finally:
        lp.stop()
