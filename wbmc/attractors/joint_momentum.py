"""MomJ: attraction to zero momentum at the joint level (Eqs. 7-8)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from wbmc.attractors.base import Attractor
from wbmc.state import RobotState


@dataclass
class JointMomentum(Attractor):
    """``f = -k_MJ M(q) v`` (Eq. 8); ``tau = P f``.

    Its power ``v^T f = -k v^T M v <= 0``: it dissipates on every velocity, a damper whose
    gains come from the inertia each joint moves (Sec. II.B.2).

    Attributes:
        gain: k_MJ [1/s].
    """

    kind: ClassVar[str] = "mom_j"
    weight: float = 1.0
    gain: float = 10.0  # [1/s]

    def generalized_force(self, state: RobotState) -> np.ndarray:
        return -self.gain * (state.mass_matrix @ state.v)
