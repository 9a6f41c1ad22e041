"""LMomCOM and AMomCOM: linear and angular centroidal momentum attractors (Eqs. 9-12).

``h_g = A_g(q) v`` (pinocchio's centroidal map: linear rows 0-2, angular rows 3-5, about the
CoM in world axes). The paper's ``-k d|h - h_ref| / dv = -k A^T (h - h_ref) / |h - h_ref|`` is
a unit vector with a constant magnitude that chatters at zero, so two readings are offered:

- ``"smooth_norm"`` (default): the paper's form with ``|x|`` smoothed to ``sqrt(|x|^2 + eps^2)``,
  ``f = -k A^T (h - h_ref) / sqrt(|h - h_ref|^2 + eps^2)``: the paper's bounded push far
  from the reference, a linear damper within eps of it.
- ``"squared"``: gradient of ``|h - h_ref|^2 / 2``, ``f = -k A^T (h - h_ref)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal, get_args

import numpy as np

from wbmc.attractors.base import Attractor, param
from wbmc.robot_size import COMAN
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.robot_size import RobotSize

COM_GAIN = 0.5  # LMomCOM's com_gain in a scene wbmc init writes, x omega [1/s]

MomentumForm = Literal["smooth_norm", "squared"]
MOMENTUM_FORMS: tuple[str, ...] = get_args(MomentumForm)


def momentum_attractor_force(
    rows: np.ndarray, error: np.ndarray, gain: float, form: str, eps: float
) -> np.ndarray:
    """``-k d phi(|error|) / dv`` for the momentum ``rows @ v`` (3 x nv) off its reference."""
    if form == "squared":
        return -gain * (rows.T @ error)
    if form == "smooth_norm":
        return -gain * (rows.T @ error) / np.sqrt(error @ error + eps * eps)
    raise ValueError(f"form must be one of {MOMENTUM_FORMS}, got {form!r}")


@dataclass
class LinearMomentum(Attractor):
    """LMomCOM (Eq. 11): attracts ``h_lin = m v_com`` to ``m v_ref`` (the gait velocity).

    With ``com_gain`` k_c > 0 the reference velocity also brings the CoM back over ``com_ref``
    on the floor: ``h_ref = m (v_ref - k_c S (c - c_ref))``, S the horizontal part (x, y): the
    same attractor, its reference a CoM position servo's velocity (a robot pushed sideways no
    longer stays where the push left it). 0, the paper's: no position term.

    Attributes:
        gain: k_LMC.
        v_ref: reference CoM velocity, world frame [m/s] (``h_ref = m v_ref``).
        com_gain: k_c [1/s]; com_ref: c_ref, world frame [m] (its z unused).
        form: ``"smooth_norm"`` or ``"squared"`` (module docstring).
        eps: smoothing of the norm [kg m/s].
    """

    kind: ClassVar[str] = "lin_mom_com"
    label: ClassVar[str] = "LMomCOM: linear CoM momentum (Eq. 11)"
    short: ClassVar[str] = "LMomCOM"
    equation: ClassVar[str] = (
        "f = -k A_lin^T (h_lin - h_ref) / |h_lin - h_ref|  (Eq. 11);  tau = P f"
    )
    summary: ClassVar[str] = (
        "Opposes the centre of mass's velocity: the whole body resists being carried away."
    )
    color: ClassVar[str] = "#ffd700"
    order: ClassVar[float] = 3.0
    in_init_scene: ClassVar[bool] = True
    init_tuned: ClassVar[bool] = True
    init_comment: ClassVar[str] = "LMomCOM, Eq. 11"
    gain: float = param(1.0, lo=0.0, label="gain k_LMC", slider=(0.0, 10.0), step=0.1)
    v_ref: np.ndarray = param(
        default_factory=lambda: np.zeros(3), lo=None, unit="m/s", slider=(-1.0, 1.0)
    )
    form: MomentumForm = param("smooth_norm", choices=MOMENTUM_FORMS)
    eps: float = param(0.05, lo=0.0, lo_open=True, unit="kg m/s", gui=False)
    com_gain: float = param(0.0, lo=0.0, unit="1/s", label="CoM gain k_c", slider=(0.0, 10.0))
    com_ref: np.ndarray = param(default_factory=lambda: np.zeros(3), lo=None, unit="m", gui=False)

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """``gain`` stays COMAN's (its push ``k A^T u`` already scales with m and the robot's
        size); ``eps`` [kg m/s] as ``m sqrt(g h)``; ``com_gain`` [1/s] :data:`COM_GAIN`
        ``omega`` (COMAN's 0: off), ``com_ref`` the start posture's CoM (over the support
        polygon's centre). The ``form`` stays COMAN's."""
        x, y = robot.com_xy_m
        return {
            "gain": cls.default_value("gain"),
            "eps": cls.default_value("eps") * robot.momentum / COMAN.momentum,
            "com_gain": COM_GAIN * robot.omega,
            "com_ref": [x, y, 0.0],
        }

    def reference(self, state: RobotState) -> np.ndarray:
        mass = state.robot.total_mass
        ref = mass * np.asarray(self.v_ref, dtype=float)
        if self.com_gain > 0:
            error = np.asarray(state.com_world, dtype=float) - np.asarray(self.com_ref, float)
            error[2] = 0.0
            ref = ref - (mass * self.com_gain) * error
        return ref

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/centroidal_momentum.hpp: [gain, form, eps, m v_ref (3), m k_c,
        c_ref (3)]."""
        ref = robot.total_mass * np.asarray(self.v_ref, dtype=float)
        com = [robot.total_mass * self.com_gain, *np.asarray(self.com_ref, dtype=float)]
        head = [self.gain, MOMENTUM_FORMS.index(self.form), self.eps]
        return np.concatenate([head, ref, com])

    def generalized_force(self, state: RobotState) -> np.ndarray:
        error = state.hg[:3] - self.reference(state)
        return momentum_attractor_force(state.ag[:3], error, self.gain, self.form, self.eps)


@dataclass
class AngularMomentum(Attractor):
    """AMomCOM (Eq. 12): attracts the angular momentum about the CoM to ``l_ref`` (zero).

    Attributes:
        gain: k_AMC.
        l_ref: reference angular momentum about the CoM, world axes [kg m^2/s].
        form, eps: as for :class:`LinearMomentum` (eps in [kg m^2/s]).
    """

    kind: ClassVar[str] = "ang_mom_com"
    label: ClassVar[str] = "AMomCOM: angular CoM momentum (Eq. 12)"
    short: ClassVar[str] = "AMomCOM"
    equation: ClassVar[str] = (
        "f = -k A_ang^T (h_ang - l_ref) / |h_ang - l_ref|  (Eq. 12);  tau = P f"
    )
    summary: ClassVar[str] = (
        "Opposes the body's spin about its centre of mass: it keeps the robot from twisting or "
        "tipping."
    )
    color: ClassVar[str] = "#ffa500"
    order: ClassVar[float] = 4.0
    in_init_scene: ClassVar[bool] = True
    init_tuned: ClassVar[bool] = True
    init_comment: ClassVar[str] = "AMomCOM, Eq. 12"
    gain: float = param(0.5, lo=0.0, label="gain k_AMC", slider=(0.0, 10.0), step=0.1)
    l_ref: np.ndarray = param(
        default_factory=lambda: np.zeros(3), lo=None, unit="kg m^2/s", slider=(-5.0, 5.0)
    )
    form: MomentumForm = param("smooth_norm", choices=MOMENTUM_FORMS)
    eps: float = param(0.05, lo=0.0, lo_open=True, unit="kg m^2/s", gui=False)

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """``gain`` stays COMAN's; ``eps`` [kg m^2/s] as ``m h sqrt(g h)``. The ``form`` stays
        COMAN's."""
        momentum = robot.momentum * robot.com_height_m
        return {
            "gain": cls.default_value("gain"),
            "eps": cls.default_value("eps") * momentum / (COMAN.momentum * COMAN.com_height_m),
        }

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/centroidal_momentum.hpp: [gain, form, eps, l_ref (3)]."""
        ref = np.asarray(self.l_ref, dtype=float)
        return np.concatenate([[self.gain, MOMENTUM_FORMS.index(self.form), self.eps], ref])

    def generalized_force(self, state: RobotState) -> np.ndarray:
        error = state.hg[3:] - np.asarray(self.l_ref, dtype=float)
        return momentum_attractor_force(state.ag[3:], error, self.gain, self.form, self.eps)
