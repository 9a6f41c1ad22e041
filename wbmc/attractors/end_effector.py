"""EEff: position/force end-effector attractors (Sec. II.D, Eq. 16)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal, get_args

import numpy as np

from wbmc.attractors.base import Attractor, param
from wbmc.robot_size import spring_scale
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.robot_size import RobotSize

EeMode = Literal["position", "force"]
EE_MODES: tuple[str, ...] = get_args(EeMode)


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
    label: ClassVar[str] = "EEff: end effector (Eq. 16)"
    short: ClassVar[str] = "EEff"
    equation: ClassVar[str] = (
        "F = k_s (x_ref - x) - k_d xd  (or F = F_ref);  tau = P J^T F  (Eq. 16)"
    )
    summary: ClassVar[str] = (
        "Pulls a hand toward its target (the red ball) with a spring and a damper, or presses "
        "with a set force."
    )
    color: ClassVar[str] = "#9467bd"
    order: ClassVar[float] = 10.0
    per_site: ClassVar[bool] = True
    in_init_scene: ClassVar[bool] = True  # on each hand, off
    init_comment: ClassVar[str] = "EEff, Eq. 16"
    enabled: bool = param(False, label="enabled")
    site: str = ""  # the site it acts on (required: the scene or the caller names it)
    mode: EeMode = param("position", choices=EE_MODES, gui=False)
    target: np.ndarray = param(default_factory=lambda: np.zeros(3), lo=None, unit="m", gui=False)
    target_velocity: np.ndarray = param(
        default_factory=lambda: np.zeros(3), lo=None, unit="m/s", gui=False
    )
    k_spring: float = param(
        200.0, lo=0.0, unit="N/m", label="k_EE,S", slider=(0.0, 1000.0), step=10.0
    )
    k_damper: float = param(
        20.0, lo=0.0, unit="N s/m", label="k_EE,D", slider=(0.0, 100.0), step=1.0
    )
    force: np.ndarray = param(default_factory=lambda: np.zeros(3), lo=None, unit="N", gui=False)
    max_force: float = param(
        40.0, lo=0.0, unit="N", label="force bound", slider=(0.0, 100.0), step=1.0
    )

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """A Cartesian spring-damper scaled by the robot's weight and rate
        (:func:`~wbmc.robot_size.spring_scale`): ``k_spring`` [N/m] as ``m g / L``,
        ``k_damper`` [N s/m] as ``m omega``, ``max_force`` [N] as ``m g``. Off, in position mode."""
        scale = spring_scale(robot)
        gains = {k: cls.default_value(k) * scale[k] for k in ("k_spring", "k_damper", "max_force")}
        return {"enabled": False, "mode": "position", **gains}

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

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/end_effector.hpp: [site, mode, k_s, k_d, max_force, x_ref, xd_ref,
        F_ref]."""
        head = [robot.site_index(self.site), EE_MODES.index(self.mode)]
        head += [self.k_spring, self.k_damper, self.max_force]
        vectors = [
            np.asarray(v, dtype=float).reshape(3)
            for v in (self.target, self.target_velocity, self.force)
        ]
        return np.concatenate([head, *vectors])

    def generalized_force(self, state: RobotState) -> np.ndarray:
        return state.frame_jacobian(self.site)[:3].T @ self.task_force(state)
