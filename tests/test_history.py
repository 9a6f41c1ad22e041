"""The history: any kept tick restored bit for bit, a branch with nothing changed
repeats the original, a twin stays identical to its original, the memory stays bounded."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wbmc.history import EVERY_TICKS, History, capture, restore, twin
from wbmc.scene import simulation_from_scene
from wbmc.sim import Simulation

SCENES = Path(__file__).resolve().parents[1] / "scenes"
TICKS = 1300  # 1.3 s: the scene's first push (1.0 s, 0.1 s) and its recovery


def _state(sim: Simulation) -> np.ndarray:
    d = sim.data
    pushes = [x for p in sim.pushes for x in (p.start, p.duration, *p.force_world)]
    return np.concatenate([[d.time], d.qpos, d.qvel, d.ctrl, d.qacc_warmstart, pushes])


def _inputs(sim: Simulation, history: History, tick: int) -> bool:
    """What a user does between two ticks, at fixed ticks: a weight, a push, a target."""
    if tick == 1100:
        sim.attractor("mom_j").update(weight=0.4)
    elif tick == 1203:
        sim.add_push("DWYTorso", np.array([0.0, 30.0, 0.0]), 0.05)
    else:
        return False
    history.after_requests(sim)
    return True


def _run(
    sim: Simulation, history: History, ticks: int, start: int = 0, states: list | None = None
) -> list[np.ndarray]:
    """``ticks - start`` ticks; ``states`` (the state after each tick, the inputs made
    between two ticks included) is appended to."""
    states = [] if states is None else states
    for k in range(start, ticks):
        if _inputs(sim, history, k) and len(states) > k:
            states[k] = _state(sim)  # (a push is part of the state after the input)
        assert sim.step() is not None, sim.status.message
        history.after_step(sim)
        states.append(_state(sim))
    return states


@pytest.fixture(scope="module")
def recorded() -> tuple[Simulation, History, list[np.ndarray]]:
    sim = simulation_from_scene(SCENES / "push_recovery.toml")
    history = History()
    history.start(sim)
    states = _run(sim, history, TICKS, states=[_state(sim)])  # states[k]: after k ticks
    return sim, history, states


def test_the_loop_is_deterministic(recorded) -> None:
    _, _, states = recorded
    sim = simulation_from_scene(SCENES / "push_recovery.toml")
    again = History()
    again.start(sim)
    states2 = _run(sim, again, TICKS, states=[_state(sim)])
    assert all(np.array_equal(a, b) for a, b in zip(states, states2, strict=True))


@pytest.mark.parametrize("tick", [0, 1, 9, 10, 537, 1050, 1100, 1101, 1203, 1250, TICKS])
def test_any_kept_tick_is_restored_exactly(recorded, tick: int) -> None:
    sim, history, states = recorded
    history.seek(sim, tick, sim.step)
    assert history.tick == tick
    assert np.array_equal(_state(sim), states[tick])  # MuJoCo's state and the pushes
    # the settings in force then: MomJ's weight changed at tick 1100, before its tick 1101
    assert sim.attractor("mom_j").weight == (0.4 if tick >= 1100 else 1.0)


def test_a_branch_with_nothing_changed_repeats_the_original(recorded) -> None:
    sim, history, states = recorded
    history.seek(sim, 1047, sim.step)  # in the middle of the scene's push
    branch = _run(sim, history, TICKS, start=1047, states=[None] * 1048)  # the same inputs
    assert all(np.array_equal(a, b) for a, b in zip(branch[1048:], states[1048:], strict=True))
    assert history.moments[-1].tick == TICKS


def test_a_branch_with_a_change_differs_and_drops_the_old_future() -> None:
    sim = simulation_from_scene(SCENES / "push_recovery.toml")
    history = History()
    history.start(sim)
    states = _run(sim, history, 1200, states=[_state(sim)])
    history.seek(sim, 1020, sim.step)
    assert np.array_equal(_state(sim), states[1020])
    sim.attractor("mom_j").update(enabled=False)  # "what if MomJ were off at this push?"
    history.after_requests(sim)
    assert history.pending and history.moments[-1].tick == 1200  # kept until the branch
    sim.step()
    history.after_step(sim)
    assert not history.pending and history.moments[-1].tick == 1020  # the branch, with it
    for _ in range(99):
        sim.step()
        history.after_step(sim)
    assert not np.array_equal(_state(sim), states[1120])
    assert history.moments[-1].tick == 1120
    assert [m.tick for m in history.moments] == sorted(m.tick for m in history.moments)


def test_a_twin_stays_identical_and_parts_on_a_change(recorded) -> None:
    sim, history, states = recorded
    history.seek(sim, 1030, sim.step)
    b = twin(sim, history.tick)
    assert b is not sim and b.attractors[0] is not sim.attractors[0]
    assert np.array_equal(_state(b), states[1030])
    for k in range(1030, 1100):
        sim.step()
        b.step()
        assert np.array_equal(_state(b), _state(sim)), f"tick {k}"
    b.attractor("mom_j").update(weight=0.0)  # B's settings only
    assert sim.attractor("mom_j").weight == 1.0
    for _ in range(50):
        sim.step()
        b.step()
    assert not np.array_equal(_state(b), _state(sim))


def test_restore_puts_back_a_captured_moment() -> None:
    sim = simulation_from_scene(SCENES / "stand.toml")
    for _ in range(25):
        sim.step()
    moment = capture(sim, 25)
    after = [_state(sim)]
    for _ in range(30):
        sim.step()
        after.append(_state(sim))
    restore(sim, moment)
    assert np.array_equal(_state(sim), after[0])
    for i in range(30):
        sim.step()
        assert np.array_equal(_state(sim), after[i + 1])


def test_the_history_keeps_its_span_and_bounds_its_memory() -> None:
    sim = simulation_from_scene(SCENES / "stand.toml")
    history = History(span_s=0.5)
    history.start(sim)
    for _ in range(2000):
        sim.step()
        history.after_step(sim)
    t0, t1 = history.span
    assert t1 == pytest.approx(2.0) and 0.5 <= t1 - t0 <= 0.5 + EVERY_TICKS * 1e-3 + 1e-9
    assert len(history) <= 0.5 / 1e-3 / EVERY_TICKS + 2
    per_moment = history.nbytes / len(history)
    assert 5_000 < per_moment < 9_000  # the README's figures: 6.0-8.2 KB per COMAN moment
    # the past before the span is gone: a seek to tick 0 is clamped to the span's first moment
    history.seek(sim, 0, sim.step)
    assert sim.data.time == pytest.approx(t0, abs=1e-9) and t0 > 1.0  # not tick 0


@pytest.mark.parametrize("scene", ["stand", "push_step", "push_recovery"])
def test_the_memory_figure_is_what_python_allocates(scene: str) -> None:
    """3 s of each scene: the stepping's memory (stand, push_step: a step) included."""
    import gc
    import tracemalloc

    sim = simulation_from_scene(SCENES / f"{scene}.toml")
    history = History()
    gc.collect()  # empties the free lists: an object reused from one is not traced
    tracemalloc.start()
    try:
        history.start(sim)
        before = tracemalloc.get_traced_memory()[0]
        for _ in range(3000):
            sim.step()
            history.after_step(sim)
        traced = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert traced / history.nbytes == pytest.approx(1.0, abs=0.10)  # the estimate holds


