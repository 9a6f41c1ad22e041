"""The compiled tick (C++, ``cpp/``, :mod:`wbmc.compiled`) equals the Python tick (the readable
reference: :mod:`wbmc.state` and :mod:`wbmc.attractors`), channel by channel, to 1e-9 N m:
random states in every support, locked joints, FootLanding's memory, a pushed closed loop,
parameter changes between ticks, an attractor defined only in Python, and the C++ side's one
table of kinds with no parameter default of its own (every field packed at non-default values)."""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import ClassVar

import numpy as np
import pinocchio as pin
import pytest
from helpers import CONTACT_SETS

from wbmc import compiled
from wbmc.attractors import (
    AngularMomentum,
    Attractor,
    EndEffector,
    FootLanding,
    JointLimits,
    JointMomentum,
    LinearMomentum,
    MinEffort,
    attractor_class,
    attractor_classes,
    registered,
)
from wbmc.controller import ControlOutput, WbmcController, compute_torques
from wbmc.model import Robot
from wbmc.scene import simulation_from_scene
from wbmc.scene.build import default_robot, site_positions
from wbmc.scene.loader import load_scene
from wbmc.state import RobotState, Workspace

pytestmark = pytest.mark.skipif(
    not compiled.available(),
    reason=f"the compiled tick is not installed ({compiled.IMPORT_ERROR}): {compiled.HOW_TO_BUILD}",
)

REPO = Path(__file__).resolve().parent.parent
STAND = REPO / "scenes" / "stand.toml"
TOL = 1e-9  # [N m] (and the same bound on M, h_g, the CoM)
BOTH = ("l_sole", "r_sole")
LEGS = tuple(
    f"{side}{j}"
    for side in "LR"
    for j in ("HipSag", "HipLat", "HipYaw", "KneeSag", "AnkLat", "AnkSag")
)
TICKS = ("compiled", "python")


# --- fixtures and helpers ------------------------------------------------------------------
@pytest.fixture(scope="module")
def robot() -> Robot:
    return default_robot(float(load_scene(STAND).effort_limit))


