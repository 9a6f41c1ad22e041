"""The loop step in C++ (wbmc.fast_step, cpp/loop_step.hpp) against the Python step: every
scene's trajectory, torques, contacts, status and history moments bit for bit, a user's push
mid-run, a scrub and a branch, a logger's ticks, and the GIL released during a long call."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from wbmc import fast_step
from wbmc.loop import SimLoop
from wbmc.scene import list_scenes, simulation_from_scene
from wbmc.sim import Simulation

pytestmark = pytest.mark.skipif(
    bool(fast_step.library_reason()), reason=f"no loop step: {fast_step.library_reason()}"
)

# sim time run per scene [s]: past every event of the scenes with pushes and holds
SECONDS = {"push_recovery": 3.3, "push_step": 2.5, "waist_push": 3.7, "quadruped_push": 2.5}
# the scenes whose ticks the loop step runs (the stepping attractor's swings too: stand,
# push_step); the others need Python: a fixed base, a known force, joints outside the WBMC
# (waist_push)
FAST = {"bent_knees", "gc_only", "mineff_alone", "no_jlim", "no_momj", "push_recovery",
        "push_step", "stand", "quadruped", "quadruped_push", "reach"}  # fmt: skip


def make_loop(path: Path, fast: bool, on_step=None) -> SimLoop:
    sim = simulation_from_scene(path)
    sim.loop_step = fast
    return SimLoop(sim, pacing="fast", on_step=on_step)


def run_until(loop: SimLoop, t_end: float, batch: int = 10) -> None:
    """Step as the loop thread does (batches of ``batch`` ticks), in this thread."""
    while loop.sim.time < t_end - 1e-9 and loop.sim.status.ok:
        if not loop._steps(batch):
            break


def assert_same(a: SimLoop, b: SimLoop) -> None:
    """The two loops' robots in the same state, with the same last result and history."""
    sa, sb = a.sim, b.sim
    assert a.steps == b.steps
    for name in ("qpos", "qvel", "qacc", "ctrl", "act", "xfrc_applied", "sensordata"):
        assert np.array_equal(getattr(sa.data, name), getattr(sb.data, name)), name
    assert sa.data.time == sb.data.time
    assert sa.status == sb.status
    assert sa.last_contacts == sb.last_contacts
    assert sa._last_time == sb._last_time
    assert np.array_equal(sa.pre_step_state, sb.pre_step_state)
    assert len(sa.pushes) == len(sb.pushes)
    assert sa._pushed_last_tick == sb._pushed_last_tick
    for name in ("_last_touch", "_touch_z"):  # the estimator's memory (none: a fixed base)
        assert getattr(sa.contacts, name, None) == getattr(sb.contacts, name, None)
    ra, rb = a._last, b._last
    assert (ra is None) == (rb is None)
    if ra is not None:
        assert_same_result(ra, rb)
    ma, mb = list(a.history.moments), list(b.history.moments)
    assert [m.tick for m in ma] == [m.tick for m in mb]
    for x, y in zip(ma, mb, strict=True):
        assert x.time == y.time and x.restep == y.restep
        assert np.array_equal(x.mj_state, y.mj_state), x.tick
        assert x.last_contacts == y.last_contacts and x.touch == y.touch
        assert x.status == y.status and x.last_time == y.last_time
        assert x.pushed_last_tick == y.pushed_last_tick and len(x.pushes) == len(y.pushes)
        assert len(x.compiled or ()) == len(y.compiled or ())
        for u, v in zip(x.compiled or (), y.compiled or (), strict=True):
            assert np.array_equal(u, v)