def test_a_realism_change_between_two_moments_is_a_moment() -> None:
    """A knob changed at tick 23 (the torque bias): ticks 25 and 29, between that change and
    the next 10-tick moment, are shown again as they ran, bit for bit."""
    from dataclasses import replace

    sim = simulation_from_scene(SCENES / "push_recovery.toml")
    history = History()
    history.start(sim)
    states = [_state(sim)]
    for k in range(40):
        if k == 23:
            sim.set_realism(replace(sim.realism.settings, torque_bias_nm=2.0, seed=3))
            history.after_requests(sim)
        sim.step()
        history.after_step(sim)
        states.append(_state(sim))
    assert 23 in [m.tick for m in history.moments]  # (kept: the 10-tick ones are not enough)
    for tick in (25, 29, 22, 35):
        history.seek(sim, tick, sim.step)
        assert np.array_equal(_state(sim), states[tick]), tick
        assert sim.realism.settings.torque_bias_nm == (2.0 if tick >= 23 else 0.0)


def test_a_joint_table_changed_in_place_between_two_moments_is_a_moment() -> None:
    """MinEff's ``joint_weights`` (a {joint: value} table) edited in place at tick 13, with no
    assignment to the attractor: the history sees the change of settings and keeps a moment
    there; ticks after it are shown again with the new table, bit for bit."""
    sim = simulation_from_scene(SCENES / "push_recovery.toml")
    history = History()
    history.start(sim)
    states = [_state(sim)]
    table = sim.attractor("min_eff").joint_weights
    for k in range(30):
        if k == 13:
            table["LKneeSag"] = 40.0
            history.after_requests(sim)
        sim.step()
        history.after_step(sim)
        states.append(_state(sim))
    assert 13 in [m.tick for m in history.moments]  # (not a 10-tick moment)
    history.seek(sim, 17, sim.step)
    assert np.array_equal(_state(sim), states[17])
    assert sim.attractor("min_eff").joint_weights.get("LKneeSag") == 40.0


