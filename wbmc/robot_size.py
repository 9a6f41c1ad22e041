"""A robot's size as the attractors' scaling reads it (:meth:`wbmc.attractors.Attractor.
scaled`): mass, CoM height, leg length, leg torque, the pendulum rate, and COMAN's (the paper's
robot, whose values are every attractor's defaults). Names no attractor; imports numpy only."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

G = 9.81  # [m/s^2]
# The fraction of each joint's range kept clear inside each limit on a robot brought in by
# ``wbmc init``: its start posture stays out of it and JLim's zone (Delta) is it.
JOINT_ZONE = 0.03


@dataclass(frozen=True)
class RobotSize:
    """What the scaling reads of a robot: mass [kg], CoM height [m], leg length [m] (the root
    body's height above the floor) in the start posture, the leg torque [N m] (the smallest
    torque limit on the root-to-support chains) and where the CoM stands (x, y) [m, world]."""

    mass_kg: float
    com_height_m: float
    leg_length_m: float
    leg_torque_nm: float
    com_xy_m: tuple[float, float] = field(default=(0.0, 0.0))

    @property
    def omega(self) -> float:
        """``sqrt(g / h)`` [1/s]: the inverted pendulum's rate, the capture point's."""
        return math.sqrt(G / self.com_height_m)

    @property
    def momentum(self) -> float:
        """``m sqrt(g h)`` [kg m/s]: the pendulum's momentum scale."""
        return self.mass_kg * math.sqrt(G * self.com_height_m)


# COMAN in scenes/stand.toml (keyframe "stand", effort_limit 50 N m): tests check these
# against its model. Every attractor's defaults are COMAN's values.
COMAN = RobotSize(mass_kg=28.883, com_height_m=0.541, leg_length_m=0.515, leg_torque_nm=50.0)


def weight_torque_ratio(r: RobotSize, ref: RobotSize = COMAN) -> float:
    """``(m g L) / (m g L)_ref``: the weight's torque at the leg's length, relative."""
    return (r.mass_kg * r.leg_length_m) / (ref.mass_kg * ref.leg_length_m)


def spring_scale(r: RobotSize, ref: RobotSize = COMAN) -> dict[str, float]:
    """The factors of a Cartesian spring-damper's gains from ``ref`` to ``r``, by field name:
    ``k_spring`` [N/m] as ``m g / L``, ``k_damper`` [N s/m] as ``m omega``, ``k_rot`` [N m/rad]
    as ``m g L``, ``k_rot_damper`` [N m s/rad] as ``m g L / omega``, ``max_force`` [N] as
    ``m g``."""
    mass = r.mass_kg / ref.mass_kg
    weight_torque = weight_torque_ratio(r, ref)
    rate = r.omega / ref.omega
    return {
        "k_spring": mass * ref.leg_length_m / r.leg_length_m,
        "k_damper": mass * rate,
        "k_rot": weight_torque,
        "k_rot_damper": weight_torque / rate,
        "max_force": mass,
    }
