"""The loop's timeline and comparison: scrub pauses at a kept moment, stepping on
from it is a branch that repeats the original when nothing changed, robot B is a copy of A
that the board can edit apart, pushes act on both, ending keeps the robot picked."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from wbmc.loop import SimLoop
from wbmc.scene import simulation_from_scene

STAND = Path(__file__).resolve().parents[1] / "scenes" / "push_recovery.toml"
DT = 1e-3


def _until(loop: SimLoop, done, timeout: float = 60.0):  # noqa: ANN001, ANN202
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        snap = loop.snapshot()
        if done(snap):
            return snap
        time.sleep(0.01)
    raise AssertionError(f"timed out; last snapshot at t = {loop.snapshot().sim_time}")


def _steps(loop: SimLoop, n: int) -> None:
    """``n`` single steps, and wait until they are done (counted, not timed; at most 1000
    wait at a time)."""
    while n > 0:
        loop.step_once(min(n, 1000))
        n -= 1000
        loop.submit(lambda sim: None, wait=True)
        _until(loop, lambda s: loop.submit(lambda sim: loop.queued_steps, wait=True) == 0)


def _qpos(loop: SimLoop, robot: str = "a") -> np.ndarray:
    if robot == "b":
        return loop.submit(lambda sim: loop.b.sim.data.qpos.copy(), wait=True)
    return loop.submit(lambda sim: sim.data.qpos.copy(), wait=True, robots="a")


@pytest.fixture
def loop():  # noqa: ANN201
    lp = SimLoop(simulation_from_scene(STAND), pacing="fast")
    lp.pause()
    lp.start()
    yield lp
    lp.stop()


def _reference(ticks: int) -> list[np.ndarray]:
    sim = simulation_from_scene(STAND)
    out = [sim.data.qpos.copy()]
    for _ in range(ticks):
        sim.step()
        out.append(sim.data.qpos.copy())
    return out


def test_scrub_shows_a_kept_moment_and_resume_repeats_the_original(loop: SimLoop) -> None:
    ref = _reference(1300)
    _steps(loop, 1200)
    assert np.array_equal(_qpos(loop), ref[1200])
    loop.scrub(1.037)  # during the scene's first push (1.0 s, 0.1 s)
    snap = _until(loop, lambda s: s.in_past)
    assert snap.paused and snap.sim_time == pytest.approx(1.037, abs=DT / 2)
    assert snap.history_span[0] == 0.0 and snap.history_span[1] == pytest.approx(1.2)
    assert snap.last is not None and snap.last.pushes  # the push in progress, shown
    assert np.array_equal(_qpos(loop), ref[1037])
    _steps(loop, 263)  # on from there, nothing changed: the original again, bit for bit
    assert np.array_equal(_qpos(loop), ref[1300])
    assert not loop.snapshot().in_past


def test_scrub_refuses_what_is_not_a_time(loop: SimLoop) -> None:
    for bad in (float("nan"), float("inf"), "1.0", None):
        with pytest.raises(ValueError, match="timeline"):
            loop.scrub(bad)  # type: ignore[arg-type]


def test_b_is_a_copy_of_a_that_the_board_edits_apart(loop: SimLoop) -> None:
    _steps(loop, 900)
    loop.compare()
    snap = _until(loop, lambda s: s.b is not None)
    assert snap.b.sim_time == snap.sim_time and np.array_equal(snap.b.xpos, snap.xpos)
    _steps(loop, 50)
    assert np.array_equal(_qpos(loop, "b"), _qpos(loop, "a"))  # same settings: identical
    loop.edit("b")
    loop.submit(lambda sim: sim.attractor("mom_j").update(enabled=False))  # the board: B
    loop.submit(lambda sim: sim.add_push("DWYTorso", np.array([0, 60.0, 0]), 0.1), robots="all")
    _steps(loop, 300)  # the scene's push at 1.0 s and the user's act on both
    snap = loop.snapshot()
    assert snap.editing == "b"
    assert snap.attractor("mom_j").values["enabled"] is True
    assert snap.b.attractor("mom_j").values["enabled"] is False
    assert not np.array_equal(_qpos(loop, "b"), _qpos(loop, "a"))
    a_pushed = loop.submit(lambda sim: len(sim.pushes), wait=True, robots="a")
    b_pushed = loop.submit(lambda sim: len(loop.b.sim.pushes), wait=True)
    assert a_pushed == b_pushed
    qpos_b = _qpos(loop, "b")
    loop.end_compare("b")
    snap = _until(loop, lambda s: s.b is None)
    assert snap.attractor("mom_j").values["enabled"] is False  # B is the robot now
    assert np.array_equal(_qpos(loop), qpos_b) and snap.editing == "a"


def test_scrub_moves_both_robots_and_reset_ends_the_comparison(loop: SimLoop) -> None:
    _steps(loop, 200)
    loop.compare()
    _steps(loop, 300)
    loop.scrub(0.35)
    snap = _until(loop, lambda s: s.in_past)
    assert snap.sim_time == pytest.approx(0.35) and snap.b.sim_time == pytest.approx(0.35)
    loop.scrub(0.05)  # before B existed: both at the first moment both keep
    snap = _until(loop, lambda s: s.sim_time < 0.3)
    assert snap.history_span[0] == pytest.approx(0.2)
    assert snap.sim_time == pytest.approx(0.2) and snap.b.sim_time == pytest.approx(0.2)
    loop.reset()
    snap = _until(loop, lambda s: s.b is None and s.sim_time == 0.0)
    assert snap.history_span == (0.0, 0.0)


def test_a_change_in_the_past_waits_and_the_branch_starts_with_it(loop: SimLoop) -> None:
    def gain(snap) -> float:  # noqa: ANN001
        return snap.attractor("mom_j").values["gain"]

    ref = _reference(1100)
    _steps(loop, 1200)
    g0 = gain(loop.snapshot())
    loop.scrub(0.5)
    _until(loop, lambda s: s.in_past)
    loop.submit(lambda sim: sim.attractor("mom_j").update(gain=3.0))  # the board: A
    snap = _until(loop, lambda s: gain(s) == 3.0)
    assert snap.in_past and snap.settings_pending and snap.paused  # the future kept
    assert snap.history_span == (0.0, pytest.approx(1.2))
    loop.scrub(1.1)  # another moment: its own settings, the change dropped
    snap = _until(loop, lambda s: abs(s.sim_time - 1.1) < DT / 2)
    assert snap.in_past and not snap.settings_pending and gain(snap) == g0
    assert np.array_equal(_qpos(loop), ref[1100])
    loop.scrub(0.5)
    _until(loop, lambda s: abs(s.sim_time - 0.5) < DT / 2)
    loop.submit(lambda sim: sim.attractor("mom_j").update(gain=3.0))
    _until(loop, lambda s: s.settings_pending)
    _steps(loop, 100)  # Step (or Resume): the branch, with the change
    snap = loop.snapshot()
    assert not snap.in_past and not snap.settings_pending and gain(snap) == 3.0
    assert snap.history_span[1] == pytest.approx(0.6)  # the old future dropped
    sim = simulation_from_scene(STAND)  # the same change at 0.5 s, headless
    for k in range(600):
        if k == 500:
            sim.attractor("mom_j").update(gain=3.0)
        sim.step()
    assert np.array_equal(_qpos(loop), sim.data.qpos)
    loop.scrub(0.55)  # the branch's own moments, with the change in force
    snap = _until(loop, lambda s: s.in_past)
    assert gain(snap) == 3.0 and not snap.settings_pending
