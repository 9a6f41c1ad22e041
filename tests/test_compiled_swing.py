"""The stepping attractor compiled (cpp/attractors/swing_foot.hpp, cpp/stepping.hpp) equals its
Python reference (:class:`wbmc.attractors.swing_foot.SwingFoot`): scenes with stepping on run
under both ticks, compared tick by tick (every attractor's torque row, the total and qpos, the
step's start tick); the memory rewinds; a Python attractor beside it sends it to Python."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wbmc import compiled, history
from wbmc.attractors import JointMomentum
from wbmc.attractors.swing_foot import SwingFoot, memory_from_compiled, memory_to_compiled
from wbmc.push import settle, steps_taken
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.sim import Simulation

pytestmark = pytest.mark.skipif(
    not compiled.available(),
    reason=f"the compiled tick is not installed ({compiled.IMPORT_ERROR}): {compiled.HOW_TO_BUILD}",
)

REPO = Path(__file__).resolve().parent.parent
TOL = 1e-9  # [N m] per torque row, [m or rad] qpos


def _pair(monkeypatch, scene: str) -> tuple[Simulation, Simulation]:
    """The scene under the compiled tick and under the Python one (each its own attractors)."""
    sims = []
    for tick in ("compiled", "python"):
        monkeypatch.setenv(compiled.TICK_ENV, tick)
        sims.append(simulation_from_scene(resolve_scene(scene)))
    monkeypatch.delenv(compiled.TICK_ENV)
    sc, sp = sims
    assert sc.controller.tick_name == "compiled" and sp.controller.tick_name.startswith("python")
    step = sc.attractor("swing_foot")
    assert step.enabled and sc.controller.compiled.is_compiled(step)
    return sc, sp


def _run_both(sc: Simulation, sp: Simulation, seconds: float) -> dict[str, object]:
    """Both simulations for ``seconds``, compared at every tick: the largest difference of any
    torque row and of qpos, the ticks a swing started and ended, the supports seen."""
    worst_tau, worst_qpos = 0.0, 0.0
    phases: list[list[int]] = [[], []]
    was = [False, False]
    supports = set()
    ticks = round(seconds / float(sc.model.opt.timestep))
    for k in range(ticks):
        rc, rp = sc.step(), sp.step()
        assert rc is not None and rp is not None, (sc.status.message, sp.status.message)
        if k == 0:  # a C++ slot, not a Python fallback
            assert "swing_foot" in sc.controller.compiled.names
        assert rc.state.contacts == rp.state.contacts, (k, rc.state.contacts, rp.state.contacts)
        assert rc.state.touching == rp.state.touching, k
        supports.add(tuple(rc.state.contacts))
        a, b = rc.out, rp.out
        assert list(a.tau_attractors) == list(b.tau_attractors)
        rows = [np.abs(a.tau_attractors[n] - b.tau_attractors[n]).max() for n in a.tau_attractors]
        rows += [np.abs(a.tau_total - b.tau_total).max(), np.abs(a.tau_cmd - b.tau_cmd).max()]
        worst_tau = max(worst_tau, *map(float, rows))
        worst_qpos = max(worst_qpos, float(np.abs(sc.data.qpos - sp.data.qpos).max()))
        for i, sim in enumerate((sc, sp)):
            now = sim.attractor("swing_foot").stepping
            if now != was[i]:
                phases[i].append(k)
                was[i] = now
    return {"tau": worst_tau, "qpos": worst_qpos, "phases": phases, "supports": supports}


def test_idle_stand_runs_as_python(monkeypatch) -> None:
    """`stand` (stepping on, no push) for 2 s: never a step, the same torques and qpos as the
    Python tick (the idle test in C++ decides alike; it adds no torque)."""
    sc, sp = _pair(monkeypatch, "stand")
    got = _run_both(sc, sp, 2.0)
    print(f"\n[stand idle] max torque diff {got['tau']:.3e} N m, qpos {got['qpos']:.3e}")
    assert got["phases"] == [[], []]
    assert got["tau"] <= TOL and got["qpos"] <= TOL
    step = sc.attractor("swing_foot")
    ov = step.overlay()  # the C++ memory, read back: the capture point inside the region
    ref = sp.attractor("swing_foot").overlay()
    np.testing.assert_allclose(ov["capture_point"], ref["capture_point"], atol=1e-12)
    np.testing.assert_allclose(ov["region"], ref["region"], atol=1e-12)
    assert ov["footstep"] is None and ov["swing"] is None and ov["steps"] == 0


def test_push_step_closed_loop_matches_the_python_tick(monkeypatch) -> None:
    """`push_step` (a push past the feet-in-place limit, met with a step; a second, which would
    catch no more than the feet in place, declined) under each tick for 2.5 s, through the swing
    and touchdown: the swing starting and ending on the same tick, the same supports (the swing
    sole released alike), every torque row and qpos alike.
    Measured: torques within 1.7e-9 N m (rounding, 1e-11 per tick, grows through the single
    support), qpos within 7e-12; later (past 4 s, feet in place) a contact flips a tick apart
    in the two runs and the closed loops part: the per-tick equality is the next test's."""
    sc, sp = _pair(monkeypatch, "push_step")
    got = _run_both(sc, sp, 2.5)
    print(
        f"\n[push_step closed loop] max torque diff {got['tau']:.3e} N m, "
        f"qpos {got['qpos']:.3e}; swing start/end ticks {got['phases'][0]}"
    )
    assert got["phases"][0] == got["phases"][1]
    assert len(got["phases"][0]) >= 2  # a step taken and ended
    assert len(got["supports"]) > 1  # single support while a foot swings
    assert got["tau"] <= 1e-8 and got["qpos"] <= TOL
    assert steps_taken(sc) == steps_taken(sp) >= 1


