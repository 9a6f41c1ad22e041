"""The attractor interface: a weighted module that maps the tick's state to joint torques."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from wbmc.state import RobotState


@dataclass
class Attractor(ABC):
    """An attractor (paper Sec. II): ``tau_k = P f_k(q, v)``, weighted by ``weight`` in Eq. 1.

    Subclasses implement :meth:`generalized_force` (nv, pinocchio coordinates); the default
    :meth:`torque` projects it through the contact-consistent P of the tick. Joint-space
    attractors (JLim) override :meth:`torque` instead.

    Attributes:
        weight: the attractor's weight in the sum of Eq. 1 (dimensionless, >= 0).
        enabled: an off attractor contributes zero torque and costs nothing.
    """

    kind: ClassVar[str] = "attractor"
    weight: float = 1.0
    enabled: bool = True

    @property
    def name(self) -> str:
        """Stable identifier, used in plots and Rerun paths (``/tau/<name>/<joint>``)."""
        return self.kind

    @abstractmethod
    def generalized_force(self, state: RobotState) -> np.ndarray:
        """The attractor's generalized force f (nv), before weighting."""

    def torque(self, state: RobotState) -> np.ndarray:
        """Joint torques (n) [N m] before weighting: ``P f`` (Eq. 16's form for every attractor)."""
        return state.project(self.generalized_force(state))