def test_moments_every_50_ticks_show_any_tick_between_them_exactly() -> None:
    """A history with a moment every 50 ticks (a classroom robot's): ticks between two moments
    and on one are shown again bit for bit, replayed from the moment before them; a twin of
    such a history keeps its cadence."""
    sim = simulation_from_scene(SCENES / "push_recovery.toml")
    history = History(every=50)
    history.start(sim)
    states = _run(sim, history, TICKS, states=[_state(sim)])
    ticks = [m.tick for m in history.moments]
    assert ticks[:4] == [0, 50, 100, 150] and len(ticks) == TICKS // 50 + 1 + 2  # (+ 2 inputs)
    for tick in (1, 49, 50, 1099, 1101, 1240, TICKS):
        history.seek(sim, tick, sim.step)
        assert np.array_equal(_state(sim), states[tick]), tick
    assert twin(sim, history.tick) is not None
    from wbmc.history import Twin

    assert Twin.of(sim, history, None).history.every == 50


def test_runtime_memories_are_copied_deeply() -> None:
    """The moments' copy of an attractor's runtime memory equals deepcopy's and shares
    nothing with the original (nested dicts, tuples, lists, arrays; other types through
    deepcopy)."""
    import copy
    from collections import namedtuple

    from wbmc.history import _deep

    pair = namedtuple("pair", "a b")
    value = {"touchdown": {"l_sole": (np.zeros(3), np.eye(3))}, "steps": 2, "xi": np.ones(2),
             "key": ("l_sole", "r_sole"), "trail": [np.zeros(2), 1.5], "p": pair(np.ones(1), 2),
             "phase": "swing", "t": np.float64(0.5), "none": None}  # fmt: skip
    copied = _deep(value)
    expected = copy.deepcopy(value)
    assert copied.keys() == expected.keys() and type(copied["p"]) is pair
    value["touchdown"]["l_sole"][0][:] = 7.0
    value["xi"][0] = 7.0
    value["trail"][0][:] = 7.0
    value["p"].a[0] = 7.0
    assert np.array_equal(copied["touchdown"]["l_sole"][0], np.zeros(3))
    assert np.array_equal(copied["xi"], np.ones(2)) and np.array_equal(copied["p"].a, np.ones(1))
    assert np.array_equal(copied["trail"][0], np.zeros(2)) and copied["trail"][1] == 1.5
    assert copied["key"] == ("l_sole", "r_sole") and copied["steps"] == 2 and copied["t"] == 0.5
