"""Every attractor's parameters scaled from COMAN's (``scenes/stand.toml``, the paper's robot,
tuned there) to another robot by its size, its motors and its joints' ranges.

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
=====================  ==========================================  ================================

Dimensionless choices (MinEff's ``reading``, the momentum ``form``) stay COMAN's; MinEff's
``limit_fade`` [rad] stays COMAN's. The stepping attractor (``swing_foot``) is left off:
the figures asked for are the feet in place. This module imports neither viser nor rerun.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

G = 9.81  # [m/s^2]
JLIM_MARGIN = 0.03  # JLim's Delta: the zone is 3 % of each joint's range inside each limit


@dataclass(frozen=True)
class RobotSize:
    """What the scaling reads of a robot: mass [kg], CoM height [m], leg length [m] (the root
    body's height above the floor) in the start posture, and the leg torque [N m] (the
    smallest torque limit on the root-to-support chains)."""

    mass_kg: float
    com_height_m: float
    leg_length_m: float
    leg_torque_nm: float

    @property
    def omega(self) -> float:
        """``sqrt(g / h)`` [1/s]."""
        return math.sqrt(G / self.com_height_m)


# COMAN in scenes/stand.toml (keyframe "stand", effort_limit 50 N m): tests check these
# against its model.
COMAN = RobotSize(mass_kg=28.883, com_height_m=0.541, leg_length_m=0.515, leg_torque_nm=50.0)

# COMAN's attractor parameters (scenes/stand.toml)
COMAN_PARAMS: dict[str, dict[str, float]] = {
    "min_eff": {"gain": 0.1, "tau_max": 10.0},
    "mom_j": {"gain": 10.0},
    "lin_mom_com": {"gain": 1.0, "eps": 0.05},
    "ang_mom_com": {"gain": 0.5, "eps": 0.05},
    "jlim": {"margin": 0.174, "k_spring": 3000.0, "k_damper": 2.0},
    "foot_land": {
        "k_spring": 4000.0,
        "k_damper": 120.0,
        "k_rot": 150.0,
        "k_rot_damper": 3.0,
        "max_force": 300.0,
    },
    "ee": {"k_spring": 200.0, "k_damper": 20.0, "max_force": 40.0},
}


def _spring_set(p: dict[str, float], r: RobotSize, ref: RobotSize) -> dict[str, float]:
    """A Cartesian spring-damper's gains (FootLanding, EEff) scaled as in the module docstring."""
    mass = r.mass_kg / ref.mass_kg
    weight_torque = (r.mass_kg * r.leg_length_m) / (ref.mass_kg * ref.leg_length_m)
    rate = r.omega / ref.omega
    scale = {
        "k_spring": mass * ref.leg_length_m / r.leg_length_m,
        "k_damper": mass * rate,
        "k_rot": weight_torque,
        "k_rot_damper": weight_torque / rate,
        "max_force": mass,
    }
    return {k: v * scale[k] for k, v in p.items()}


def scaled_params(r: RobotSize, ref: RobotSize = COMAN) -> dict[str, dict[str, float]]:
    """Every attractor's parameters for robot ``r`` from COMAN's (the module docstring's rule),
    by attractor kind (``ee``: an end effector's)."""
    c = COMAN_PARAMS
    rate = r.omega / ref.omega
    weight_torque = (r.mass_kg * r.leg_length_m) / (ref.mass_kg * ref.leg_length_m)
    leg = r.leg_torque_nm / ref.leg_torque_nm
    momentum = r.mass_kg * math.sqrt(G * r.com_height_m)
    momentum_ref = ref.mass_kg * math.sqrt(G * ref.com_height_m)
    return {
        "min_eff": {
            "gain": c["min_eff"]["gain"] * weight_torque**2,
            "tau_max": c["min_eff"]["tau_max"] * leg,
        },
        "mom_j": {"gain": c["mom_j"]["gain"] * rate},
        "lin_mom_com": {
            "gain": c["lin_mom_com"]["gain"],
            "eps": c["lin_mom_com"]["eps"] * momentum / momentum_ref,
        },
        "ang_mom_com": {
            "gain": c["ang_mom_com"]["gain"],
            "eps": c["ang_mom_com"]["eps"]
            * (momentum * r.com_height_m)
            / (momentum_ref * ref.com_height_m),
        },
        "jlim": {
            "margin": JLIM_MARGIN,
            "k_spring": c["jlim"]["k_spring"] * leg,
            "k_damper": c["jlim"]["k_damper"] * leg / rate,
        },
        "foot_land": _spring_set(c["foot_land"], r, ref),
        "ee": _spring_set(c["ee"], r, ref),
    }
