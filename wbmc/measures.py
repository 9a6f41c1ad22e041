"""The measures the paper plots (Figs. 5, 6, 8), from one tick's state."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wbmc.effort import effort
from wbmc.state import RobotState


@dataclass(frozen=True)
class Measures:
    """Effort E [N^2 m^2] (Eq. 4), |M v| (Eq. 7), |h_lin| [kg m/s], |h_ang| [kg m^2/s], CoM [m]."""

    effort: float
    momentum_joint: float
    momentum_linear: float
    momentum_angular: float
    com_world: np.ndarray


def measures(state: RobotState, w_diag: np.ndarray | None = None) -> Measures:
    mv = state.mass_matrix @ state.v
    hg = state.hg
    return Measures(
        effort=effort(state, w_diag),
        momentum_joint=math.sqrt(float(mv @ mv)),
        momentum_linear=math.sqrt(float(hg[:3] @ hg[:3])),
        momentum_angular=math.sqrt(float(hg[3:] @ hg[3:])),
        com_world=state.com_world.copy(),
    )
