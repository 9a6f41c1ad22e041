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

**The quiet rest** (not in the paper): COMAN's effort minimum lies beyond JLim's threshold
(straight knees), so as printed MinEff (-3.2 N m) and JLim (+3.2 N m) hold each other off at
both knees for good. With a JLim in the attractor set (enabled, weight > 0), MinEff leaves
JLim's zone to JLim: each joint torque of ``P f`` that points toward the nearer limit is
scaled by ``s = clip(d / limit_fade, 0, 1)``, ``d`` the distance to JLim's threshold on that
side (:func:`fade_toward_limits`): full torque until ``limit_fade`` before the threshold,
none at and inside it. Momentum still carries the knee into the zone (JLim's small peak, as
the paper describes), then JLim eases it back to the threshold, where both are zero.

The fade acts on the joint torque, after the projection, like JLim's own guarantee: fading
the force's joint component before the projection (tried) leaves the projection of the other
components (+6 N m at the knee while the legs brake) without the knee's push, and the knee
bounces off the fade (two reversals, 0.3 rad/s back up); inside JLim's zone, a fade that
ends at < 0.5 N m must be ~5 mm wide and rings at ~20 Hz. Without JLim (or with
``limit_fade = 0``) MinEff is the paper's. Each MinEff binds to its set's first JLim
(:meth:`MinEffort.bind`, whenever a set is made of them:
:class:`~wbmc.attractors.attractor_set.AttractorSet`); :attr:`MinEffort.version` follows the
linked JLim's, so a change of JLim repacks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Literal, get_args

import numpy as np

from wbmc.attractors.base import Attractor, param
from wbmc.attractors.joint_limits import JointLimits
from wbmc.effort import effort, effort_gradient
from wbmc.robot_size import COMAN, weight_torque_ratio
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.model import Robot
    from wbmc.robot_size import RobotSize

MinEffReading = Literal["gradient", "effort_direction", "sign_effort"]
MIN_EFF_READINGS: tuple[str, ...] = get_args(MinEffReading)
SIGN_DEAD_ZONE = 1e-9  # relative: a gradient component below this times the largest has sign 0


def fade_toward_limits(
    tau: np.ndarray,
    q_joints: np.ndarray,
    theta_lo: np.ndarray,
    theta_hi: np.ndarray,
    fade: float,
) -> np.ndarray:
    """Joint torques ``tau`` (n) [N m] with each one that points toward a limit scaled by
    ``s`` (the quiet rest, module docstring): ``tau_i < 0``: ``s = clip((q_i - theta-_i) /
    fade, 0, 1)``; ``tau_i > 0``: ``s = clip((theta+_i - q_i) / fade, 0, 1)``. ``theta``
    [rad] are JLim's thresholds, -inf / +inf for a joint JLim does not guard; ``fade`` > 0
    [rad]."""
    s_lo = np.clip((q_joints - theta_lo) / fade, 0.0, 1.0)
    s_hi = np.clip((theta_hi - q_joints) / fade, 0.0, 1.0)
    return tau * np.where(tau < 0.0, s_lo, np.where(tau > 0.0, s_hi, 1.0))