@pytest.fixture(scope="module")
def settled(robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, MuJoCo joint angles) after 0.3 s of standing under the stand scene."""
    sim = simulation_from_scene(STAND)
    for _ in range(300):
        assert sim.step() is not None
    d = sim.data
    return robot.q_from_mj(d.qpos), robot.v_from_mj(d.qpos, d.qvel), d.qpos[robot.mj_qpos_idx]


@pytest.fixture(scope="module")
def hands(robot) -> dict[str, np.ndarray]:
    return site_positions(robot, "stand", ("l_wrist", "r_wrist", "torso"))


def every_attractor(
    hands: dict[str, np.ndarray],
    reading: str = "gradient",
    form: str = "smooth_norm",
    r_mode: str = "position",
    tau_max: float = 10.0,
) -> list[Attractor]:
    """Every compiled attractor on, with unit-free weights != 1 and nonzero references."""
    return [
        MinEffort(
            weight=0.8,
            gain=0.1,
            reading=reading,
            tau_max=tau_max,
            joint_weights={"RKneeSag": 2.0, "LAnkSag": 0.5, "WaistSag": 0.0},
        ),
        JointMomentum(weight=0.9, gain=10.0),
        LinearMomentum(weight=1.1, gain=1.0, form=form, v_ref=np.array([0.1, -0.05, 0.02])),
        AngularMomentum(weight=1.2, gain=0.5, form=form, l_ref=np.array([0.2, -0.1, 0.05])),
        JointLimits(
            weight=0.7, margin=0.174, margins={"RKneeSag": 0.25, "LElbj": 0.1, "WaistYaw": 0.0}
        ),
        FootLanding(weight=0.6),
        EndEffector(
            site="l_wrist",
            enabled=True,
            weight=1.3,
            mode="position",
            target=hands["l_wrist"] + np.array([0.05, 0.02, 0.1]),
            target_velocity=np.array([0.1, 0.0, -0.05]),
        ),
        EndEffector(
            site="r_wrist",
            enabled=True,
            mode=r_mode,
            target=hands["r_wrist"] + np.array([0.08, -0.03, 0.05]),
            force=np.array([5.0, -3.0, 10.0]),
            max_force=0.0,  # unbounded
        ),
        EndEffector(site="torso", enabled=True, mode="force", force=np.array([-4.0, 6.0, 2.0])),
    ]


def pair(
    robot: Robot,
    make: Callable[[], list[Attractor]],
    q_hold: np.ndarray,
    **kwargs,
) -> tuple[WbmcController, WbmcController]:
    """A compiled and a Python controller, each with its OWN attractors, both reset."""
    out = []
    for tick in TICKS:
        ctrl = WbmcController(robot, make(), tick=tick, **kwargs)
        ctrl.reset(q_hold)
        out.append(ctrl)
    compiled_ctrl, python_ctrl = out
    assert compiled_ctrl.compiled is not None and compiled_ctrl.tick_name == "compiled"
    assert python_ctrl.compiled is None
    return compiled_ctrl, python_ctrl


def differences(a: ControlOutput, b: ControlOutput) -> dict[str, float]:
    """Absolute max difference of every channel (saturation and channel names must agree)."""
    assert list(a.tau_attractors) == list(b.tau_attractors)
    assert a.fault is None and b.fault is None, (a.fault, b.fault)
    d = {
        "tau_gc": np.abs(a.tau_gc - b.tau_gc).max(),
        "tau_total": np.abs(a.tau_total - b.tau_total).max(),
        "tau_cmd": np.abs(a.tau_cmd - b.tau_cmd).max(),
        "mass_matrix": np.abs(a.state.mass_matrix - b.state.mass_matrix).max(),
        "hg": np.abs(a.state.hg - b.state.hg).max(),
        "com_world": np.abs(a.state.com_world - b.state.com_world).max(),
        "state.tau_gc": np.abs(a.state.tau_gc - b.state.tau_gc).max(),
    }
    for name, tau in a.tau_attractors.items():
        d[f"tau_attractors[{name}]"] = np.abs(tau - b.tau_attractors[name]).max()
    for k, x in d.items():
        assert np.isfinite(x), f"{k} is not finite"
    assert np.array_equal(a.saturated, b.saturated), (a.saturated, b.saturated)
    return {k: float(x) for k, x in d.items()}


def assert_same(a: ControlOutput, b: ControlOutput, where: str = "", tol: float = TOL) -> float:
    d = differences(a, b)
    worst = max(d, key=d.get)
    assert d[worst] <= tol, f"{where}: {worst} differs by {d[worst]:.3e} (> {tol:g})"
    return d[worst]


def both(
    ctrls: tuple[WbmcController, WbmcController],
    q: np.ndarray,
    v: np.ndarray,
    contacts: tuple[str, ...],
    t: float,
    touching: tuple[str, ...] | None = None,
) -> tuple[ControlOutput, ControlOutput]:
    a, b = ctrls
    return a(q, v, contacts, t, touching=touching), b(q, v, contacts, t, touching=touching)


def random_state(
    robot: Robot, q0: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """The settled stand perturbed: joints by ~0.2 rad, base by ~0.05, velocities by ~0.5,
    with two joints inside JLim's zone (LKneeSag near its upper limit, RKneeSag near its
    lower one, in its per-joint margin) and WaistYaw near its limit but with margin 0."""
    dq = np.concatenate([rng.normal(scale=0.05, size=6), rng.normal(scale=0.2, size=robot.n)])
    q = pin.integrate(robot.pin, q0, dq)
    names = robot.joint_names
    span = robot.q_upper - robot.q_lower
    for name, frac in (("LKneeSag", 0.95), ("RKneeSag", 0.1), ("WaistYaw", 0.99)):
        i = names.index(name)
        q[7 + i] = robot.q_lower[i] + frac * span[i]
    return q, rng.normal(scale=0.5, size=robot.nv)


def peak(out: ControlOutput, name: str) -> float:
    return float(np.abs(out.tau_attractors[name]).max())


# --- 1. random states in every support ------------------------------------------------------
# MinEff's "sign_effort" reading: in stance dE/dq of the stance ankle (LAnkSag, RAnkSag) is
# zero in theory and rounding noise (~1e-11) in practice, whose sign differed between the ticks
# (5-7 N m apart) until both got the same relative dead zone (min_effort.SIGN_DEAD_ZONE).
READINGS = ("gradient", "effort_direction", "sign_effort")


@pytest.mark.parametrize(
    ("reading", "support"),
    [pytest.param(r, s, id=f"{r}-{s}") for r in READINGS for s in CONTACT_SETS],
)
def test_random_states_match(robot, settled, hands, support, reading) -> None:
    q0, v0, q_hold = settled
    contacts = CONTACT_SETS[support]
    names = robot.joint_names
    worst = 0.0
    for form in ("smooth_norm", "squared"):
        for r_mode, tau_max in (("position", 10.0), ("force", 0.0)):
            make = partial(every_attractor, hands, reading, form, r_mode, tau_max)
            ctrls = pair(robot, make, q_hold)
            for seed in range(3):
                rng = np.random.default_rng(1000 * seed + 7)
                # a tick on the settled stand first: FootLanding remembers both soles
                worst = max(worst, assert_same(*both(ctrls, q0, v0, BOTH, 0.1), "settled"))
                q, v = random_state(robot, q0, rng)
                oc, op = both(ctrls, q, v, contacts, 0.2)
                where = f"{support}, {reading}, {form}, r_wrist {r_mode}, seed {seed}"
                worst = max(worst, assert_same(oc, op, where))
                # the comparison is not between zeros: every attractor acts
                for a in ctrls[1].attractors:
                    if a.kind != "foot_land" or support != "double":
                        assert peak(op, a.name) > 1e-6, f"{where}: {a.name} is idle"
                jlim = op.tau_attractors["jlim"]
                assert jlim[names.index("LKneeSag")] < 0 < jlim[names.index("RKneeSag")]
                assert oc.tau_attractors["jlim"][names.index("WaistYaw")] == 0.0  # margin 0
                if support == "double":  # both soles touch: nothing to return
                    assert peak(oc, "foot_land") == 0.0
    print(f"\n[random {support} {reading}] max |compiled - python| = {worst:.3e}")


def test_saturation_matches(robot, settled, hands) -> None:
    """A state fast enough that the actuator limits clip: tau_cmd and the mask agree."""
    q0, _, q_hold = settled
    ctrls = pair(robot, lambda: every_attractor(hands, tau_max=0.0), q_hold)
    rng = np.random.default_rng(3)
    q, v = random_state(robot, q0, rng)
    oc, op = both(ctrls, q, 20.0 * v, BOTH, 0.0)
    assert op.saturated.any() and not op.saturated.all()
    worst = assert_same(oc, op, "saturated")
    print(f"\n[saturation] {op.n_saturated} joints clipped, max diff {worst:.3e}")


# --- 2. locked joints -----------------------------------------------------------------------
@pytest.mark.parametrize("support", ["double", "single_right", "flight"])
def test_locked_joint_projection_matches(robot, settled, hands, support) -> None:
    """The C++ tick with locked joints (CompiledTick.run) against RobotState's locked
    projection and compute_torques, before the controller's hold PD overrides anything."""
    q0, _, _ = settled
    contacts = CONTACT_SETS[support]
    ws = Workspace(robot)
    names = robot.joint_names
    rng = np.random.default_rng(11)
    masks = {
        "arms and waist locked": np.array([n not in LEGS for n in names]),
        "WaistSag locked": np.array([n == "WaistSag" for n in names]),
        "random": rng.random(robot.n) < 0.4,
    }
    worst = 0.0
    for label, locked in masks.items():
        tick = compiled.CompiledTick(robot)
        mine, ref = every_attractor(hands), every_attractor(hands)
        tick.sync(mine)
        q, v = random_state(robot, q0, rng)
        rows, saturated, st, finite = tick.run(q, v, contacts, contacts, locked, True)
        nq, nv = robot.pin.nq, robot.nv
        assert np.array_equal(st[:nq], q) and np.array_equal(st[nq : nq + nv], v)
        hg_com, mass = st[nq + nv : nq + nv + 9], st[nq + nv + 9 :].reshape(nv, nv)
        state = RobotState.compute(ws, q, v, contacts, locked=locked, touching=contacts)
        out = compute_torques(state, ref)
        assert finite
        d = {
            "tau_gc": np.abs(rows[0] - out.tau_gc).max(),
            "tau_total": np.abs(rows[1] - out.tau_total).max(),
            "tau_cmd": np.abs(rows[2] - out.tau_cmd).max(),
            "mass_matrix": np.abs(mass - state.mass_matrix).max(),
            "hg": np.abs(hg_com[:6] - state.hg).max(),
            "com_world": np.abs(hg_com[6:] - state.com_world).max(),
        }
        for a, (is_compiled, index) in zip(mine, tick.order, strict=True):
            assert is_compiled
            d[a.name] = np.abs(rows[3 + index] - out.tau_attractors[a.name]).max()
            if a.kind not in ("jlim", "foot_land"):  # projected: nothing on locked joints
                assert not rows[3 + index][locked].any(), f"{label}: {a.name} on a locked joint"
        assert np.array_equal(saturated, out.saturated)
        bad = max(d, key=d.get)
        assert d[bad] <= TOL, f"{support}, {label}: {bad} differs by {d[bad]:.3e}"
        # the locked projection is not the plain one: the comparison would catch a C++ tick
        # that ignored the mask
        plain = RobotState.compute(ws, q, v, contacts, touching=contacts)
        assert (
            np.abs(plain.project(np.ones(robot.nv)) - state.project(np.ones(robot.nv))).max() > 1e-3
        )
        worst = max(worst, max(d.values()))
    print(f"\n[locked projection {support}] max diff {worst:.3e}")