def assert_same_result(ra, rb) -> None:
    for name in ("tau_gc", "tau_total", "tau_cmd", "saturated"):
        assert np.array_equal(getattr(ra.out, name), getattr(rb.out, name)), name
    assert list(ra.out.tau_attractors) == list(rb.out.tau_attractors)
    for k in ra.out.tau_attractors:
        assert np.array_equal(ra.out.tau_attractors[k], rb.out.tau_attractors[k]), k
    assert ra.state.time == rb.state.time
    assert ra.state.contacts == rb.state.contacts and ra.state.touching == rb.state.touching
    for name in ("q", "v", "hg", "com_world", "mass_matrix"):
        assert np.array_equal(getattr(ra.state, name), getattr(rb.state, name)), name
    assert len(ra.pushes) == len(rb.pushes)
    for (pa, fa), (pb, fb) in zip(ra.pushes, rb.pushes, strict=True):
        assert np.array_equal(pa, pb) and np.array_equal(fa, fb)


@pytest.mark.parametrize("path", list_scenes(), ids=lambda p: p.stem)
def test_every_scene_bit_for_bit(path: Path) -> None:
    fast, ref = make_loop(path, True), make_loop(path, False)
    start = fast.sim.wbmc_start  # (before it every joint is held: Python)
    seconds = SECONDS.get(path.stem, start + 1.2)
    run_until(fast, seconds)
    run_until(ref, seconds)
    assert ref.sim.loop_step_ticks == 0
    if path.stem in FAST:  # the loop step ran most ticks (the others: events, moments)
        after_start = fast.steps - round(start / fast.sim.model.opt.timestep)
        assert fast.sim.loop_step_ticks > 0.8 * after_start, fast.sim.loop_step_reason
    else:
        assert fast.sim.loop_step_reason, "a scene the loop step cannot run says why"
    assert fast.steps >= round(min(seconds, 1.0) / fast.sim.model.opt.timestep) - 1
    assert_same(fast, ref)


def test_a_push_from_the_page_mid_run_and_a_scrub_then_a_branch() -> None:
    path = Path("scenes/reach.toml").resolve()
    loops = [make_loop(path, True), make_loop(path, False)]
    for loop in loops:
        run_until(loop, 0.5)
        loop.submit(lambda s: s.add_push(s.robot.push_body, np.array([35.0, 10.0, 0.0]), 0.15))
        loop._drain_requests()
        run_until(loop, 1.2, batch=7)
    assert loops[0].sim.loop_step_ticks > 0
    assert_same(*loops)
    for loop in loops:  # pause, show a moment of the past, step on from it (a branch)
        loop.pause()
        loop.scrub(0.61)
        loop._drain_requests()
        assert loop.paused and not loop.history.at_end
    assert_same(*loops)
    assert loops[0].sim.time == pytest.approx(0.61, abs=1e-3)
    for loop in loops:
        loop.resume()
        loop._drain_requests()
        run_until(loop, 0.9, batch=10)
    assert_same(*loops)
    assert loops[0].history.at_end


