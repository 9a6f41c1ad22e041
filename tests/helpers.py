"""Shared helpers for the controller tests: random postures and states near the keyframes."""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np
import pinocchio as pin

from wbmc.model import Coman
from wbmc.state import RobotState, Workspace

CONTACT_SETS = {
    "double": ("l_sole", "r_sole"),
    "single_left": ("l_sole",),
    "single_right": ("r_sole",),
    "flight": (),
}


def keyframe_q(coman: Coman, key: str = "stand") -> np.ndarray:
    data = mujoco.MjData(coman.mj)
    mujoco.mj_resetDataKeyframe(coman.mj, data, coman.mj.key(key).id)
    return coman.q_from_mj(data.qpos)


def random_posture(coman: Coman, rng: np.random.Generator, scale: float = 0.25) -> np.ndarray:
    """A random configuration around `stand`: tilted, shifted base, joints kept within limits."""
    q = pin.integrate(coman.pin, keyframe_q(coman), rng.normal(scale=scale, size=coman.nv))
    q[7:] = np.clip(q[7:], coman.q_lower + 0.02, coman.q_upper - 0.02)
    return q


def state_at(
    ws: Workspace,
    q: np.ndarray,
    v: np.ndarray | None = None,
    contacts: tuple[str, ...] = CONTACT_SETS["double"],
    gc_method: str = "eq3",
) -> RobotState:
    v = np.zeros(ws.coman.nv) if v is None else v
    return RobotState.compute(ws, q, v, contacts, gc_method=gc_method)


def nullspace(jc: np.ndarray) -> np.ndarray:
    """Independent null-space basis of Jc (SVD with a generous rank cut)."""
    if jc.shape[0] == 0:
        return np.eye(jc.shape[1])
    _, sv, vt = np.linalg.svd(jc)
    return vt[int(np.sum(sv > 1e-9 * sv[0])) :].T


def wait_until(pred: Callable[[], object], timeout: float = 60.0) -> bool:
    """Poll ``pred`` until it is true; ``timeout`` [s] is only when to give up (a deadline)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.01)
    return False
