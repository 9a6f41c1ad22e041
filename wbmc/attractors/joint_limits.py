"""JLim: repulsion from the joint limits (Eqs. 13-15)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from wbmc.attractors.base import Attractor, param, runtime
from wbmc.robot_size import COMAN, JOINT_ZONE
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.model import Robot
    from wbmc.robot_size import RobotSize


def joint_limit_torque(
    q: np.ndarray,
    qd: np.ndarray,
    q_lower: np.ndarray,
    q_upper: np.ndarray,
    margin: np.ndarray | float,
    k_spring: float,
    k_damper: float,
) -> np.ndarray:
    """Eqs. 13-15, per joint.

    Thresholds ``theta+- = q+- -+ Delta (q+ - q-)``. Below ``theta-``:
    ``tau = k_s ((q - theta-)/(q- - theta-))^2 - k_d qd``, clamped >= 0 (Eq. 13); between the
    thresholds ``tau = 0`` (Eq. 14); above ``theta+``:
    ``tau = -k_s ((q - theta+)/(q+ - theta+))^2 - k_d qd``, clamped <= 0 (Eq. 15). The clamps
    keep the damper from ever pulling toward the limit (no "sticky" limits).
    """
    span = q_upper - q_lower
    band = (
        np.asarray(margin, dtype=float) * span
    )  # threshold-to-limit distance; zero margin: no repulsion zone
    safe_band = np.where(band > 0, band, 1.0)
    theta_lo = q_lower + band
    theta_hi = q_upper - band
    r_lo = (theta_lo - q) / safe_band  # = (q - theta-)/(q- - theta-)
    r_hi = (q - theta_hi) / safe_band  # = (q - theta+)/(q+ - theta+)
    tau_lo = np.maximum(k_spring * r_lo * r_lo - k_damper * qd, 0.0)
    tau_hi = np.minimum(-k_spring * r_hi * r_hi - k_damper * qd, 0.0)
    active = band > 0
    return np.where(active & (q < theta_lo), tau_lo, np.where(active & (q > theta_hi), tau_hi, 0.0))


@dataclass
class JointLimits(Attractor):
    """JLim, a joint-space repulsor: its torque acts at each joint directly (not projected).

    It is a local safety reflex: projecting it through P would let the contact redistribute
    it and could flip its sign at the joint, breaking the guarantee that it never pulls
    toward a limit. Its generalized force is ``S^T tau``. MinEff's push fades before its
    thresholds (:meth:`zone_bounds`; the quiet rest, wbmc/attractors/min_effort.py), so at
    rest JLim is zero and acts only against an overshoot: the paper's "small peak".

    Attributes:
        margin: Delta of Eqs. 13-15, 0 <= Delta <= 0.5, one for all joints.
        margins: per-joint overrides of Delta, by joint name.
        k_spring: k_JL,S [N m].
        k_damper: k_JL,D [N m s/rad].
    """

    kind: ClassVar[str] = "jlim"
    label: ClassVar[str] = "JLim: joint-limit repulsion (Eqs. 13-15)"
    short: ClassVar[str] = "JLim"
    equation: ClassVar[str] = (
        "tau_i = k_s (Delta - d_i) - k_d qd_i  within Delta of a limit  (Eqs. 13-15)"
    )
    summary: ClassVar[str] = (
        "Pushes a joint back, like a spring with a damper, once it comes within Delta of its limit."
    )
    color: ClassVar[str] = "#00bfff"
    order: ClassVar[float] = 5.0
    in_init_scene: ClassVar[bool] = True
    init_comment: ClassVar[str] = "JLim, Eqs. 13-15"
    init_notes: ClassVar[dict[str, str]] = {"margin": "of each joint's range"}
    margin: float = param(0.174, lo=0.0, hi=0.5, label="margin Delta", step=0.005)
    margins: dict[str, float] = param(default_factory=dict, lo=0.0, hi=0.5, gui=False)
    k_spring: float = param(
        3000.0, lo=0.0, unit="N m", label="k_JL,S", slider=(0.0, 6000.0), step=50.0
    )
    k_damper: float = param(
        2.0, lo=0.0, unit="N m s/rad", label="k_JL,D", slider=(0.0, 20.0), step=0.5
    )
    # (joint names, margin, margins) -> Delta per joint: rebuilt only when they change
    margin_cache: dict = runtime(dict, cache=True)

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """``margin`` Delta: :data:`~wbmc.robot_size.JOINT_ZONE` of every joint's range
        (COMAN's 0.174 puts a straight knee, G1's, H1's, in the zone: it bends it and the
        robot falls). ``k_spring`` [N m] as the leg torque, ``k_C / tau_leg,C x tau_leg`` (60
        tau_leg); ``k_damper`` [N m s/rad] as ``k_C / tau_leg,C x tau_leg omega_C / omega``."""
        leg = robot.leg_torque_nm / COMAN.leg_torque_nm
        return {
            "margin": JOINT_ZONE,
            "k_spring": cls.default_value("k_spring") * leg,
            "k_damper": cls.default_value("k_damper") * leg / (robot.omega / COMAN.omega),
        }

    def margin_vector(self, joint_names: tuple[str, ...]) -> np.ndarray:
        key = (joint_names, float(self.margin), tuple(sorted(self.margins.items())))
        cached = self.margin_cache.get(key)
        if cached is not None:
            return cached
        delta = np.full(len(joint_names), float(self.margin))
        for name, value in self.margins.items():
            delta[joint_names.index(name)] = value
        self.margin_cache.clear()
        self.margin_cache[key] = delta
        return delta

    def thresholds(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """(theta-, theta+) per joint [rad]."""
        c = state.robot
        delta = self.margin_vector(c.joint_names)
        span = c.q_upper - c.q_lower
        return c.q_lower + delta * span, c.q_upper - delta * span

    def joint_thresholds(self, state: RobotState) -> tuple[np.ndarray, np.ndarray]:
        """The thresholds it keeps the joints within (:meth:`thresholds`)."""
        return self.thresholds(state)

    def zone_bounds(self, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
        """(theta-, theta+) [rad] of the joints JLim guards, -inf / +inf where it guards
        nothing (Delta = 0, or a joint without limits): the zone MinEff's push respects
        (:func:`wbmc.attractors.min_effort.fade_toward_limits`)."""
        delta = self.margin_vector(robot.joint_names)
        band = delta * (robot.q_upper - robot.q_lower)
        guarded = band > 0
        return (
            np.where(guarded, robot.q_lower + band, -np.inf),
            np.where(guarded, robot.q_upper - band, np.inf),
        )

    def torque(self, state: RobotState) -> np.ndarray:
        c = state.robot
        return joint_limit_torque(
            state.q_joints,
            state.v_joints,
            c.q_lower,
            c.q_upper,
            self.margin_vector(c.joint_names),
            self.k_spring,
            self.k_damper,
        )

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/joint_limits.hpp: [k_spring, k_damper, q- (n), q+ (n), Delta (n)]."""
        c = robot.robot
        delta = self.margin_vector(c.joint_names)
        return np.concatenate([[self.k_spring, self.k_damper], c.q_lower, c.q_upper, delta])

    def generalized_force(self, state: RobotState) -> np.ndarray:
        return np.concatenate([np.zeros(6), self.torque(state)])