@dataclass
class MinEffort(Attractor):
    """MinEff (Eqs. 4-6).

    Attributes:
        gain: k_ME; units make ``f`` a generalized force: [1/(N m)] for "gradient",
            [1/(N m)] for the others too (E is in [N^2 m^2]).
        reading: which reading of Eq. 6 (module docstring).
        joint_weights: W's diagonal by joint name (default 1 for every joint).
        tau_max: bound on the largest joint torque of this attractor [N m]; 0 = unbounded.
        limit_fade: with a JLim in the set, a joint's torque toward a limit fades to 0 over
            this distance before JLim's threshold [rad] (the quiet rest); 0 = never (the
            paper's).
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
    in_init_scene: ClassVar[bool] = True
    init_tuned: ClassVar[bool] = True
    init_comment: ClassVar[str] = "MinEff, Eqs. 4-6"
    init_notes: ClassVar[dict[str, str]] = {"gain": "[1/(N m)]"}
    reading: MinEffReading = param("gradient", choices=MIN_EFF_READINGS, label="Eq. 6 reading")
    gain: float = param(0.1, lo=0.0, label="gain k_ME", slider=(0.0, 1.0), step=0.005)
    joint_weights: dict[str, float] = param(default_factory=dict, lo=0.0, gui=False)
    tau_max: float = param(
        10.0, lo=0.0, unit="N m", label="torque bound", slider=(0.0, 30.0), step=0.5
    )
    limit_fade: float = param(
        0.02, lo=0.0, unit="rad", label="fade before JLim's zone", slider=(0.0, 0.2), step=0.005
    )

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """``gain`` [1/(N m)] (``f = -k grad E``, grad E ~ torque^2) as ``k_C ((m g L) /
        (m g L)_C)^2``: measured, not derived (the dimensional ``1 / (m g L)`` gives Go2 0.34
        and its point feet slide 8 cm in 10 s; with ``m g L`` they slide 1.04 cm, with its
        square 1.1 mm; G1 and COMAN stand with either). ``tau_max`` [N m] as the leg torque,
        ``tau_max,C / tau_leg,C x tau_leg`` (0.2 tau_leg). The ``reading`` (the gradient) and
        ``limit_fade`` [rad] stay COMAN's."""
        return {
            "gain": cls.default_value("gain") * weight_torque_ratio(robot) ** 2,
            "tau_max": cls.default_value("tau_max") * (robot.leg_torque_nm / COMAN.leg_torque_nm),
            "reading": "gradient",
        }

    # --- the JLim whose zone the push respects (not a parameter: bind() links it)
    def bind(self, members: tuple[Attractor, ...]) -> None:
        """Link the set's first JLim (None without one): the zone this MinEff's push respects
        while that JLim is enabled with a weight > 0 (the quiet rest)."""
        self.link_limits(next((a for a in members if isinstance(a, JointLimits)), None))

    @property
    def limits(self) -> JointLimits | None:
        """The linked JLim (:meth:`bind`), on or off; None: not linked."""
        return self.__dict__.get("_limits")

    def link_limits(self, jlim: JointLimits | None) -> None:
        """Respect ``jlim``'s zone from now on (None: no JLim). A change moves :attr:`version`
        (and the compiled tick repacks); the same JLim again changes nothing."""
        old = self.limits
        if old is jlim:
            return
        own = self.__dict__.get("_version", 0) + (0 if old is None else old.version)
        object.__setattr__(self, "_version", own)  # version stays increasing across the change
        object.__setattr__(self, "_limits", jlim)
        self._bump()

    @property
    def version(self) -> int:
        """Changes to this MinEff's fields plus to its linked JLim's (it packs JLim's zone)."""
        own = self.__dict__.get("_version", 0)
        jlim = self.limits
        return own if jlim is None else own + jlim.version

    def respected_zone(self, robot: Robot) -> tuple[np.ndarray, np.ndarray] | None:
        """JLim's (theta-, theta+) [rad] (-inf / +inf where it guards nothing) when the torque
        fades before them: a linked JLim enabled with weight > 0 and ``limit_fade > 0``."""
        jlim = self.limits
        if jlim is None or not jlim.enabled or jlim.weight == 0.0 or not self.limit_fade > 0.0:
            return None
        return jlim.zone_bounds(robot)

    def w_diag(self, joint_names: tuple[str, ...]) -> np.ndarray | None:
        """W's diagonal (n) in ``joint_names`` order, or None for the identity."""
        if not self.joint_weights:
            return None
        w = np.ones(len(joint_names))
        for name, value in self.joint_weights.items():
            w[joint_names.index(name)] = value
        return w

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/min_effort.hpp: [gain, reading, tau_max, has_w, w (n if has_w)],
        then, only while the push respects JLim's zone, [limit_fade, theta- (n), theta+ (n)]."""
        w = self.w_diag(robot.robot.joint_names)
        w = np.zeros(0) if w is None else w
        head = [self.gain, MIN_EFF_READINGS.index(self.reading), self.tau_max, float(w.size > 0)]
        zone = self.respected_zone(robot.robot)
        if zone is None:
            return np.concatenate([head, w])
        return np.concatenate([head, w, [self.limit_fade], zone[0], zone[1]])

    def generalized_force(self, state: RobotState) -> np.ndarray:
        """Eq. 6's ``f`` (nv) in the chosen reading (the quiet rest's fade comes after P)."""
        w = self.w_diag(state.robot.joint_names)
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
        zone = self.respected_zone(state.robot)
        if zone is not None:
            tau = fade_toward_limits(tau, state.q_joints, zone[0], zone[1], self.limit_fade)
        peak = float(np.max(np.abs(tau))) if tau.size else 0.0
        if self.tau_max > 0 and peak > self.tau_max:
            tau *= self.tau_max / peak
        return tau
