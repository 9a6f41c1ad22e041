"""MinEff's effort gradient (Eq. 5) in the compiled tick: two passes over the tree
(cpp/effort.hpp) against the Python reference (wbmc/effort.py: pinocchio's derivative
algorithms), on soles (COMAN) and point feet (the quadruped, Unitree's Go2), in every support
and in flight, weighted and not; and against central finite differences of the effort itself."""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np
import pinocchio as pin
import pytest
from robots import publisher_scene

from wbmc.attractors import MinEffort
from wbmc.bringup import init_scene
from wbmc.controller import WbmcController
from wbmc.effort import effort, effort_gradient
from wbmc.model import Robot
from wbmc.scene import parse_scene_text, resolve_scene, simulation_from_scene
from wbmc.state import RobotState, Workspace

RTOL = 1e-9  # relative to the gradient's largest component


@cache
def settled(name: str) -> tuple[Robot, np.ndarray]:
    """A robot and its configuration after 0.2 s standing in its scene."""
    if name == "go2":
        sim = simulation_from_scene(parse_scene_text(init_scene(publisher_scene("go2")).text))
    else:
        sim = simulation_from_scene(resolve_scene(name))
    for _ in range(200):
        assert sim.step() is not None
    return sim.robot, sim.robot.q_from_mj(sim.data.qpos)


def support_sets(robot: Robot) -> list[tuple[str, ...]]:
    """Every support that holds the base in all six directions (Eq. 3's base block invertible):
    one or two soles, three or four point feet; and none (flight)."""
    sites = robot.contact_sites
    sizes = (3, 4) if robot.point_contacts else (1, 2)
    sets = [c for k in sizes for c in itertools.combinations(sites, k)]
    return [*sets, ()]


def perturbed(
    robot: Robot, q0: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    q = pin.integrate(robot.pin, q0, rng.normal(scale=0.15, size=robot.nv))
    q[7:] = np.clip(q[7:], robot.q_lower, robot.q_upper)
    return q, rng.normal(scale=0.5, size=robot.nv)


@pytest.mark.parametrize("name", ["stand", "quadruped", "go2"])
@pytest.mark.parametrize("weighted", [False, True])
def test_compiled_gradient_equals_pinocchios_derivatives(name: str, weighted: bool) -> None:
    robot, q0 = settled(name)
    ctrl = WbmcController(robot, [MinEffort()], tick="compiled")
    assert ctrl.compiled is not None, "the compiled tick was not built"
    cpp, mask = ctrl.compiled.cpp, ctrl.compiled.robot.mask
    ws = Workspace(robot)
    rng = np.random.default_rng(3)
    w = rng.uniform(0.2, 3.0, robot.n) if weighted else None
    worst = 0.0
    for contacts in support_sets(robot):
        for _ in range(2):
            q, v = perturbed(robot, q0, rng)
            state = RobotState.compute(ws, q, v, contacts)
            reference = effort_gradient(state, w)
            compiled = cpp.effort_gradient(q, v, mask(contacts), np.array([]) if w is None else w)
            scale = np.abs(reference).max()
            assert scale > 1.0, (contacts, scale)  # a real gradient, every row compared
            err = np.abs(compiled - reference).max() / scale
            assert err < RTOL, (name, contacts, err)
            worst = max(worst, err)
    print(f"\n[{name}, weighted={weighted}] max relative |compiled - python| = {worst:.2e}")


@pytest.mark.parametrize("name", ["stand", "quadruped"])
def test_compiled_gradient_equals_finite_differences(name: str) -> None:
    """The other check: the effort (Eq. 4) differenced along ``pin.integrate(q, +-eps e_k)``."""
    robot, q0 = settled(name)
    ctrl = WbmcController(robot, [MinEffort()], tick="compiled")
    assert ctrl.compiled is not None
    ws = Workspace(robot)
    rng = np.random.default_rng(11)
    eps = 1e-6
    for contacts in (support_sets(robot)[0], support_sets(robot)[-2], ()):
        q, v = perturbed(robot, q0, rng)
        compiled = ctrl.compiled.cpp.effort_gradient(
            q, v, ctrl.compiled.robot.mask(contacts), np.array([])
        )
        numeric = np.zeros(robot.nv)
        for k in range(robot.nv):
            dq = np.zeros(robot.nv)
            dq[k] = eps
            up = effort(RobotState.compute(ws, pin.integrate(robot.pin, q, dq), v, contacts))
            down = effort(RobotState.compute(ws, pin.integrate(robot.pin, q, -dq), v, contacts))
            numeric[k] = (up - down) / (2 * eps)
        scale = np.abs(numeric).max()
        assert scale > 1.0
        assert np.abs(compiled - numeric).max() / scale < 1e-5, contacts


def test_a_wrong_size_is_refused() -> None:
    robot, q0 = settled("stand")
    ctrl = WbmcController(robot, [MinEffort()], tick="compiled")
    assert ctrl.compiled is not None
    v = np.zeros(robot.nv)
    with pytest.raises(ValueError, match="w: expected n"):
        ctrl.compiled.cpp.effort_gradient(q0, v, 0, np.ones(robot.n + 1))
    with pytest.raises(ValueError, match="expected q"):
        ctrl.compiled.cpp.effort_gradient(q0[:-1], v, 0, np.array([]))
