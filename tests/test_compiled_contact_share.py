"""ContactShare's C++ twin (cpp/attractors/contact_share.hpp) against the Python reference on
Go2 (the scene ``wbmc init`` writes): every tick of a pushed run, each field at a value other
than its default, its memory restored bit for bit; and what it is for: Go2's tick and loop
step stay in C++ with it on."""

from __future__ import annotations

import copy
from functools import lru_cache

import numpy as np
import pytest

from tests.robots import publisher_scene
from wbmc import fast_step
from wbmc.attractors.contact_share import ContactShare
from wbmc.bringup import init_scene
from wbmc.controller import WbmcController
from wbmc.push import push_body
from wbmc.scene import parse_scene_text, simulation_from_scene

TOL = 1e-8  # [N m] (the measured forces divide a velocity difference by dt = 2 ms)


@lru_cache(maxsize=1)
def _go2_run() -> tuple[object, list, list[tuple]]:
    """Go2's init scene: its robot, its attractors at the start, and the controller's inputs
    (q, v, contacts, touching, t) over 1.6 s with a 0.1 s 90 N push backward at 0.5 s."""
    sim = simulation_from_scene(parse_scene_text(init_scene(publisher_scene("go2")).text))
    start = copy.deepcopy(sim.attractors)
    ticks = []
    while sim.time < 1.6:
        if not sim.pushes and 0.5 <= sim.time < 0.502:
            sim.add_push(push_body(sim), np.array([-90.0, 0.0, 0.0]), 0.1)
        res = sim.step()
        assert res is not None, sim.status.message
        s = res.state
        ticks.append((s.q.copy(), s.v.copy(), tuple(s.contacts), tuple(s.touching), s.time))
    return sim.robot, start, ticks


def _pair(robot, attractors) -> list[WbmcController]:
    out = []
    for tick in ("compiled", "python"):
        ctrl = WbmcController(robot, copy.deepcopy(attractors), tick=tick)
        ctrl.reset(_go2_run()[2][0][0][7:])
        out.append(ctrl)
    assert out[0].compiled is not None and not out[0].compiled.python_only
    assert out[1].compiled is None
    return out


def _run(ctrls, ticks) -> tuple[float, int]:
    """The worst difference [N m] of every output row over ``ticks``, and the ticks at which
    ContactShare changed the total."""
    worst, acted = 0.0, 0
    for k, (q, v, contacts, touching, t) in enumerate(ticks):
        a, b = (c(q, v, contacts, t, touching=touching) for c in ctrls)
        rows = [(a.tau_total, b.tau_total), (a.tau_cmd, b.tau_cmd)]
        rows += [(a.tau_attractors[n], b.tau_attractors[n]) for n in b.tau_attractors]
        for x, y in rows:
            worst = max(worst, float(np.abs(x - y).max()))
        assert worst <= TOL, f"tick {k} (t = {t:.3f} s): differs by {worst:.3e}"
        acted += float(np.abs(b.tau_attractors["contact_share"]).max()) > 1e-6
    return worst, acted


def test_the_compiled_contact_share_is_the_python_one_along_a_pushed_run() -> None:
    robot, start, ticks = _go2_run()
    assert any(isinstance(a, ContactShare) and a.enabled for a in start)
    worst, acted = _run(_pair(robot, start), ticks)
    assert acted > 0.9 * len(ticks), (acted, len(ticks))
    print(f"\n[contact share, {len(ticks)} ticks] max diff {worst:.3e}")


@pytest.mark.parametrize(
    "change",
    [
        {"normal_weight": 1000.0},  # (the normal forces held: 7 mN m; 0.05: 0.07 mN m)
        {"cone_fraction": 0.0},  # the internal force alone (no cap)
        {"cone_fraction": 0.5, "load_margin": 0.05},
        {"measured": False},
        {"weight": 0.5},
    ],
    ids=lambda c: ",".join(c),
)
def test_every_field_reaches_cpp(change) -> None:
    """Each field at another value changes ContactShare's torque (the first 0.7 s, through the
    push's start) and the two ticks still agree."""
    robot, start, ticks = _go2_run()
    changed = copy.deepcopy(start)
    share = next(a for a in changed if isinstance(a, ContactShare))
    for name, value in change.items():
        setattr(share, name, value)
    window = ticks[:350]
    _run(_pair(robot, changed), window)
    base = _pair(robot, start)[1]
    other = _pair(robot, changed)[1]
    diff = 0.0
    for q, v, contacts, touching, t in window:
        a = base(q, v, contacts, t, touching=touching).tau_attractors["contact_share"]
        b = other(q, v, contacts, t, touching=touching).tau_attractors["contact_share"]
        diff = max(diff, float(np.abs(a - b).max()))
    assert diff > 1e-3, change


def test_its_memory_restores_the_next_ticks_bit_for_bit() -> None:
    robot, start, ticks = _go2_run()
    ctrl = _pair(robot, start)[0]
    for q, v, contacts, touching, t in ticks[:300]:
        ctrl(q, v, contacts, t, touching=touching)
    slot = next(i for i, s in enumerate(ctrl.compiled.slots) if s.attractor.kind == "contact_share")
    memory = ctrl.compiled.memory()
    assert memory[slot][0] == 1.0 and memory[slot][3] == 1.0  # (the feet and v are known)
    after = [ctrl(*x[:3], x[4], touching=x[3]).tau_total.copy() for x in ticks[300:320]]
    ctrl.compiled.set_memory(memory)
    again = [ctrl(*x[:3], x[4], touching=x[3]).tau_total.copy() for x in ticks[300:320]]
    assert all(np.array_equal(a, b) for a, b in zip(after, again, strict=True))
    bad = [m.copy() for m in memory]
    bad[slot] = bad[slot][:-1]
    with pytest.raises(ValueError, match=r"contact_share\S*: expected \d+ values"):
        ctrl.compiled.set_memory(bad)


def test_go2_runs_in_cpp_with_it() -> None:
    """With ContactShare on (Go2's init scene), no attractor runs in Python (in Python it took
    Go2's tick out of C++: 653 us a tick, 3x real time); the loop step's reason left is the
    feet's contact list, read in Python."""
    sim = simulation_from_scene(parse_scene_text(init_scene(publisher_scene("go2")).text))
    assert sim.attractor("contact_share").enabled
    assert sim.controller.compiled is not None and sim.controller.compiled.python_only == []
    sim.step()
    reason = fast_step.python_reason(sim)
    assert "contact_share" not in reason and "attractors in Python" not in reason, reason


def test_a_lone_point_foot_is_the_python_states_in_cpp() -> None:
    """One point foot cannot hold the base (Eq. 3's X has no inverse): the compiled tick takes
    P from the explicit basis and MinEff's gradient its flight form, as the Python state does
    (before, its LU went on with the singular X: P 0.49 off)."""
    robot, start, ticks = _go2_run()
    q, v, _, _, t = ticks[300]
    worst = 0.0
    for lone in (("FL",), ("RR",)):
        ctrls = _pair(robot, start)
        a, b = (c(q, v, lone, t, touching=lone) for c in ctrls)
        assert np.isfinite(a.tau_total).all()
        rows = [(a.tau_gc, b.tau_gc), (a.tau_total, b.tau_total)]
        rows += [(a.tau_attractors[n], b.tau_attractors[n]) for n in b.tau_attractors]
        worst = max(worst, *(float(np.abs(x - y).max()) for x, y in rows))
    assert worst <= TOL, worst
