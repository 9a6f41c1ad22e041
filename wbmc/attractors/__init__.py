"""The attractors of the paper, each one module behind :class:`Attractor`."""

from wbmc.attractors.base import Attractor
from wbmc.attractors.centroidal_momentum import AngularMomentum, LinearMomentum
from wbmc.attractors.end_effector import EndEffector
from wbmc.attractors.foot_landing import FootLanding
from wbmc.attractors.joint_limits import JointLimits
from wbmc.attractors.joint_momentum import JointMomentum
from wbmc.attractors.min_effort import MinEffort

__all__ = [
    "Attractor",
    "AngularMomentum",
    "EndEffector",
    "FootLanding",
    "JointLimits",
    "JointMomentum",
    "LinearMomentum",
    "MinEffort",
]