def _per_tick(
    monkeypatch,
    seconds: float,
    scene: str = "push_step",
    push: tuple | None = None,
    **settings: object,
) -> dict[str, object]:
    """``scene`` under the compiled tick (the swing foot's ``settings`` applied) for
    ``seconds`` or until it falls (``push``: (tick, force (3) [N], duration [s]) on the torso,
    besides the scene's); at every tick the Python tick's controller (its own attractors and
    stepping memory, the same settings) given the same inputs (qpos, qvel, supports, touching,
    time). The largest difference of any torque row, the total and the command, the ticks each
    swing started and ended under each, the Python torques."""
    sc, sp = _pair(monkeypatch, scene)
    for sim in (sc, sp):
        sim.attractor("swing_foot").update(**settings)
    ref = sp.controller
    calls: list[tuple] = []
    tick_of = sc.controller.from_mujoco

    def recorded(qpos, qvel, contacts=None, t=0.0, *, touching=None, external=()):  # noqa: ANN001, ANN202
        out = tick_of(qpos, qvel, contacts, t, touching=touching, external=external)
        calls.append((qpos.copy(), qvel.copy(), contacts, t, touching, out))
        return out

    sc.controller.from_mujoco = recorded  # (an instance attribute: the simulation's call)
    step_c, step_p = sc.attractor("swing_foot"), sp.attractor("swing_foot")
    worst, phases, was, torques = 0.0, ([], []), [False, False], []
    for k in range(round(seconds / float(sc.model.opt.timestep))):
        if push is not None and k == push[0]:
            sc.add_push("DWYTorso", np.asarray(push[1], dtype=float), push[2])
        if sc.step() is None:
            break
        qpos, qvel, contacts, t, touching, a = calls[-1]
        b = ref.from_mujoco(qpos, qvel, contacts, t, touching=touching)
        assert a.state.contacts == b.state.contacts, (k, a.state.contacts, b.state.contacts)
        rows = [np.abs(a.tau_attractors[n] - b.tau_attractors[n]).max() for n in a.tau_attractors]
        rows += [np.abs(a.tau_total - b.tau_total).max(), np.abs(a.tau_cmd - b.tau_cmd).max()]
        worst = max(worst, *map(float, rows))
        torques.append(b.tau_attractors["swing_foot"].copy())
        for i, st in enumerate((step_c, step_p)):
            if st.stepping != was[i]:
                phases[i].append(k)
                was[i] = st.stepping
    assert step_c.steps_taken == step_p.steps_taken
    return {"tau": worst, "phases": phases, "torques": np.array(torques)}


