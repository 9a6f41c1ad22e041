"""Every attractor's parameters scaled from COMAN's (``scenes/stand.toml``, the paper's robot,
tuned there; every attractor's defaults) to another robot by its size, its motors and its
joints' ranges. Each attractor states and applies its own rule (:meth:`Attractor.scaled
<wbmc.attractors.Attractor.scaled>` in its file of ``wbmc/attractors/``); this module asks every
registered attractor class that a scene ``wbmc init`` writes has (``in_init_scene``) and names
none. The rules, summed up:

The rule. With the robot's mass ``m`` [kg], CoM height ``h`` [m] and leg length ``L`` [m]
(the root body's height above the floor) in the start posture, ``omega = sqrt(g / h)`` [1/s]
(the inverted pendulum's rate, the capture point's), the leg torque ``tau_leg`` [N m] (the
smallest torque limit of the joints between the root and the supports: what every leg joint
can give) and COMAN's values (subscript C, :data:`COMAN`):

=====================  ==========================================  ================================
attractor              parameter                                   scaled as
=====================  ==========================================  ================================
MinEff (Eqs. 4-6)      ``gain`` [1/(N m)]: ``f = -k grad E``,       ``k_C ((m g L) / (m g L)_C)^2``
                       grad E ~ torque^2                            (measured, not derived: the
                                                                    dimensional ``1 / (m g L)``
                                                                    gives Go2 0.34 and its point
                                                                    feet slide 8 cm in 10 s; with
                                                                    ``m g L`` they slide 1.04 cm,
                                                                    with its square 1.1 mm; G1
                                                                    and COMAN stand with either)
                       ``tau_max`` [N m]                            ``tau_max,C / tau_leg,C``
                                                                    x ``tau_leg`` (0.2)
MomJ (Eqs. 7-8)        ``gain`` [1/s]                               ``k_C omega / omega_C``
LMomCOM (Eq. 11)       ``gain`` (its push ``k A^T u`` already       ``k_C``; ``eps`` [kg m/s] as
                       scales with m and the robot's size)          ``m sqrt(g h)``
                       ``com_gain`` [1/s]: its reference brings     ``0.5 omega`` (COMAN's 0: off;
                       the CoM back over ``com_ref``                G1 drifts off a sideways push
                                                                    without it); ``com_ref`` the
                                                                    start posture's CoM
AMomCOM (Eq. 12)       ``gain``                                     ``k_C``; ``eps`` [kg m^2/s] as
                                                                    ``m h sqrt(g h)``
JLim (Eqs. 13-15)      ``margin`` Delta: a fraction of each         :data:`JLIM_MARGIN` for every
                       joint's range                                joint (COMAN's 0.174 puts a
                                                                    straight knee, G1's, H1's, in
                                                                    the zone: it bends it and the
                                                                    robot falls)
                       ``k_spring`` [N m]                           ``k_C / tau_leg,C`` x
                                                                    ``tau_leg`` (60 tau_leg)
                       ``k_damper`` [N m s/rad]                     ``k_C / tau_leg,C`` x
                                                                    ``tau_leg omega_C / omega``
FootLanding, EEff      ``k_spring`` [N/m]                           as ``m g / L``
(Eq. 16)               ``k_damper`` [N s/m]                         as ``m omega``
                       ``k_rot`` [N m/rad]                          as ``m g L``
                       ``k_rot_damper`` [N m s/rad]                 as ``m g L / omega``
                       ``max_force`` [N]                            as ``m g``
FootLanding            ``slide_speed`` [m/s]: a touching foot       ``0.03 sqrt(g L)`` (COMAN's 0:
                       faster slides, is pulled back                off; Go2's front point feet
                                                                    slide under a backward push)
=====================  ==========================================  ================================

Dimensionless choices (MinEff's ``reading``, the momentum ``form``) stay COMAN's; MinEff's
``limit_fade`` [rad] stays COMAN's. An attractor that does not say (the stepping one) keeps
its defaults and is left out of the scene: the figures asked for are the feet in place. The
robot's measures (:class:`RobotSize`) live in :mod:`wbmc.robot_size`, which names no
attractor. This module imports neither viser nor rerun.
"""

from __future__ import annotations

from typing import Any

from wbmc.attractors import attractor_classes
from wbmc.robot_size import COMAN, JOINT_ZONE, G, RobotSize

JLIM_MARGIN = JOINT_ZONE  # JLim's Delta: the zone is 3 % of each joint's range inside each limit

__all__ = ["COMAN", "G", "JLIM_MARGIN", "RobotSize", "scaled_params"]


def scaled_params(r: RobotSize) -> dict[str, dict[str, Any]]:
    """The parameters of every attractor a scene ``wbmc init`` writes has, for robot ``r``,
    by attractor kind (each class's :meth:`~wbmc.attractors.Attractor.scaled`; the per-site
    one's: an end effector's)."""
    return {c.kind: c.scaled(r) for c in attractor_classes() if c.in_init_scene}
