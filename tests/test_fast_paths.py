"""The per-tick work moved into C++ gives what the Python it replaces
gives, bit for bit: the tick on arrays bound once (``CompiledTick.run_bound``), the ctrl set by
the compiled tick, the contact estimator's update (``SoleSensors``) and the health check's
common case (``HealthCheck.clearly_ok``: True only when the Python checks find nothing)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from wbmc import compiled
from wbmc.contacts import SoleContacts
from wbmc.scene import simulation_from_scene
from wbmc.sim import SimStatus, Simulation

pytestmark = pytest.mark.skipif(
    not compiled.available(),
    reason=f"the compiled tick is not installed ({compiled.IMPORT_ERROR}): {compiled.HOW_TO_BUILD}",
)

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def _stand(ticks: int = 200) -> Simulation:
    sim = simulation_from_scene(SCENES / "stand.toml")
    for _ in range(ticks):
        assert sim.step() is not None
    return sim


def test_bound_tick_equals_the_converted_tick() -> None:
    sim = _stand()
    tick = sim.controller.compiled
    assert tick is not None
    _, _, qpos, qvel = sim._views()
    contacts, touching = sim.last_contacts, sim.last_contacts
    a = tick.run(qpos, qvel, contacts, touching, None, True, True)
    b = tick.run_bound(qpos, qvel, True, contacts, touching, True)
    assert tick._bound[0] is qpos  # read in place
    for x, y in zip(a[:3], b[:3], strict=True):
        assert np.array_equal(x, y)
    assert a[3] is b[3] is True
    # pinocchio coordinates, and arrays that cannot be read in place (a strided view)
    c = sim.robot
    q, v = c.q_from_mj(sim.data.qpos), c.v_from_mj(sim.data.qpos, sim.data.qvel)
    p = tick.run(q, v, contacts, touching, None, True, False)
    assert np.array_equal(tick.run_bound(q, v, False, contacts, touching, True)[0], p[0])
    wide = np.zeros((2 * len(q),))
    wide[::2] = q
    strided = tick.run_bound(wide[::2], v, False, contacts, touching, True)
    assert tick._bound[0] is q  # not bound: converted by run()
    assert np.array_equal(strided[0], p[0])


def test_ctrl_written_by_the_compiled_tick_is_the_python_one() -> None:
    sim = _stand(50)
    c = sim.robot
    for _ in range(20):
        res = sim.step()
        assert res is not None
        assert sim._ctrl_tick is not None and sim._ctrl_tick.wrote_ctrl
        expected = np.empty(c.mj.nu)
        expected[c.mj_act_idx] = res.out.tau_cmd * sim._ctrl_per_nm
        assert np.array_equal(sim.data.ctrl, expected)
    # a hold overrides the compiled torques: the step writes them (the held PD's)
    sim.hold_joints(["RKneeSag"], 0.01)
    res = sim.step()
    assert res is not None and not sim._ctrl_tick.wrote_ctrl
    expected = np.empty(c.mj.nu)
    expected[c.mj_act_idx] = res.out.tau_cmd * sim._ctrl_per_nm
    assert np.array_equal(sim.data.ctrl, expected)


def _python_twin(est: SoleContacts, model: mujoco.MjModel) -> SoleContacts:
    twin = SoleContacts(model, sites=est.sites)
    twin._fast = None
    twin._py_last_touch, twin._py_touch_z = list(est._last_touch), list(est._touch_z)
    return twin


def test_cpp_contact_estimator_equals_the_python_one() -> None:
    """Pushed sideways and back: single, double and no support; a reset (time back) too."""
    sim = _stand(100)
    # (the feet in place: a sole released for a step is the controller's, not the estimator's)
    sim.attractor("swing_foot").enabled = False
    est = sim.contacts
    assert isinstance(est, SoleContacts) and est._fast is not None
    twin = _python_twin(est, sim.model)
    sim.add_push("DWYTorso", np.array([0.0, 100.0, 0.0]), 0.1)
    seen = set()
    for _ in range(700):
        expect = twin.update(sim.data)  # what the step's own update sees, in Python
        res = sim.step()
        assert res is not None
        assert (res.state.contacts, res.state.touching) == expect
        assert est._last_touch == twin._py_last_touch and est._touch_z == twin._py_touch_z
        seen.add(expect[1])
    assert len(seen) >= 3
    # tick by tick on one data: the same supports, touches and memory, bit for bit
    d = mujoco.MjData(sim.model)
    mujoco.mj_copyData(d, sim.model, sim.data)
    fresh = SoleContacts(sim.model, sites=est.sites)
    twin = _python_twin(fresh, sim.model)
    rng = np.random.default_rng(3)
    for k in range(400):
        d.time = 0.001 * k if k != 200 else 0.0  # once back in time: a reset
        d.sensordata[:] = rng.choice([0.0, 0.5, 1.0, 1.5, 30.0], size=d.sensordata.shape)
        d.site_xpos[:, 2] = rng.normal(0.0, 0.03, size=d.site_xpos.shape[0])
        assert fresh.update(d) == twin.update(d), k
        assert fresh._last_touch == twin._py_last_touch and fresh._touch_z == twin._py_touch_z
    # the memory read and set whole, as the history does
    fresh._last_touch, fresh._touch_z = [0.25, -np.inf], [0.01, 0.02]
    assert fresh._last_touch == [0.25, -np.inf] and fresh._touch_z == [0.01, 0.02]
    with pytest.raises(ValueError, match="last_touch: one value per foot"):
        fresh._last_touch = [0.0]


def test_health_fast_check_only_passes_what_python_passes() -> None:
    sim = _stand(20)
    fast = sim._fast_health
    assert fast is not None
    d = sim.data
    qpos0, qvel0 = d.qpos.copy(), d.qvel.copy()

    def python_says_ok() -> bool:
        keep, sim._fast_health = sim._fast_health, None
        sim.status, sim._last_time = SimStatus(), t_last
        sim.check_health()
        sim._fast_health = keep
        return sim.status.ok

    rng = np.random.default_rng(5)
    t_last = d.time
    cases = 0
    for k in range(300):
        d.qpos[:], d.qvel[:] = qpos0, qvel0
        kind = k % 6
        if kind == 1:  # tilted, any amount
            d.qpos[3:7] = rng.normal(size=4)
        elif kind == 2:  # lowered, around the fall height
            d.qpos[2] = sim.fall_height + rng.normal(0.0, 0.01)
        elif kind == 3:  # fast, around |qvel|^2 = 1e6
            d.qvel[:] = rng.normal(0.0, 1.0, size=d.qvel.shape)
            d.qvel *= 1e3 * rng.uniform(0.9, 1.1) / np.linalg.norm(d.qvel)
        elif kind == 4:  # not finite
            d.qvel[rng.integers(d.qvel.size)] = np.nan
        elif kind == 5:  # time went back
            d.time = t_last - 0.01
        fast_ok = fast.clearly_ok(d.time, t_last, sim.fall_height, sim.fall_rule.tilt_deg)
        if fast_ok:
            assert python_says_ok(), k
        cases += fast_ok
        d.time = t_last
    assert cases > 50  # the common case is caught
    d.qpos[:], d.qvel[:] = qpos0, qvel0
    d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 1
    assert not fast.clearly_ok(d.time, t_last, sim.fall_height, sim.fall_rule.tilt_deg)
    d.warning[int(mujoco.mjtWarning.mjWARN_BADQACC)].number = 0
    assert fast.clearly_ok(d.time, t_last, sim.fall_height, sim.fall_rule.tilt_deg)
