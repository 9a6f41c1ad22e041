"""The WBMC controller (Eq. 1): gravity compensation plus the weighted attractor torques."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from wbmc.attractors.base import Attractor
from wbmc.state import RobotState


@dataclass
class ControlOutput:
    """One tick's torques [N m], each (n,), in the model's joint order.

    Attributes:
        tau_gc: gravity compensation P h (Eqs. 2-3).
        tau_attractors: each attractor's weighted torque ``w_k tau_k``, by attractor name;
            disabled attractors appear with zeros so plots keep their channels.
        tau_total: ``tau_gc + sum_k w_k tau_k`` (Eq. 1), before actuator limits.
        tau_cmd: tau_total clipped to the actuator limits: what the motors get.
        saturated: which joints hit their limit this tick.
    """

    tau_gc: np.ndarray
    tau_attractors: dict[str, np.ndarray]
    tau_total: np.ndarray
    tau_cmd: np.ndarray
    saturated: np.ndarray

    @property
    def n_saturated(self) -> int:
        return int(np.count_nonzero(self.saturated))

    def override(self, tau_total: np.ndarray, limit: np.ndarray) -> None:
        """Replace the total torque (e.g. by a joint hold) and re-apply the actuator limits."""
        self.tau_total = tau_total
        self.tau_cmd, self.saturated = apply_limits(tau_total, limit)


def apply_limits(tau: np.ndarray, limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Torques clipped to +-limit [N m], and which joints were clipped."""
    return np.clip(tau, -limit, limit), np.abs(tau) > limit


def compute_torques(
    state: RobotState, attractors: Iterable[Attractor], active: bool = True
) -> ControlOutput:
    """Eq. 1: ``tau = tau_GC + sum_k w_k tau_k``, clipped to the actuator limits (reported).

    With ``active=False`` (WBMC not started yet) every attractor reports zeros: gravity
    compensation alone, with the same channels.
    """
    tau_total = state.tau_gc.copy()
    per: dict[str, np.ndarray] = {}
    for attractor in attractors:
        if active and attractor.enabled and attractor.weight != 0.0:
            tau_k = attractor.weight * attractor.torque(state)
            tau_total += tau_k
        else:
            tau_k = np.zeros(state.n)
        per[attractor.name] = tau_k
    tau_cmd, saturated = apply_limits(tau_total, state.coman.tau_limit)
    return ControlOutput(
        tau_gc=state.tau_gc,
        tau_attractors=per,
        tau_total=tau_total,
        tau_cmd=tau_cmd,
        saturated=saturated,
    )
