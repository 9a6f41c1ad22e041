"""Shared helpers for the controller tests: random postures and states near the keyframes."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from wbmc.model import Robot
from wbmc.state import RobotState, Workspace

CONTACT_SETS = {
    "double": ("l_sole", "r_sole"),
    "single_left": ("l_sole",),
    "single_right": ("r_sole",),
    "flight": (),
}


def keyframe_q(robot: Robot, key: str = "stand") -> np.ndarray:
    data = mujoco.MjData(robot.mj)
    mujoco.mj_resetDataKeyframe(robot.mj, data, robot.mj.key(key).id)
    return robot.q_from_mj(data.qpos)


def random_posture(robot: Robot, rng: np.random.Generator, scale: float = 0.25) -> np.ndarray:
    """A random configuration around `stand`: tilted, shifted base, joints kept within limits."""
    q = pin.integrate(robot.pin, keyframe_q(robot), rng.normal(scale=scale, size=robot.nv))
    q[7:] = np.clip(q[7:], robot.q_lower + 0.02, robot.q_upper - 0.02)
    return q


def state_at(
    ws: Workspace,
    q: np.ndarray,
    v: np.ndarray | None = None,
    contacts: tuple[str, ...] = CONTACT_SETS["double"],
    gc_method: str = "eq3",
) -> RobotState:
    v = np.zeros(ws.robot.nv) if v is None else v
    return RobotState.compute(ws, q, v, contacts, gc_method=gc_method)


def settled_stand(ticks: int = 300) -> tuple[Robot, np.ndarray, np.ndarray]:
    """COMAN's model (scenes/stand.toml's effort limit) and (q, v) after ``ticks`` ticks of
    that scene."""
    from wbmc.scene import load_scene, simulation_from_scene
    from wbmc.scene.build import default_robot

    robot = default_robot(float(load_scene("scenes/stand.toml").effort_limit))
    sim = simulation_from_scene("scenes/stand.toml")
    for _ in range(ticks):
        assert sim.step() is not None
    d = sim.data
    return robot, robot.q_from_mj(d.qpos), robot.v_from_mj(d.qpos, d.qvel)


def sole_and_jacobian(
    robot: Robot, q: np.ndarray, site: str = "l_sole"
) -> tuple[np.ndarray, np.ndarray]:
    """(a site's position [m], its 3 x nv world-aligned linear Jacobian) at q, from pinocchio."""
    import pinocchio as pin

    data = robot.pin.createData()
    frame = robot.pin.getFrameId(site)
    pin.computeJointJacobians(robot.pin, data, q)
    pin.updateFramePlacements(robot.pin, data)
    jac = pin.getFrameJacobian(robot.pin, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
    return data.oMf[frame].translation.copy(), jac


def nullspace(jc: np.ndarray) -> np.ndarray:
    """Independent null-space basis of Jc (SVD with a generous rank cut)."""
    if jc.shape[0] == 0:
        return np.eye(jc.shape[1])
    _, sv, vt = np.linalg.svd(jc)
    return vt[int(np.sum(sv > 1e-9 * sv[0])) :].T


def wait_until(pred: Callable[[], object], timeout: float = 60.0, period: float = 0.01) -> object:
    """Poll ``pred`` until it is true and return its value (False at the deadline);
    ``timeout`` [s] is only when to give up."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = pred()
        if value:
            return value
        time.sleep(period)
    return False


def wait_for(fn: Callable[[], object], ok: Callable[[object], bool], timeout: float, what: str):  # noqa: ANN201
    """Poll ``fn()`` every 50 ms until ``ok(value)``; return the value. Raises TimeoutError
    naming ``what`` at the deadline (``timeout`` [s] is only when to give up)."""
    deadline = time.monotonic() + timeout
    while True:
        value = fn()
        if ok(value):
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what}: still {value!r} after {timeout} s")
        time.sleep(0.05)


def reset_and_wait(app: Any, *, resume: bool = True, min_sim_time: float = 0.0) -> None:
    """Click the playground's Reset (after resuming the loop, unless not ``resume``) and wait
    until the loop has reset and the GUI shows it (and, with ``min_sim_time`` [s], until the
    reset robot has stepped past it); asserted."""
    resets = app.loop.snapshot().resets
    if resume:
        app.loop.resume()
    app.gui.reset.value = True  # a click
    assert wait_until(lambda: app.loop.snapshot().resets > resets)
    assert wait_until(lambda: app._last_resets == app.loop.snapshot().resets)  # GUI refreshed
    if min_sim_time > 0.0:
        assert wait_until(lambda: app.loop.snapshot().sim_time > min_sim_time)


def paced_steps(loop, wall_s: float) -> int:  # noqa: ANN001 - a wbmc.loop.SimLoop
    """The control steps the loop's real-time pacing grants for the next ``wall_s`` of its
    clock: ``speed * wall_s / dt`` when it follows the speed. The loop is paused for the
    count (a paused loop restarts its clock each turn: nothing is due yet) and resumed
    after; read in the loop thread. A count from the loop's own rule, not a timing."""
    dt = loop.sim.model.opt.timestep
    loop.pause()

    def count(sim) -> int:  # noqa: ANN001
        assert loop.paused and sim.time == loop.pacer.sim0  # the clock starts at the sim's time
        return loop.pacer.steps_due(loop.pacer.wall0 + wall_s, sim.time, dt)

    loop.submit(lambda sim: None, wait=True)  # one turn paused: the clock restarted
    loop.submit(lambda sim: None, wait=True)
    try:
        return int(loop.submit(count, wait=True))
    finally:
        loop.resume()


from browser import CAMERA_MESSAGE  # noqa: E402,F401  (re-exported: the tests' import)


@contextmanager
def running_playground(
    scene: str | None = None, min_sim_time: float = 0.0, **config: Any
) -> Iterator[Any]:
    """A playground on ``scene`` (the default one: stand), Rerun off, on a free loopback port,
    serving its page (and stepping past ``min_sim_time`` [s]), stopped on exit. ``config``:
    more :class:`~wbmc.app.playground.PlaygroundConfig` fields."""
    from browser import free_port, wait_for_http
    from wbmc.app.playground import Playground, PlaygroundConfig

    extra = {} if scene is None else {"scene": scene}
    playground = Playground(PlaygroundConfig(port=free_port(), rerun="off", **extra, **config))
    playground.start()
    try:
        wait_for_http(playground.url)
        if min_sim_time > 0.0:
            assert wait_until(
                lambda: playground.loop.snapshot().sim_time > min_sim_time, timeout=60.0
            )
        yield playground
    finally:
        playground.stop()


Check = Callable[[], object] | float


def as_a_browser(app: Any, steps: list[tuple[list[tuple[Any, Any]], Check]]) -> None:  # noqa: ANN401
    """One raw websocket client of ``app``'s page (its own origin) sends, per step, GUI
    updates ``(handle, value)`` in order, then waits: a number of seconds, or until the step's
    check holds (30 s at most; asserted)."""
    import asyncio

    import msgspec
    import viser
    import websockets

    port = app.server.get_port()

    async def run() -> None:
        async with websockets.connect(
            f"ws://127.0.0.1:{port}",
            additional_headers={"Origin": f"http://127.0.0.1:{port}"},
            subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None,
        ) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA_MESSAGE))
            for updates, check in steps:
                for handle, value in updates:
                    msg = {"type": "GuiUpdateMessage", "uuid": handle._impl.uuid,
                           "updates": {"value": value}}  # fmt: skip
                    await ws.send(msgspec.msgpack.encode(msg))
                if not callable(check):
                    await asyncio.sleep(check)
                    continue
                for _ in range(600):
                    await asyncio.sleep(0.05)
                    if check():
                        break
                assert check(), updates

    asyncio.run(run())