class EveryTick:
    """A logger that looks at every tick (no idle window): the loop step runs one tick per
    call and the result is built for it."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def __call__(self, sim: Simulation, res) -> None:
        self.rows.append((res.state.time, res.out.tau_cmd.copy(), res.state.contacts,
                          sim.data.qpos.copy(), sim.data.ctrl.copy()))  # fmt: skip


class Decimated(EveryTick):
    """A logger that acts every ``period`` [s] of sim time (the recorder's rule) and says
    which ticks it ignores (``idle_window``)."""

    period = 0.01
    last = -np.inf

    def idle_window(self) -> tuple[float, float]:
        return (self.last, self.last + self.period - 1e-9)

    def __call__(self, sim: Simulation, res) -> None:
        t = res.state.time
        if self.last <= t < self.last + self.period - 1e-9:
            return
        self.last = t
        super().__call__(sim, res)


@pytest.mark.parametrize("logger", [EveryTick, Decimated])
def test_a_logger_sees_the_ticks_it_saw(logger) -> None:
    path = Path("scenes/push_recovery.toml").resolve()
    logs = [logger(), logger()]
    loops = [make_loop(path, True, logs[0]), make_loop(path, False, logs[1])]
    for loop in loops:
        run_until(loop, 1.3)
    assert loops[0].sim.loop_step_ticks > 0
    assert_same(*loops)
    fast, ref = logs
    assert len(fast.rows) == len(ref.rows) >= (1300 if logger is EveryTick else 120)
    for x, y in zip(fast.rows, ref.rows, strict=True):
        assert x[0] == y[0] and x[2] == y[2]
        for u, v in zip(x[1:], y[1:], strict=True):
            assert np.array_equal(u, v) if isinstance(u, np.ndarray) else u == v


def test_python_reasons() -> None:
    sim = simulation_from_scene(Path("scenes/push_recovery.toml").resolve())
    assert fast_step.python_reason(sim) == ""
    sim.loop_step = False
    assert "turned off" in fast_step.python_reason(sim)
    sim.loop_step = True
    sim.hold_joints([sim.robot.joint_names[0]], 0.1)
    assert "held" in fast_step.python_reason(sim)
    assert sim.advance(10) == (0, False)


def test_the_gil_is_released_during_a_long_call() -> None:
    """Another thread counts while one call runs 1500 ticks: it counts only if the call let
    go of the GIL (the switch interval set long, so that the thread cannot take the GIL from
    running Python code in between)."""
    sim = simulation_from_scene(Path("scenes/push_recovery.toml").resolve())
    sim.events = sim.pending = []
    count = [0]
    go, stop = threading.Event(), threading.Event()

    def counter() -> None:
        go.wait()
        while not stop.is_set():
            count[0] += 1

    thread = threading.Thread(target=counter)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.5)
    try:
        thread.start()
        go.set()
        before = count[0]
        ticks, _ = sim.advance(1500)
        during = count[0] - before
    finally:
        stop.set()
        sys.setswitchinterval(interval)
        thread.join()
    assert ticks == 1500 and sim.status.ok
    assert during > 0


@pytest.mark.parametrize("how", ["fault", "fall"])
def test_a_fault_and_a_fall_end_the_run_with_the_same_status(how: str) -> None:
    """A controller output made non-finite mid-run (the loop step's tick applies nothing, the
    status words it as the Python step does) and a push that fells the robot (the health
    check's uncommon case, decided in Python)."""
    path = Path("scenes/push_recovery.toml").resolve()
    loops = [make_loop(path, True), make_loop(path, False)]
    for loop in loops:
        run_until(loop, 0.4)
        if how == "fault":
            loop.submit(lambda s: setattr(s.attractor("mom_j"), "gain", float("nan")))
        else:
            loop.submit(lambda s: s.add_push(s.robot.push_body, np.array([0.0, 450.0, 0.0]), 1.0))
        loop._drain_requests()
        run_until(loop, 3.0)
    assert loops[0].sim.loop_step_ticks > 300
    status = loops[0].sim.status
    assert (status.diverged and "not finite" in status.message) if how == "fault" else status.fell
    assert_same(*loops)


def test_without_the_library_the_python_step_runs_and_says_why(monkeypatch) -> None:
    assert fast_step._wbmc_tick.load_mujoco("/nonexistent/libmujoco.so.0")  # (says why)
    monkeypatch.setattr(fast_step, "library_reason", lambda: "MuJoCo 1 is loaded, built for 2")
    assert fast_step.loop_step_status() == "python (MuJoCo 1 is loaded, built for 2)"
    sim = simulation_from_scene(Path("scenes/push_recovery.toml").resolve())
    assert not sim.loop_step and "turned off" in fast_step.python_reason(sim)
    assert sim.advance(10) == (0, False) and sim.step() is not None
    monkeypatch.undo()  # a failed look-up left the loop step usable
    other = simulation_from_scene(Path("scenes/push_recovery.toml").resolve())
    assert other.advance(10) == (10, False)


def test_robots_in_threads_step_as_they_do_alone() -> None:
    """Four simulations stepped at once in four threads (the GIL let go in each call) end
    where one stepped alone does, bit for bit."""
    path = Path("scenes/push_recovery.toml").resolve()
    alone = simulation_from_scene(path)
    while alone.time < 0.6 - 1e-9:
        assert alone.advance(10)[0] or alone.step() is not None
    sims = [simulation_from_scene(path) for _ in range(4)]
    start = threading.Barrier(len(sims))

    def run(sim: Simulation) -> None:
        start.wait()
        while sim.time < 0.6 - 1e-9:
            if not sim.advance(10)[0] and sim.step() is None:
                break

    threads = [threading.Thread(target=run, args=(s,)) for s in sims]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for sim in sims:
        assert sim.loop_step_ticks > 500 and sim.status.ok
        assert np.array_equal(sim.data.qpos, alone.data.qpos)
        assert np.array_equal(sim.data.qvel, alone.data.qvel)
        assert np.array_equal(sim.data.ctrl, alone.data.ctrl)


def test_a_comparison_steps_robot_b_bit_for_bit() -> None:
    """Robot B of a comparison, with a setting of its own, stepped in lockstep with A."""
    path = Path("scenes/push_recovery.toml").resolve()
    loops = [make_loop(path, True), make_loop(path, False)]
    for loop in loops:
        run_until(loop, 0.3)
        loop.compare()
        loop.edit("b")
        loop.submit(lambda s: setattr(s.attractor("mom_j"), "gain", 4.0))
        loop._drain_requests()
        run_until(loop, 1.4, batch=10)
    fast, ref = loops
    assert fast.b is not None and ref.b is not None
    assert fast.b.sim.loop_step_ticks > 500
    assert_same(fast, ref)
    sa, sb = fast.b.sim, ref.b.sim
    assert sa.time == sb.time == fast.sim.time
    for name in ("qpos", "qvel", "ctrl"):
        assert np.array_equal(getattr(sa.data, name), getattr(sb.data, name)), name
    assert not np.array_equal(sa.data.qpos, fast.sim.data.qpos)  # (B's own setting)
    assert_same_result(fast.b.last, ref.b.last)
    assert [m.tick for m in fast.b.history.moments] == [m.tick for m in ref.b.history.moments]
    for x, y in zip(fast.b.history.moments, ref.b.history.moments, strict=True):
        assert np.array_equal(x.mj_state, y.mj_state)


def test_the_clock_is_read_for_a_sample_of_calls() -> None:
    """An untimed call leaves the last tick's controller time as it was; a timed one sets it;
    the loop times one call in ``TIMED_EVERY`` of robot A's (the status line's medians)."""
    from wbmc.loop_ticks import TIMED_EVERY

    loop = make_loop(Path("scenes/stand.toml").resolve(), True)
    sim = loop.sim
    run_until(loop, sim.wbmc_start + 0.05)
    sim.last_tick_ns = -7
    assert sim.advance(3, None, timed=False)[0] == 3 and sim.last_tick_ns == -7
    assert sim.advance(3, None, timed=True)[0] == 3 and sim.last_tick_ns > 0
    calls, timed = loop.calls, len(loop._step_ns)
    for _ in range(4 * TIMED_EVERY):
        assert loop._steps(1) == 1
    assert loop.calls == calls + 4 * TIMED_EVERY
    assert len(loop._step_ns) == len(loop._tick_ns) == timed + 4


def test_a_snapshots_torques_are_its_own() -> None:
    """The page's last tick (TickView) holds copies of the compiled tick's rows: the next
    calls write new rows, the view keeps the torques it was made with."""
    from wbmc.snapshot import TickView
    from wbmc.torque_rows import TorqueRows

    loop = make_loop(Path("scenes/stand.toml").resolve(), True)
    run_until(loop, loop.sim.wbmc_start + 0.05)
    res = loop._last
    assert isinstance(res.out.tau_attractors, TorqueRows)
    view = TickView.of(res)
    kept = {k: v.copy() for k, v in res.out.tau_attractors.items()}
    assert list(view.tau_attractors) == list(kept)
    res.out.tau_attractors._rows[...] = np.nan  # (what a later write into the rows would do)
    for k, v in kept.items():
        assert np.array_equal(view.tau_attractors[k], v), k
