"""The compiled attractors' memory between ticks (FootLanding's touchdown poses) read and
restored through :meth:`wbmc.compiled.CompiledTick.memory` / :meth:`~CompiledTick.set_memory`:
a restore makes the next ticks bit for bit the ones after the save (what a rewind needs), on
the stand scene with a lifted foot (driven tick by tick) and in the closed loop with a push
that lifts a foot; a wrong count or size raises naming the slot."""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from wbmc import compiled
from wbmc.attractors import swing_foot
from wbmc.controller import WbmcController
from wbmc.scene import simulation_from_scene
from wbmc.sim import Simulation

pytestmark = pytest.mark.skipif(
    not compiled.available(),
    reason=f"the compiled tick is not installed ({compiled.IMPORT_ERROR}): {compiled.HOW_TO_BUILD}",
)

STAND = Path(__file__).resolve().parent.parent / "scenes" / "stand.toml"
BOTH = ("l_sole", "r_sole")
PER_SOLE = 17  # [known, position (3), rotation (9), landed, where it landed (3)]


def _settled() -> Simulation:
    sim = simulation_from_scene(STAND)
    for _ in range(200):
        assert sim.step() is not None
    return sim


def _foot_land_slot(ctrl: WbmcController) -> int:
    tick = ctrl.compiled
    assert tick is not None
    kinds = [slot.attractor.kind for slot in tick.slots]
    return kinds.index("foot_land")


