"""MomJ: attraction to zero momentum at the joint level (Eqs. 7-8)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from wbmc.attractors.base import Attractor, param
from wbmc.robot_size import COMAN
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.robot_size import RobotSize


@dataclass
class JointMomentum(Attractor):
    """``f = -k_MJ M(q) v`` (Eq. 8); ``tau = P f``.

    Its power ``v^T f = -k v^T M v <= 0``: it dissipates on every velocity, a damper whose
    gains come from the inertia each joint moves (Sec. II.B.2).

    Attributes:
        gain: k_MJ [1/s].
    """

    kind: ClassVar[str] = "mom_j"
    label: ClassVar[str] = "MomJ: joint momentum (Eq. 8)"
    short: ClassVar[str] = "MomJ"
    equation: ClassVar[str] = "f = -k M(q) v  (Eq. 8);  tau = P f"
    summary: ClassVar[str] = (
        "Brakes every joint in proportion to the inertia it moves: a damper that makes motions "
        "settle."
    )
    color: ClassVar[str] = "#2ca02c"
    order: ClassVar[float] = 2.0
    in_init_scene: ClassVar[bool] = True
    init_tuned: ClassVar[bool] = True
    init_comment: ClassVar[str] = "MomJ, Eqs. 7-8"
    gain: float = param(10.0, lo=0.0, unit="1/s", label="gain k_MJ", slider=(0.0, 50.0), step=0.5)

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """``gain`` [1/s] as the pendulum's rate: ``k_C omega / omega_C``."""
        return {"gain": cls.default_value("gain") * (robot.omega / COMAN.omega)}

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/joint_momentum.hpp: [gain]."""
        return np.array([self.gain])

    def generalized_force(self, state: RobotState) -> np.ndarray:
        return -self.gain * (state.mass_matrix @ state.v)