def test_held_joints_and_wbmc_start_match(robot, settled, hands) -> None:
    """The whole controller: every joint held before wbmc_start, then only the legs under
    WBMC (locked-joint projection) and a timed hold of WaistSag, expiring."""
    q0, v0, q_hold = settled
    rng = np.random.default_rng(5)
    for kwargs in ({"wbmc_joints": LEGS, "wbmc_start": 0.5}, {}):
        ctrls = pair(robot, lambda: every_attractor(hands), q_hold, **kwargs)
        for c in ctrls:
            c.hold_joints({"WaistSag": 0.1}, until=5.0)
        worst = 0.0
        for t in (0.0, 0.3, 0.5, 1.0, 2.0, 4.9, 5.0, 6.0):
            q, v = random_state(robot, q0, rng)
            oc, op = both(ctrls, q, v, ("l_sole",), t)
            worst = max(worst, assert_same(oc, op, f"{kwargs}, t = {t}"))
            if t < 5.0:  # the hold: PD on WaistSag toward 0.1
                i = robot.joint_names.index("WaistSag")
                pd = 400.0 * (0.1 - q[7 + i]) - 4.0 * v[6 + i]
                assert op.tau_total[i] == pytest.approx(op.tau_gc[i] + pd, abs=1e-9)
        assert ctrls[0].wbmc_on and not ctrls[0].holds
        print(f"\n[holds {kwargs}] max diff {worst:.3e}")