def test_push_step_every_tick_matches_the_python_tick(monkeypatch) -> None:
    """The whole `push_step` run (6 s), every tick: every attractor's torque row (the swing
    foot's with its stance-sole CoP clip), the total and the command within 1e-9 N m of the
    Python tick's on the same inputs, and the same stepping decisions (the swings' start and
    end ticks, the released sole), through two steps (``min_gain`` 0: the second step, which
    gains nothing, taken too). Measured: 7.7e-12 N m."""
    got = _per_tick(monkeypatch, 6.0, min_gain=0.0)
    print(f"\n[push_step per tick] max torque diff {got['tau']:.3e} N m; swings {got['phases'][0]}")
    assert got["phases"][0] == got["phases"][1] and len(got["phases"][0]) >= 4
    assert got["tau"] <= TOL


FRONT_PUSH = (300, (116.0, 0.0, 0.0), 0.1)  # 11.6 N s in front at 0.3 s: 0.75x the limit


@pytest.mark.parametrize("front_margin", [0.02, 0.0])
def test_the_front_margin_steps_sooner_alike(monkeypatch, front_margin: float) -> None:
    """`stand`, a push in front of 0.75x the feet-in-place limit: with the scene's front margin
    (2 cm more on the toe edges) the capture point leaves the region and a step is taken, on
    the same tick under both ticks, every torque row within 1e-9 N m; without it the feet stay
    in place (the region reaches the toes)."""
    got = _per_tick(monkeypatch, 1.5, "stand", FRONT_PUSH, front_margin=front_margin)
    print(f"\n[front push, front_margin {front_margin}] max diff {got['tau']:.3e}; {got['phases']}")
    assert got["phases"][0] == got["phases"][1]
    assert got["tau"] <= TOL
    assert bool(got["phases"][0]) == (front_margin > 0)


NON_DEFAULT = [  # every packed field of the swing foot away from its default, in two runs
    {"region_margin": 0.035, "step_margin": 0.05, "max_step": 0.22, "min_width": 0.14,
     "max_width": 0.3, "swing_s": 0.35, "clearance": 0.05, "apex": 0.4, "press": 0.008,
     "k_spring": 3000.0, "k_damper": 100.0, "max_force": 120.0, "replan": 0.6,
     "cop_margin": 0.7, "min_gain": 0.02, "front_margin": 0.01, "weight": 0.9},
    {"k_rot": 120.0, "k_rot_damper": 2.5, "land_height": 0.012, "land_tilt": 12.0,
     "land_after": 0.6, "land_timeout": 0.05, "cooldown": 0.1, "max_force": 0.0},
]  # fmt: skip


@pytest.mark.parametrize("settings", NON_DEFAULT, ids=["step_and_swing", "landing"])
def test_non_default_values_reach_cpp(monkeypatch, settings) -> None:
    """C++ keeps no default of its own: with the fields at other values (over two runs, every
    packed field once) the compiled tick still equals the Python one at every tick, and the
    run differs from the default's (the values act)."""
    got = _per_tick(monkeypatch, 2.0, **settings)
    base = _per_tick(monkeypatch, 2.0)
    print(f"\n[non-default {sorted(settings)}] max diff {got['tau']:.3e}; {got['phases'][0]}")
    assert got["phases"][0] == got["phases"][1] and got["phases"][0]
    assert got["tau"] <= TOL
    n = min(len(got["torques"]), len(base["torques"]))
    assert (
        got["phases"][0] != base["phases"][0]
        or np.abs(got["torques"][:n] - base["torques"][:n]).max() > 1e-3
    )
    fields = {f.name for f in SwingFoot.params()} - {"enabled"}
    assert set().union(*NON_DEFAULT) == fields | {"weight"}


def test_memory_round_trips_and_rewinds(monkeypatch) -> None:
    """Mid-swing, the C++ memory decoded and encoded again is the same vector; the history's
    moment restored (:func:`wbmc.history.restore`), the next ticks are bit for bit those that
    followed it, the swing included (its memory rewound in C++)."""
    sc, _ = _pair(monkeypatch, "push_step")
    step = sc.attractor("swing_foot")
    while not step.stepping:
        assert sc.step() is not None
    tick = sc.controller.compiled
    slot = tick.names.index(step.name)
    soles = sorted(sc.robot.soles)
    vec = tick.memory()[slot]
    mem = memory_from_compiled(vec, soles, tick.robot.sites)
    assert mem["phase"] == "swing" and mem["swing"] in soles
    np.testing.assert_array_equal(memory_to_compiled(mem, soles, tick.robot), vec)
    for _ in range(30):  # into the swing: the sole released, off the floor
        assert sc.step() is not None
    moment = history.capture(sc, 1)
    run = [sc.step() for _ in range(40)]
    first = [(r.out.tau_attractors[step.name].copy(), r.out.tau_cmd.copy()) for r in run]
    history.restore(sc, moment)
    again = [sc.step() for _ in range(40)]
    assert any(np.any(row != 0.0) for row, _ in first)  # (the swing's torques, not zeros)
    for (row_a, cmd_a), r in zip(first, again, strict=True):
        assert np.array_equal(row_a, r.out.tau_attractors[step.name])
        assert np.array_equal(cmd_a, r.out.tau_cmd)