def _lifted(sim: Simulation, dz: float) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) of the settled state with the right leg bent by ``dz`` (a lifted right sole)."""
    c = sim.robot
    names = c.joint_names
    q = c.q_from_mj(sim.data.qpos)
    v = c.v_from_mj(sim.data.qpos, sim.data.qvel)
    bend = np.zeros(c.nv)
    bend[6 + names.index("RHipSag")] = -dz
    bend[6 + names.index("RKneeSag")] = 2 * dz
    return pin.integrate(c.pin, q, bend), v


def test_memory_layout_is_the_touchdown_poses() -> None:
    sim = _settled()
    ctrl = sim.controller
    tick = ctrl.compiled
    assert tick is not None
    mem = tick.memory()
    assert len(mem) == len(tick.slots)
    slot = _foot_land_slot(ctrl)
    for i, m in enumerate(mem):
        assert m.dtype == np.float64
        if tick.slots[i].attractor.kind == "swing_foot":  # (tests/test_compiled_swing.py)
            assert m.size == swing_foot.MEMORY_SIZE
        elif i != slot:
            assert m.size == 0, tick.slots[i].attractor.kind
    fl = mem[slot].reshape(2, PER_SOLE)
    # the last tick stood on both soles: each touchdown is the sole's pose now (pinocchio)
    c = sim.robot
    q = c.q_from_mj(sim.data.qpos)
    data = c.pin.createData()
    pin.framesForwardKinematics(c.pin, data, q)
    for k, site in enumerate(BOTH):
        oMf = data.oMf[c.pin.getFrameId(site)]
        assert fl[k, 0] == 1.0
        # the sim's last tick saw the state before its mj_step: within a step's motion
        np.testing.assert_allclose(fl[k, 1:4], oMf.translation, atol=1e-4)
        np.testing.assert_allclose(fl[k, 4:13].reshape(3, 3), oMf.rotation, atol=1e-3)
        assert not fl[k, 13:].any()  # (stand holds no support where it landed: creep off)
    mem[slot][:] = -1.0  # a copy: the controller's memory is untouched
    assert tick.memory()[slot][0] == 1.0
    ctrl.reset(sim.data.qpos[c.mj_qpos_idx])  # forgotten: zeros
    assert not tick.memory()[slot].any()


def test_restore_gives_the_same_torques_bit_for_bit() -> None:
    sim = _settled()
    ctrl = sim.controller
    tick = ctrl.compiled
    assert tick is not None
    slot = _foot_land_slot(ctrl)
    q_lift, v = _lifted(sim, 0.03)
    q_land, _ = _lifted(sim, 0.06)  # the right sole lands elsewhere: its memory moves
    t = sim.time
    saved = tick.memory()
    after_save = ctrl(q_lift, v, BOTH, t, touching=("l_sole",))
    tau_after_save = after_save.tau_cmd.copy()
    assert np.abs(after_save.tau_attractors["foot_land"]).max() > 1e-3  # it acts
    ctrl(q_land, v, BOTH, t + 0.001, touching=BOTH)
    moved = tick.memory()
    assert not np.array_equal(moved[slot], saved[slot])
    differs = ctrl(q_lift, v, BOTH, t + 0.002, touching=("l_sole",)).tau_cmd.copy()
    assert not np.array_equal(differs, tau_after_save)  # the memory matters
    tick.set_memory(saved)
    again = ctrl(q_lift, v, BOTH, t, touching=("l_sole",))
    assert np.array_equal(again.tau_cmd, tau_after_save)
    for name in after_save.tau_attractors:
        assert np.array_equal(again.tau_attractors[name], after_save.tau_attractors[name]), name
    # a fresh controller of the same scene given the memory: the same torques too
    other = simulation_from_scene(STAND).controller
    assert other.compiled is not None
    other.compiled.sync(other.attractors)  # (its slots built, as a first tick would)
    other.compiled.set_memory(saved)
    fresh = other(q_lift, v, BOTH, t, touching=("l_sole",))
    assert np.array_equal(fresh.tau_cmd, tau_after_save)


def _save(sim: Simulation) -> dict:
    data = mujoco.MjData(sim.model)
    mujoco.mj_copyData(data, sim.model, sim.data)
    est = sim.contacts
    ctrl = sim.controller
    assert ctrl.compiled is not None
    return {
        "data": data,
        "sim": copy.deepcopy(
            {
                k: getattr(sim, k)
                for k in (
                    "pushes",
                    "known_forces",
                    "_pushed_last_tick",
                    "status",
                    "last_contacts",
                    "_last_time",
                    "pending",
                )
            }
        ),  # fmt: skip
        "est": (list(est._last_touch), list(est._touch_z)),
        "ctrl": (copy.deepcopy(ctrl.holds), ctrl.q_hold.copy(), ctrl.wbmc_on),
        "mem": ctrl.compiled.memory(),
    }


def _restore(sim: Simulation, saved: dict, memory: bool = True) -> None:
    mujoco.mj_copyData(sim.data, sim.model, saved["data"])
    for k, v in copy.deepcopy(saved["sim"]).items():
        setattr(sim, k, v)
    sim.contacts._last_touch, sim.contacts._touch_z = (list(x) for x in saved["est"])
    ctrl = sim.controller
    holds, q_hold, on = saved["ctrl"]
    ctrl.holds, ctrl.q_hold, ctrl.wbmc_on = copy.deepcopy(holds), q_hold.copy(), on
    if memory:
        assert ctrl.compiled is not None
        ctrl.compiled.set_memory(saved["mem"])


def _run(sim: Simulation, ticks: int) -> tuple[np.ndarray, set[tuple[str, ...]]]:
    taus, touching = [], set()
    for _ in range(ticks):
        res = sim.step()
        assert res is not None, sim.status.message
        taus.append(res.out.tau_cmd.copy())
        touching.add(res.state.touching)
    return np.array(taus), touching


def test_closed_loop_rewind_is_bit_for_bit() -> None:
    """A lateral push lifts a foot; a save in single support, 300 ticks, a restore, the same
    300 ticks again: every torque equal bit for bit. Restoring all but the memory (zeros: no
    touchdown known) changes the very next tick: the memory is part of the state."""
    sim = _settled()
    sim.add_push("DWYTorso", np.array([0.0, 100.0, 0.0]), 0.1)
    lifted = 0
    for _ in range(400):  # until a sole is lifted for 3 ticks (the push tips the robot)
        res = sim.step()
        assert res is not None
        lifted = lifted + 1 if len(res.state.touching) < 2 else 0
        if lifted == 3:
            break
    assert lifted == 3, "the push lifted no foot"
    saved = _save(sim)
    first, touching = _run(sim, 300)
    assert len(touching) > 1  # the support changed during the run (the memory moved)
    mem_later = sim.controller.compiled.memory()
    _restore(sim, saved)
    second, _ = _run(sim, 300)
    assert np.array_equal(first, second)
    now = sim.controller.compiled.memory()
    assert all(np.array_equal(a, b) for a, b in zip(mem_later, now, strict=True))
    _restore(sim, saved, memory=False)  # no touchdown known: the lifted sole is left alone
    sim.controller.compiled.set_memory([np.zeros_like(m) for m in saved["mem"]])
    third, _ = _run(sim, 300)
    assert not np.array_equal(first[0], third[0])


def test_wrong_memory_raises_naming_the_slot() -> None:
    sim = _settled()
    tick = sim.controller.compiled
    assert tick is not None
    mem = tick.memory()
    slot = _foot_land_slot(sim.controller)
    with pytest.raises(ValueError, match=r"expected one vector per slot"):
        tick.set_memory(mem[:-1])
    short = list(mem)
    short[slot] = mem[slot][:-1]
    with pytest.raises(ValueError, match=rf"slot {slot} \(foot_land\): expected 34 values, got 33"):
        tick.set_memory(short)
    other = 0 if slot != 0 else 1
    extra = list(mem)
    extra[other] = np.zeros(3)
    with pytest.raises(ValueError, match=rf"slot {other} \(\w+\): expected 0 values, got 3"):
        tick.set_memory(extra)
    flag = [m.copy() for m in mem]
    flag[slot][PER_SOLE] = 0.5
    with pytest.raises(ValueError, match=r"foot_land\.memory: sole 1's known flag must be 0 or 1"):
        tick.set_memory(flag)
    flag = [m.copy() for m in mem]
    flag[slot][13] = 2.0
    with pytest.raises(ValueError, match=r"foot_land\.memory: sole 0's landed flag must be 0 or 1"):
        tick.set_memory(flag)
    kept = tick.memory()  # nothing changed
    assert all(np.array_equal(a, b) for a, b in zip(mem, kept, strict=True))