# --- 3. FootLanding's memory ----------------------------------------------------------------
def test_foot_landing_memory_matches_tick_by_tick(robot, settled, hands) -> None:
    q0, v0, q_hold = settled
    ctrls = pair(robot, lambda: every_attractor(hands), q_hold)
    names = robot.joint_names
    rng = np.random.default_rng(21)
    lift = np.zeros(robot.nv)
    lift[6 + names.index("RHipSag")] = -0.03
    lift[6 + names.index("RKneeSag")] = 0.06
    # (contacts, touching, ticks, whether FootLanding acts)
    phases = [
        (BOTH, BOTH, 3, False),
        (BOTH, ("l_sole",), 4, True),  # lifted but still a support: the leg's own joints
        (("l_sole",), ("l_sole",), 4, True),  # no longer a support: through P
        (BOTH, BOTH, 2, False),  # lands elsewhere: the memory moves there
        (BOTH, ("r_sole",), 3, True),  # the other foot
        ((), (), 3, True),  # both in the air
    ]
    q, t, worst, k = q0.copy(), 0.0, 0.0, 0
    for contacts, touching, ticks, acts in phases:
        for _ in range(ticks):
            q = pin.integrate(robot.pin, q, lift + rng.normal(scale=0.005, size=robot.nv))
            v = v0 + rng.normal(scale=0.2, size=robot.nv)
            oc, op = both(ctrls, q, v, contacts, t, touching)
            worst = max(worst, assert_same(oc, op, f"tick {k}: {contacts}, touching {touching}"))
            assert (peak(op, "foot_land") > 1e-3) == acts, (k, peak(op, "foot_land"))
            if contacts == BOTH and touching == ("l_sole",):  # unprojected: right leg only
                tau = oc.tau_attractors["foot_land"]
                on = [names[i] for i in np.flatnonzero(np.abs(tau) > 1e-9)]
                assert on and all(n.startswith("R") and n in LEGS for n in on), on
            t, k = t + 0.001, k + 1
    # reset forgets the memory on both sides: a lifted sole has nowhere to return to
    for c in ctrls:
        c.reset(q_hold)
    oc, op = both(ctrls, q, v0, ("l_sole",), t, ("l_sole",))
    worst = max(worst, assert_same(oc, op, "after reset"))
    assert peak(oc, "foot_land") == 0.0
    print(f"\n[foot landing, {k + 1} ticks] max diff {worst:.3e}")


# --- 4. closed loop -------------------------------------------------------------------------
@pytest.mark.parametrize(
    "force", [(60.0, 0.0, 0.0), (0.0, 100.0, 0.0)], ids=["forward_60N", "lateral_100N"]
)
def test_closed_loop_pushed_stand_matches(monkeypatch, force) -> None:
    """Two simulations of the stand scene, one under each tick, pushed alike after 0.2 s of
    standing, for 3 s: no chaotic divergence shows. Measured here: every channel within
    2.7e-11 N m at every tick (1.6e-11 in the first 0.5 s), the final base within 6.4e-16 m,
    qpos within 1.3e-14, with single and no support phases (a foot lifts). The bounds below
    leave orders of magnitude for rounding and would catch any wrong term."""
    sims = []
    for tick in TICKS:
        if tick == "python":
            monkeypatch.setenv(compiled.TICK_ENV, "python")
        sims.append(simulation_from_scene(STAND))
    monkeypatch.delenv(compiled.TICK_ENV)
    sc, sp = sims
    assert sc.controller.tick_name == "compiled"
    assert sp.controller.tick_name.startswith("python")
    assert sc.attractors is not sp.attractors
    for sim in sims:
        for _ in range(200):
            assert sim.step() is not None
        sim.add_push("DWYTorso", np.array(force), 0.1)
    worst = np.zeros(3000)
    supports = set()
    for k in range(3000):
        rc, rp = sc.step(), sp.step()
        assert rc is not None and rp is not None, (sc.status.message, sp.status.message)
        assert rc.state.contacts == rp.state.contacts and rc.state.touching == rp.state.touching
        supports.add(rc.state.touching)
        worst[k] = max(differences(rc.out, rp.out).values())
    base = float(np.abs(sc.data.qpos[:3] - sp.data.qpos[:3]).max())
    qpos = float(np.abs(sc.data.qpos - sp.data.qpos).max())
    print(
        f"\n[closed loop {force}] max torque diff: first 0.5 s {worst[:500].max():.3e}, "
        f"3 s {worst.max():.3e}; final base {base:.3e} m, qpos {qpos:.3e}; touching {supports}"
    )
    assert worst.max() <= 1e-8  # [N m], every channel, every tick (so also the first 0.5 s)
    assert base <= 1e-9 and qpos <= 1e-9  # [m], [m or rad]
    assert ("l_sole", "r_sole") in supports and len(supports) > 1  # a foot left the floor
    assert sc.status.ok and sp.status.ok


# --- 5. parameter changes reach C++ ---------------------------------------------------------
@pytest.fixture
def counted(
    robot, settled, hands, monkeypatch
) -> Iterator[tuple[tuple[WbmcController, WbmcController], list[str]]]:
    """A controller pair whose compiled tick records which attractors it repacks."""
    ctrls = pair(robot, lambda: every_attractor(hands), settled[2])
    tick = ctrls[0].compiled
    packed: list[str] = []
    original = tick._pack

    def counting(index, slot):
        packed.append(slot.attractor.name)
        return original(index, slot)

    monkeypatch.setattr(tick, "_pack", counting)
    yield ctrls, packed


