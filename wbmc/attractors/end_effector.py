"""EEff: position/force end-effector attractors (Sec. II.D, Eq. 16)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np

from wbmc.attractors.base import Attractor
from wbmc.state import RobotState

EeMode = Literal["position", "force"]
EE_MODES = ("position", "force")


@dataclass
class EndEffector(Attractor):
    """``F = k_s (x_ref - x) + k_d (xd_ref - xd)`` (position) or ``F = F_ref`` (force);
    ``tau = P J^T F`` (Eq. 16), J the site's linear Jacobian in world axes.

    Attributes:
        site: the end effector's site (``l_wrist``, ``r_wrist``, or any model site).
        mode: ``"position"`` or ``"force"``.
        target: x_ref, world frame [m].
        target_velocity: xd_ref, world frame [m/s].
        k_spring: k_EE,S [N/m]; k_damper: k_EE,D [N s/m].
        force: F_ref for the force mode, world frame [N].
        max_force: bound on |F| [N] so a far target pulls, not yanks; 0 = unbounded.
    """

    kind: ClassVar[str] = "ee"
    weight: float = 1.0
    enabled: bool = False
    site: str = "r_wrist"
    mode: EeMode = "position"
    target: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m]
    target_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m/s]
    k_spring: float = 200.0  # [N/m]
    k_damper: float = 20.0  # [N s/m]
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [N]
    max_force: float = 40.0  # [N]

    @property
    def name(self) -> str:
        return f"ee_{self.site}"

    def task_force(self, state: RobotState) -> np.ndarray:
        """The end-effector force F [N], world frame."""
        if self.mode == "force":
            f = np.asarray(self.force, dtype=float)
        elif self.mode == "position":
            x = state.frame_position(self.site)
            xd = state.frame_velocity(self.site)[:3]
            f = self.k_spring * (np.asarray(self.target, dtype=float) - x) + self.k_damper * (
                np.asarray(self.target_velocity, dtype=float) - xd
            )
        else:
            raise ValueError(f"mode must be one of {EE_MODES}, got {self.mode!r}")
        norm = float(np.linalg.norm(f))
        if self.max_force > 0 and norm > self.max_force:
            f = f * (self.max_force / norm)
        return f

    def generalized_force(self, state: RobotState) -> np.ndarray:
        return state.frame_jacobian(self.site)[:3].T @ self.task_force(state)
