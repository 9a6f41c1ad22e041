"""MinEff: attraction to the minimum-effort configuration (Eqs. 4-6).

The effort gradient (nv, :func:`wbmc.effort.effort_gradient`) is taken over every tangent
direction, base included, and projected: ``tau = P f``. P keeps only its part along motions
that keep the contacts, so the descent is contact-consistent. (The base part matters most: it
is what straightens the legs. Dropping it, E rises.)

Eq. 6 as printed, ``-k sign(grad E) (tau_GC tau_GC^T)``, multiplies a vector by an n x n matrix;
in the 1-link case of Fig. 4 it is ``-k sign(dE/dq) tau_GC^2``. Three n-dof readings:

- ``"gradient"`` (default): ``f = -k grad E``, Fig. 4's blue line.
- ``"effort_direction"``: ``f = -k E grad E / |grad E|``: direction from the gradient,
  magnitude growing with the effort, Fig. 4's red line; smooth except at grad E = 0.
- ``"sign_effort"``: ``f = -k sign(grad E) E`` per component: the literal reading; every
  component whose gradient is rounding noise (``|dE/dq_k| <= 1e-9 max_j |dE/dq_j|``, e.g. the
  stance ankle's, exactly zero in theory) gets sign 0, so the result does not depend on the
  order of floating-point operations;
  coordinate gets +-kE, it chatters and is offered for comparison only.

``tau_max`` bounds the attractor's torque (the largest joint torque is scaled down to it,
direction kept): the effort gradient is largest far from the optimum (at the paper's bent
start a gain fast enough for "under 1 s" otherwise puts a ~40 N m step on knees and ankles
and rolls the feet onto an edge).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Literal, get_args

import numpy as np

from wbmc.attractors.base import Attractor, param
from wbmc.effort import effort, effort_gradient
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot

MinEffReading = Literal["gradient", "effort_direction", "sign_effort"]
MIN_EFF_READINGS: tuple[str, ...] = get_args(MinEffReading)
SIGN_DEAD_ZONE = 1e-9  # relative: a gradient component below this times the largest has sign 0


@dataclass
class MinEffort(Attractor):
    """MinEff (Eqs. 4-6).

    Attributes:
        gain: k_ME; units make ``f`` a generalized force: [1/(N m)] for "gradient",
            [1/(N m)] for the others too (E is in [N^2 m^2]).
        reading: which reading of Eq. 6 (module docstring).
        joint_weights: W's diagonal by joint name (default 1 for every joint).
        tau_max: bound on the largest joint torque of this attractor [N m]; 0 = unbounded.
    """

    kind: ClassVar[str] = "min_eff"
    label: ClassVar[str] = "MinEff: minimum effort (Eqs. 4-6)"
    short: ClassVar[str] = "MinEff"
    equation: ClassVar[str] = "f = -k grad E,  E = tau_GC^T tau_GC  (Eqs. 4-6);  tau = P f"
    summary: ClassVar[str] = (
        "Pulls the posture toward the one where gravity costs the motors least: it straightens "
        "the legs and the trunk."
    )
    color: ClassVar[str] = "#1f77b4"
    order: ClassVar[float] = 1.0
    reading: MinEffReading = param("gradient", choices=MIN_EFF_READINGS, label="Eq. 6 reading")
    gain: float = param(0.1, lo=0.0, label="gain k_ME", slider=(0.0, 1.0), step=0.005)
    joint_weights: dict[str, float] = param(default_factory=dict, lo=0.0, gui=False)
    tau_max: float = param(
        10.0, lo=0.0, unit="N m", label="torque bound", slider=(0.0, 30.0), step=0.5
    )

    def w_diag(self, joint_names: tuple[str, ...]) -> np.ndarray | None:
        """W's diagonal (n) in ``joint_names`` order, or None for the identity."""
        if not self.joint_weights:
            return None
        w = np.ones(len(joint_names))
        for name, value in self.joint_weights.items():
            w[joint_names.index(name)] = value
        return w

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/min_effort.hpp: [gain, reading, tau_max, has_w, w (n)]."""
        w = self.w_diag(robot.coman.joint_names)
        w = np.zeros(0) if w is None else w
        head = [self.gain, MIN_EFF_READINGS.index(self.reading), self.tau_max, float(w.size > 0)]
        return np.concatenate([head, w])

    def generalized_force(self, state: RobotState) -> np.ndarray:
        w = self.w_diag(state.coman.joint_names)
        grad = effort_gradient(state, w)
        if self.reading == "gradient":
            return -self.gain * grad
        e = effort(state, w)
        if self.reading == "effort_direction":
            norm = float(np.linalg.norm(grad))
            return np.zeros_like(grad) if norm == 0.0 else -self.gain * e * grad / norm
        if self.reading == "sign_effort":
            dead = SIGN_DEAD_ZONE * float(np.max(np.abs(grad))) if grad.size else 0.0
            return -self.gain * np.where(np.abs(grad) > dead, np.sign(grad), 0.0) * e
        raise ValueError(f"reading must be one of {MIN_EFF_READINGS}, got {self.reading!r}")

    def torque(self, state: RobotState) -> np.ndarray:
        tau = state.project(self.generalized_force(state))
        peak = float(np.max(np.abs(tau))) if tau.size else 0.0
        if self.tau_max > 0 and peak > self.tau_max:
            tau *= self.tau_max / peak
        return tau