def test_parameter_changes_reach_cpp_and_only_changed_ones_are_repacked(
    robot, settled, counted
) -> None:
    ctrls, packed = counted
    q0, _, _ = settled
    q, v = random_state(robot, q0, np.random.default_rng(8))
    contacts = ("l_sole",)
    # the first tick packs everything, the second nothing; FootLanding remembers both soles
    assert_same(*both(ctrls, q0, np.zeros(robot.nv), BOTH, 0.0), "first tick")
    assert sorted(packed) == sorted(a.name for a in ctrls[0].attractors)
    packed.clear()
    before, _ = both(ctrls, q, v, contacts, 0.0)
    assert packed == []

    new_target = ctrls[0].attractor("ee_l_wrist").target + np.array([0.0, 0.1, -0.1])
    changes: list[tuple[str, str, Callable[[Attractor], None]]] = [
        ("mom_j", "weight", lambda a: setattr(a, "weight", 2.5)),
        ("min_eff", "gain", lambda a: setattr(a, "gain", 0.3)),
        ("min_eff", "joint_weights in place", lambda a: a.joint_weights.update(LKneeSag=3.0)),
        ("min_eff", "reading", lambda a: setattr(a, "reading", "effort_direction")),
        ("ee_l_wrist", "enabled", lambda a: setattr(a, "enabled", False)),
        ("ee_l_wrist", "enabled", lambda a: setattr(a, "enabled", True)),
        ("ee_l_wrist", "target", lambda a: setattr(a, "target", new_target)),
        ("ee_torso", "force", lambda a: setattr(a, "force", np.array([0.0, 0.0, -20.0]))),
        ("ee_r_wrist", "mode", lambda a: setattr(a, "mode", "force")),
        ("lin_mom_com", "v_ref", lambda a: setattr(a, "v_ref", np.array([-0.2, 0.1, 0.0]))),
        ("ang_mom_com", "form", lambda a: setattr(a, "form", "squared")),
        ("jlim", "margin", lambda a: setattr(a, "margin", 0.3)),
        ("jlim", "margins", lambda a: setattr(a, "margins", {"LKneeSag": 0.0})),
        ("foot_land", "k_spring", lambda a: setattr(a, "k_spring", 1000.0)),
        ("foot_land", "weight 0", lambda a: setattr(a, "weight", 0.0)),
    ]
    worst = 0.0
    for name, what, change in changes:
        for c in ctrls:
            change(c.attractor(name))
        oc, op = both(ctrls, q, v, contacts, 0.0)
        worst = max(worst, assert_same(oc, op, f"after {name}.{what}"))
        # MinEff packs JLim's zone (its push fades before it: the quiet rest)
        expected = ["min_eff", name] if name == "jlim" else [name]
        assert packed == expected, f"{name}.{what}: repacked {packed}"
        assert not np.array_equal(oc.tau_attractors[name], before.tau_attractors[name]), (
            f"{name}.{what} changed nothing"
        )
        packed.clear()
        again, _ = both(ctrls, q, v, contacts, 0.0)  # nothing changed: nothing repacked
        assert packed == [] and np.array_equal(again.tau_total, oc.tau_total)
        before = oc
    # a changed list of attractors is followed too
    for c in ctrls:
        c.attractors.remove(c.attractor("ang_mom_com"))
    oc, op = both(ctrls, q, v, contacts, 0.0)
    worst = max(worst, assert_same(oc, op, "ang_mom_com removed"))
    assert "ang_mom_com" not in oc.tau_attractors
    print(f"\n[parameter changes] max diff {worst:.3e}")


def test_vector_parameters_are_read_only(hands) -> None:
    ee = every_attractor(hands)[6]
    with pytest.raises(ValueError, match="read-only"):
        ee.target[0] = 1.0
    version = ee.version
    ee.target = np.zeros(3)
    assert ee.version > version and not ee.target.flags.writeable


# --- 6. an attractor defined only in Python -------------------------------------------------
def define_probe() -> type[Attractor]:
    @dataclass
    class Probe(Attractor):
        """Probe: damps every generalized velocity."""

        kind: ClassVar[str] = "probe"
        label: ClassVar[str] = "Probe: velocity damping"
        gain: float = 1.0

        def generalized_force(self, state):
            return -self.gain * state.v

    return Probe


class DoubledMomJ(JointMomentum):
    """A compiled kind whose force is overridden in Python: it must run in Python."""

    @property
    def name(self) -> str:
        return "mom_j_doubled"

    def generalized_force(self, state):
        return 2.0 * super().generalized_force(state)


