"""The controller without a simulator, pure overlays, snapshots of copies, and the
thread contract (no UI call from the loop thread, no UI callback waiting on the loop)."""

from __future__ import annotations

import copy
import dataclasses
import threading
import time

import mujoco
import numpy as np
import pytest
from browser import free_port

from wbmc.attractors import JointMomentum
from wbmc.controller import WbmcController
from wbmc.loop import SimLoop
from wbmc.model import load_robot
from wbmc.overlay import overlay_data
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.sim import Simulation, default_attractors


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def test_controller_runs_without_a_simulation_and_equals_the_simulations_tick(robot) -> None:
    sim = Simulation(robot, default_attractors(), keyframe="stand")
    for _ in range(50):
        sim.step()
    d = sim.data
    q, v = robot.q_from_mj(d.qpos), robot.v_from_mj(d.qpos, d.qvel)
    contacts = sim.contacts(d)
    touching = sim.contacts.touching(d)
    ctrl = WbmcController(robot, default_attractors())  # its own attractors, same values
    ctrl.reset(d.qpos[robot.mj_qpos_idx])
    ctrl.attractor("foot_land").touchdown.update(
        copy.deepcopy(sim.attractor("foot_land").touchdown)
    )
    out = ctrl(q, v, contacts, sim.time, touching=touching)
    ref = sim.controller(q, v, contacts, sim.time, touching=touching)
    assert out.fault is None
    np.testing.assert_allclose(out.tau_cmd, ref.tau_cmd, atol=1e-12)
    assert set(out.tau_attractors) == {a.name for a in default_attractors()}


def test_controller_holds_before_the_start_and_guards_finiteness(robot) -> None:
    ctrl = WbmcController(robot, default_attractors(), wbmc_start=1.0)
    data = mujoco.MjData(robot.mj)
    mujoco.mj_resetDataKeyframe(robot.mj, data, robot.mj.key("stand").id)
    q = robot.q_from_mj(data.qpos)
    v = np.zeros(robot.nv)
    ctrl.reset(data.qpos[robot.mj_qpos_idx])
    before = ctrl(q, v, ("l_sole", "r_sole"), 0.5)
    assert not ctrl.wbmc_on and all(not t.any() for t in before.tau_attractors.values())
    np.testing.assert_allclose(before.tau_total, before.tau_gc, atol=1e-9)  # at rest, on target
    after = ctrl(q, v, ("l_sole", "r_sole"), 1.0)
    assert ctrl.wbmc_on and any(t.any() for t in after.tau_attractors.values())
    ctrl.attractor("mom_j").gain = np.nan
    bad = ctrl(q, np.ones(robot.nv), (), 1.1)  # moving: MomJ's torque is nan * M v
    assert bad.fault is not None and "mom_j" in bad.fault


def test_reset_clears_attractor_memory(robot, monkeypatch) -> None:
    # the Python tick's memory lives in the attractors (the compiled tick's in C++:
    # test_compiled.py checks its reset)
    monkeypatch.setenv("WBMC_TICK", "python")
    sim = simulation_from_scene(resolve_scene("stand"))
    for _ in range(20):
        sim.step()
    landing = sim.attractor("foot_land")
    assert landing.touchdown  # it remembers where the soles stood
    landing.reset()
    assert landing.touchdown == {}
    jlim = sim.attractor("jlim")
    sim.step()
    assert jlim.margin_cache
    sim.controller.reset(sim.data.qpos[sim.robot.mj_qpos_idx])
    assert jlim.margin_cache == {}


def test_overlay_never_changes_the_contact_estimator(robot) -> None:
    sim = Simulation(robot, default_attractors(), keyframe="stand")
    for _ in range(30):
        sim.step()
    sim.data.qpos[2] += 0.02  # lift the robot: the soles stop pressing
    mujoco.mj_forward(sim.model, sim.data)

    def estimator_state() -> dict:  # without the cache of array views (not state)
        return {k: v for k, v in vars(sim.contacts).items() if k != "_views"}

    before = copy.deepcopy(estimator_state())
    for _ in range(5):
        ov = overlay_data(sim.model, sim.data, sim.last_contacts, sim.contacts)
    after = estimator_state()
    assert before.keys() == after.keys()
    for key, value in before.items():
        np.testing.assert_equal(after[key], value, err_msg=key)
    assert len(ov.support_polygon) >= 3  # drawn from the tick's contacts, not re-estimated