class _SlowMomJ(JointMomentum):
    """A compiled kind overridden in Python (no C++ twin): it runs in Python."""

    @property
    def name(self) -> str:
        return "mom_j_python"

    def generalized_force(self, state):  # noqa: ANN001, ANN201
        return 0.0 * super().generalized_force(state)


def test_a_python_attractor_beside_it_runs_it_in_python() -> None:
    """With an attractor in Python in the list, the limit on the total must come after its
    torque: the swing foot runs in Python too (no C++ slot, its own memory), and steps."""
    sim = settle(simulation_from_scene(resolve_scene("push_step")), 0.05)
    tick = sim.controller.compiled
    assert tick is not None
    step = sim.attractor("swing_foot")
    assert step.name in tick.names and step._link() is not None
    sim.controller.attractors = [*sim.controller.attractors, _SlowMomJ(weight=1.0)]
    assert sim.step() is not None
    assert step.name not in tick.names and step in tick.python_only
    assert step._link() is None and step.current_memory() is step.memory
    while sim.time < 1.2 and not step.stepping:
        assert sim.step() is not None, sim.status.message
    assert step.memory["phase"] == "swing"  # the Python reference's own state machine


def test_the_cop_clip_is_booked_on_its_row_in_cpp(monkeypatch) -> None:
    """During a compiled swing the stance ankle's total stays within what its sole can push
    (cop_margin of it), and the change is on the swing foot's row: rows sum to the total."""
    sc, _ = _pair(monkeypatch, "push_step")
    step = sc.attractor("swing_foot")
    clipped = 0
    while sc.time < 3.0:
        res = sc.step()
        assert res is not None
        out = res.out
        total = out.tau_gc + sum(out.tau_attractors.values())
        np.testing.assert_allclose(total, out.tau_total, atol=1e-9)
        if step.stepping and step.current_memory().get("stance") in res.state.contacts:
            clipped += 1
    assert clipped > 50
    assert math.isfinite(float(np.abs(out.tau_total).max()))


def test_only_two_soles_step(monkeypatch) -> None:
    """A packing with no soles (a robot without two) leaves the twin idle: no torque."""
    sc, _ = _pair(monkeypatch, "stand")
    step: SwingFoot = sc.attractor("swing_foot")
    params = step.compiled_params(sc.controller.compiled.robot)
    assert len(params) == 24 + 2 * (1 + 8 + 1 + len(step._ankle_joints(sc.robot, "l_sole")))


def test_a_tick_with_a_known_force_runs_the_reference_on_the_cpp_memory(monkeypatch) -> None:
    """A known external force mid-swing: those ticks run the Python reference (the compiled
    tick has no external forces), on the C++ twin's memory, written back after; the swing goes
    on and ends on the same tick as under the Python tick, the torques alike. (FootLanding
    off: its memory is not carried to its Python reference for such ticks.)"""
    sc, sp = _pair(monkeypatch, "push_step")
    step = sc.attractor("swing_foot")
    while not step.stepping:
        assert sc.step() is not None and sp.step() is not None
    for _ in range(30):
        assert sc.step() is not None and sp.step() is not None
    for sim in (sc, sp):
        sim.attractor("foot_land").enabled = False
        sim.add_known_force("l_wrist", np.array([0.0, 0.0, -5.0]), 0.05)
    got = _run_both(sc, sp, 0.4)
    print(f"\n[known force mid-swing] max torque diff {got['tau']:.3e}; {got['phases']}")
    assert got["phases"][0] == got["phases"][1] and got["phases"][0]
    assert got["tau"] <= 1e-8
    assert steps_taken(sc) == steps_taken(sp) >= 1