@pytest.mark.parametrize("gain", [2.0, 400.0], ids=["probe", "probe_saturating"])
def test_python_only_attractor_runs_beside_the_compiled_ones(robot, settled, hands, gain) -> None:
    q0, _, q_hold = settled
    with registered():
        probe = define_probe()

        def make() -> list[Attractor]:
            return [
                *every_attractor(hands),
                probe(weight=0.5, gain=gain),
                DoubledMomJ(weight=0.3),
            ]

        ctrls = pair(robot, make, q_hold)
        tick = ctrls[0].compiled
        worst = 0.0
        rng = np.random.default_rng(17)
        for support in ("double", "single_left", "flight"):
            q, v = random_state(robot, q0, rng)
            oc, op = both(ctrls, q, v, CONTACT_SETS[support], 0.0)
            worst = max(worst, assert_same(oc, op, f"{support}, gain {gain}"))
            assert [type(a).__name__ for a in tick.python_only] == ["Probe", "DoubledMomJ"]
            assert peak(oc, "probe") > 1e-3
            state = op.state
            np.testing.assert_allclose(
                oc.tau_attractors["probe"], 0.5 * state.project(-gain * v), rtol=0, atol=TOL
            )
            total = oc.tau_gc + sum(oc.tau_attractors.values())
            np.testing.assert_allclose(oc.tau_total, total, rtol=0, atol=TOL)
            limit = robot.tau_limit
            np.testing.assert_array_equal(oc.tau_cmd, np.clip(oc.tau_total, -limit, limit))
            if gain > 100:
                assert oc.saturated.any()
        print(f"\n[python-only gain {gain}] max diff {worst:.3e}")


# --- 7. choosing the tick -------------------------------------------------------------------
def test_tick_choice(robot, monkeypatch) -> None:
    with pytest.raises(ValueError, match="eq3"):
        WbmcController(robot, [], gc_method="eq2", tick="compiled")
    with pytest.raises(ValueError, match="tick must be"):
        WbmcController(robot, [], tick="fast")
    ctrl = WbmcController(robot, [], tick="python")
    assert ctrl.compiled is None and ctrl.tick_name.startswith("python")
    auto_eq2 = WbmcController(robot, [], gc_method="eq2")
    assert auto_eq2.compiled is None and "eq2" in auto_eq2.tick_name
    assert isinstance(WbmcController(robot, []).compiled, compiled.CompiledTick)
    monkeypatch.setenv(compiled.TICK_ENV, "python")
    env = WbmcController(robot, [])
    assert env.compiled is None and compiled.TICK_ENV in env.tick_name
    assert WbmcController(robot, [], tick="compiled").compiled is not None  # env: auto only


def test_copies_of_attractors_are_independent(robot, settled, hands) -> None:
    """deepcopy'd attractors (another way to give each controller its own) match too."""
    q0, v0, q_hold = settled
    base = every_attractor(hands)
    ctrls = (
        WbmcController(robot, copy.deepcopy(base), tick="compiled"),
        WbmcController(robot, copy.deepcopy(base), tick="python"),
    )
    for c in ctrls:
        c.reset(q_hold)
    assert_same(*both(ctrls, q0, v0, BOTH, 0.0), "copies, double")
    q, v = random_state(robot, q0, np.random.default_rng(2))
    assert_same(*both(ctrls, q, v, ("r_sole",), 0.001), "copies, single")


def test_mujoco_state_is_converted_in_cpp_as_in_python(robot, settled, hands) -> None:
    """``from_mujoco``: the compiled tick converts qpos/qvel (quaternion order, base velocity
    frame, joint order) in C++; the result equals Robot.q_from_mj / v_from_mj and the tick
    on the converted state."""
    q0, _, q_hold = settled
    fast, ref = pair(robot, partial(every_attractor, hands), q_hold)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q, v = random_state(robot, q0, rng)
        qpos = robot.qpos_from_pin(q)
        qvel = robot.qvel_from_pin(q, v)
        a = fast.from_mujoco(qpos, qvel, ("l_sole", "r_sole"), 1.0)
        b = ref(robot.q_from_mj(qpos), robot.v_from_mj(qpos, qvel), ("l_sole", "r_sole"), 1.0)
        assert np.abs(a.state.q - robot.q_from_mj(qpos)).max() <= 1e-15
        assert np.abs(a.state.v - robot.v_from_mj(qpos, qvel)).max() <= 1e-12
        assert_same(a, b, "from_mujoco")


def test_info_and_the_status_line_name_the_tick(capsys, monkeypatch) -> None:
    """`wbmc info` says which tick runs; `--tick python` switches, and the simulation's
    status line (Snapshot.tick_name) follows."""
    from wbmc.app.cli import main

    assert main(["info"]) == 0
    assert "controller tick: compiled (C++, cpp/)" in capsys.readouterr().out
    monkeypatch.setenv("WBMC_TICK", "auto")  # restored after the test (the CLI sets it)
    assert main(["info", "--tick", "python"]) == 0
    assert "controller tick: python (WBMC_TICK=python)" in capsys.readouterr().out
    from wbmc.loop import SimLoop

    sim = simulation_from_scene(REPO / "scenes" / "stand.toml")
    assert SimLoop(sim).snapshot().tick_name.startswith("python")