def _walk(obj, path="snap"):
    """Every leaf of a snapshot with its path."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            yield from _walk(getattr(obj, f.name), f"{path}.{f.name}")
    elif isinstance(obj, dict):
        for k, v in obj.items():
            yield from _walk(v, f"{path}[{k!r}]")
    elif isinstance(obj, (tuple, list)):
        for i, v in enumerate(obj):
            yield from _walk(v, f"{path}[{i}]")
    else:
        yield path, obj


def test_snapshot_holds_copies_and_plain_values() -> None:
    sim = simulation_from_scene(resolve_scene("stand"))
    loop = SimLoop(sim, pacing="fast")
    loop.start()
    try:
        deadline = time.monotonic() + 60
        while loop.snapshot().last is None and time.monotonic() < deadline:
            time.sleep(0.01)
        loop.pause()
        while not loop.snapshot().paused and time.monotonic() < deadline:
            time.sleep(0.01)
        snap = loop.snapshot()
        live = [sim.data.qpos, sim.data.xpos, sim.data.xquat, sim.data.site_xpos]
        live += [sim.data.subtree_com, sim.data.qvel]
        for a in sim.attractors:
            live += [v for v in vars(a).values() if isinstance(v, np.ndarray)]
        plain = (float, int, str, bool, type(None), np.bool_, np.floating, np.integer)
        for path, leaf in _walk(snap):
            if isinstance(leaf, np.ndarray):
                assert not any(np.shares_memory(leaf, x) for x in live), path
            else:
                assert isinstance(leaf, plain), f"{path} is a {type(leaf).__name__}"
        assert snap.attractor("mom_j").values["gain"] == sim.attractor("mom_j").gain
        assert snap.last is not None and set(snap.last.tau_attractors) == set(
            a.name for a in sim.attractors
        )
    finally:
        loop.stop()


@pytest.fixture(scope="module")
def app():
    from wbmc.app.playground import Playground, PlaygroundConfig

    pg = Playground(PlaygroundConfig(port=free_port(), rerun="off"))
    pg.start()
    deadline = time.monotonic() + 60
    while pg.loop.snapshot().sim_time < 0.1 and time.monotonic() < deadline:
        time.sleep(0.02)
    yield pg
    pg.stop()


def test_no_gui_callback_waits_on_the_loop(app, monkeypatch) -> None:
    """Every GUI path, good values and bad: no UI callback waits for the loop's answer (the
    render thread may, to show a reset's values)."""
    waits: list[str] = []
    submit = app.loop.submit

    def spy(fn, wait=False, timeout=5.0, robots="edited"):
        if wait and threading.current_thread().name != "wbmc-render":  # (it may, briefly)
            waits.append(threading.current_thread().name)
        return submit(fn, wait=wait, timeout=timeout, robots=robots)

    monkeypatch.setattr(app.loop, "submit", spy)
    app.gui.weight["mom_j"].value = 0.2
    app.gui.weight["mom_j"].value = 99.0  # refused: reverted from the snapshot
    app.gui.params[("jlim", "margin")].value = 0.9  # refused
    app.gui.params[("min_eff", "reading")].value = "bogus"  # refused
    app.gui.params[("lin_mom_com", "v_ref")].value = (0.1, 0.0, 0.0)
    app.gui.enabled["ang_mom_com"].value = False
    app.gui.push.value = "left"
    assert app.set_target("r_wrist", np.array([0.3, -0.2, 0.8]))
    assert not app.set_target("r_wrist", np.array([np.nan, 0.0, 0.0]))
    app.release_target("r_wrist")
    app.gui.scene.value = "no_such_scene"  # refused
    app.gui.pause.value = True
    app.gui.step.value = True
    app.gui.resume.value = True
    app.gui.reset.value = True
    assert waits == []


def test_the_loop_thread_never_calls_the_ui(app, monkeypatch) -> None:
    """A request that fails in the loop reports through the notices queue: the browsers are
    told by the render thread."""
    threads: list[str] = []
    get_clients = app.server.get_clients

    def spy():
        threads.append(threading.current_thread().name)
        return get_clients()

    monkeypatch.setattr(app.server, "get_clients", spy)
    n = len(app.notices)
    app.commands.submit(lambda sim: sim.attractor("no_such_attractor"), "probe request")
    deadline = time.monotonic() + 30
    while len(app.notices) == n and time.monotonic() < deadline:
        time.sleep(0.01)
    assert "probe request refused" in list(app.notices)[-1]
    while not threads and time.monotonic() < deadline:
        time.sleep(0.01)
    assert threads and "wbmc-sim" not in threads and set(threads) == {"wbmc-render"}


def test_weight_change_reaches_the_tick(app) -> None:
    """Plain values in, a changed attractor out: the snapshot shows what the tick used."""
    app.gui.weight["mom_j"].value = float(np.log10(0.5))
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        view = app.loop.snapshot().attractor("mom_j")
        if view is not None and view.values["weight"] == pytest.approx(0.5):
            break
        time.sleep(0.01)
    assert app.loop.snapshot().attractor("mom_j").values["weight"] == pytest.approx(0.5)
    assert isinstance(app.loop.submit(lambda s: s.attractor("mom_j"), wait=True), JointMomentum)


def test_no_class_over_350_lines_and_no_module_over_600_in_wbmc_and_app() -> None:
    """The size limits (a god class or module is a sign a job wants its own file)."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    too_big = []
    for path in sorted([*root.glob("wbmc/**/*.py"), *root.glob("app/**/*.py")]):
        source = path.read_text()
        lines = source.count("\n")
        if lines > 600:
            too_big.append(f"{path.relative_to(root)}: module of {lines} lines")
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.ClassDef) and node.end_lineno is not None:
                size = node.end_lineno - node.lineno + 1
                if size > 350:
                    too_big.append(f"{path.relative_to(root)}: class {node.name} of {size} lines")
    assert not too_big, too_big