# --- 8. the compiled kinds, and no parameter default on the C++ side ------------------------
def test_compiled_kinds_are_the_python_classes_that_declare_a_compiled_form(robot, hands) -> None:
    """cpp/controller.hpp's one table of kinds (``_wbmc_tick.kinds()``) against the registry:
    a class overriding ``compiled_params`` has a C++ twin, and every twin has such a class."""
    kinds = compiled.compiled_kinds()
    assert len(set(kinds)) == len(kinds), kinds
    declared = {c.kind for c in attractor_classes() if compiled.declares_compiled(c)}
    assert set(kinds) == declared
    tick = compiled.CompiledTick(robot)
    for kind in declared:  # at its defaults (on a site of the model), each packs a vector
        cls = attractor_class(kind)
        sited = cls.per_site or "site" in {p.name for p in cls.params()}  # (a required site)
        packed = (cls(site="l_wrist") if sited else cls()).compiled_params(tick.robot)
        assert isinstance(packed, np.ndarray) and packed.ndim == 1, kind
        tick.cpp.clear()
        tick.cpp.set(tick.cpp.add(kind), True, 1.0, packed)
    # every compiled kind is in the drift test (the stepping attractor's fields act over a
    # run, not in one tick: tests/test_compiled_swing.py runs it at non-default values;
    # ContactShare acts on point feet only: tests/test_contact_share.py runs it on Go2)
    assert set(non_default(hands)) == declared - {"swing_foot", "contact_share"}
    assert not compiled.declares_compiled(DoubledMomJ)  # the torque is overridden in Python
    with pytest.raises(ValueError, match="no compiled attractor of kind 'probe'; compiled: "):
        tick.cpp.add("probe")


def non_default(hands: dict[str, np.ndarray]) -> dict[str, list[dict[str, object]]]:
    """Per compiled kind, settings where every field (dataclass init field: weight, enabled,
    the parameters, an end effector's site) takes a value other than its Python default,
    spread over contexts where it acts (a bound that clips, a mode that reads it, on)."""
    return {
        "min_eff": [
            {
                "weight": 0.8,
                "gain": 0.3,
                "reading": "effort_direction",
                "joint_weights": {"RKneeSag": 2.0, "LAnkSag": 0.5, "WaistSag": 0.0},
                "tau_max": 2.0,  # clips (the default 10 N m does not, at this gain)
            },
            {"reading": "sign_effort", "gain": 0.02, "tau_max": 0.0},
            {"limit_fade": 0.3},  # (beside JLim: _one_attractor_torque)
            {"enabled": False},
        ],
        "mom_j": [{"weight": 0.9, "gain": 4.0}, {"enabled": False}],
        "upright": [  # (off by default; on another site than the torso's)
            {
                "enabled": True,
                "site": "l_wrist",
                "weight": 0.7,
                "k_rot": 800.0,
                "k_rot_damper": 25.0,
                "free_tilt": 0.05,
            },
        ],
        "lin_mom_com": [
            {"weight": 1.1, "gain": 2.0, "v_ref": np.array([0.1, -0.05, 0.02]), "eps": 0.2},
            {"gain": 2.0, "form": "squared", "v_ref": np.array([0.1, -0.05, 0.02])},
            {"com_gain": 2.0, "com_ref": np.array([0.04, -0.03, 0.3])},
            {"enabled": False},
        ],
        "ang_mom_com": [
            {"weight": 1.2, "gain": 1.5, "l_ref": np.array([0.2, -0.1, 0.05]), "eps": 0.3},
            {"gain": 1.5, "form": "squared", "l_ref": np.array([0.2, -0.1, 0.05])},
            {"enabled": False},
        ],
        "jlim": [
            {
                "weight": 0.7,
                "margin": 0.2,
                "margins": {"RKneeSag": 0.25, "LElbj": 0.1, "WaistYaw": 0.0},
                "k_spring": 1500.0,
                "k_damper": 5.0,
            },
            {"enabled": False},
        ],
        "foot_land": [
            {
                "weight": 0.6,
                "k_spring": 2500.0,
                "k_damper": 60.0,
                "k_rot": 80.0,
                "k_rot_damper": 5.0,
                "max_force": 0.0,  # unbounded (the default 300 N clips here)
            },
            {"k_spring": 2500.0, "max_force": 20.0},
            {"slide_speed": 0.1},  # the touching l_sole moves faster: pulled back too
            {"creep_tolerance": 1e-4},  # the l_sole support moved from where it landed
            {"press": 0.03},  # the lifted r_sole's target below where it stood
            {"enabled": False},
        ],
        "ee": [
            {
                "site": "l_wrist",
                "enabled": True,
                "weight": 1.3,
                "target": hands["l_wrist"] + np.array([0.05, 0.02, 0.1]),
                "target_velocity": np.array([0.1, 0.0, -0.05]),
                "k_spring": 350.0,
                "k_damper": 12.0,
                "max_force": 0.0,  # unbounded (the default 40 N clips here)
            },
            {
                "site": "l_wrist",
                "enabled": True,
                "mode": "force",
                "force": np.array([5.0, -3.0, 10.0]),
                "max_force": 8.0,  # clips |F| = 11.6 N
            },
        ],
    }


def _fields(cls: type[Attractor]) -> dict[str, object]:
    """Every init field of an attractor class and its default."""
    out: dict[str, object] = {}
    for f in dataclasses.fields(cls):
        if f.init and not f.metadata.get("runtime"):
            has_default = f.default is not dataclasses.MISSING
            out[f.name] = f.default if has_default else f.default_factory()  # type: ignore[misc]
    return out


def _one_attractor_torque(
    robot: Robot, settled: tuple[np.ndarray, np.ndarray, np.ndarray], attractor: Attractor
) -> np.ndarray:
    """The weighted torque of one attractor alone on a lifted right sole (after a tick on both
    soles, so FootLanding has somewhere to return it), compiled and Python asserted equal.
    MinEff runs beside a JLim of wide zones (margin 0.3), whose zone its push respects."""
    q0, v0, q_hold = settled
    beside = [JointLimits(margin=0.3)] if isinstance(attractor, MinEffort) else []
    ctrls = pair(robot, lambda: [copy.deepcopy(attractor), *copy.deepcopy(beside)], q_hold)
    assert ctrls[0].compiled.python_only == [], f"{attractor.kind} did not run compiled"
    assert_same(*both(ctrls, q0, v0, BOTH, 0.0), f"{attractor!r}, both soles")
    q, v = random_state(robot, q0, np.random.default_rng(19))
    oc, op = both(ctrls, q, v, ("l_sole",), 0.001, ("l_sole",))
    assert_same(oc, op, repr(attractor))
    return op.tau_attractors[attractor.name]


@pytest.mark.parametrize(
    "kind",
    [
        c.kind
        for c in attractor_classes()
        if compiled.declares_compiled(c)
        and c.kind not in ("swing_foot", "contact_share")  # (their own files')
    ],
)
def test_every_packed_field_reaches_cpp_at_non_default_values(robot, settled, hands, kind) -> None:
    """C++ keeps no default of its own (cpp/attractors/ members start NaN or -1): every value
    comes from ``compiled_params``. Per field: the compiled tick equals the Python one with
    the field at a non-default value and with it back at its default (an end effector's
    required site: at another site), and the Python torque
    differs between the two, so the field acts and C++ read it rather than a copy of the
    default. Every field of the class must be covered: a new field needs an entry above."""
    cls = attractor_class(kind)
    defaults = _fields(cls)
    covered: set[str] = set()
    for context in non_default(hands)[kind]:
        unknown = set(context) - set(defaults)
        assert not unknown, f"{kind}: {unknown} are not fields of {cls.__name__}"
        at_context = _one_attractor_torque(robot, settled, cls(**copy.deepcopy(context)))
        for name, value in context.items():
            assert not _equal(value, defaults[name]), f"{kind}.{name}: {value!r} is the default"
            rest = {k: x for k, x in context.items() if k != name}
            if name == "site":  # required (no usable default): another site of the model
                rest["site"] = "r_wrist"
            at_default = _one_attractor_torque(robot, settled, cls(**copy.deepcopy(rest)))
            if np.abs(at_default - at_context).max() > 1e-6:
                covered.add(name)
    missed = set(defaults) - covered
    assert not missed, f"{kind}: no context where {sorted(missed)} changes the torque"


def _equal(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    return a == b


def _run_raw(tick: compiled.CompiledTick, q: np.ndarray, v: np.ndarray, slots: int) -> bool:
    c = tick.robot.robot
    mask = tick.robot.mask(BOTH)
    rows, saturated = np.empty((3 + slots, c.n)), np.empty(c.n, dtype=bool)
    state = np.empty(tick._state_size)
    lock = np.zeros(0, dtype=bool)
    return tick.cpp.run(q, v, False, mask, mask, lock, True, rows, saturated, state)


def test_an_unset_or_badly_packed_attractor_is_refused(robot, settled, hands) -> None:
    """No parameter defaults on the C++ side: an attractor added but never set() does not
    run, and a short vector or a choice or site out of range is refused, naming the field."""
    q0, v0, _ = settled
    tick = compiled.CompiledTick(robot)
    for a in every_attractor(hands)[:7]:  # one of each compiled kind
        packed = np.asarray(a.compiled_params(tick.robot), dtype=float)
        tick.cpp.clear()
        assert tick.cpp.add(a.kind) == 0
        with pytest.raises(ValueError, match=rf"slot 0 \({a.kind}\) has no parameters"):
            _run_raw(tick, q0, v0, 1)
        short = packed[:4] if a.kind == "foot_land" else packed[:-1]  # (soles: any number)
        for bad in (np.zeros(0), short):
            with pytest.raises(ValueError, match=rf"{a.kind}: expected \d+ packed parameters"):
                tick.cpp.set(0, True, 1.0, bad)
        with pytest.raises(ValueError, match="slot 0"):  # a refused set() leaves it unset
            _run_raw(tick, q0, v0, 1)
        with pytest.raises(ValueError, match=rf"{a.kind}.weight"):
            tick.cpp.set(0, True, float("nan"), packed)
        tick.cpp.set(0, True, 1.0, packed)
        assert _run_raw(tick, q0, v0, 1)
    bad_choices = {  # (kind, packed index, value, message)
        "ee": [(0, 99.0, r"ee\.site: expected a site index in \[0, "), (1, 2.0, r"ee\.mode")],
        "min_eff": [(1, 3.0, r"min_eff\.reading: expected an index in \[0, 2\]")],
        "lin_mom_com": [(1, 0.5, r"lin_mom_com\.form")],
        "foot_land": [(8, -1.0, r"foot_land\.site")],
    }
    for a in every_attractor(hands)[:7]:
        for index, value, message in bad_choices.get(a.kind, []):
            packed = np.array(a.compiled_params(tick.robot), dtype=float)
            packed[index] = value
            tick.cpp.clear()
            tick.cpp.add(a.kind)
            with pytest.raises(ValueError, match=message):
                tick.cpp.set(0, True, 1.0, packed)
