"""Upright: the trunk turned back to vertical after a push (an orientation end effector,
Eq. 16's form, on a trunk site).

A push on the upper body rotates the trunk about the hips. Nothing in Eq. 17's attractors
turns it back: MomJ and AMomCOM brake the motion, MinEff pulls toward less effort slowly,
and the trunk bows (measured on COMAN: 70 deg of pelvis pitch after a 13.5 N s push in front,
the fall rule's 50 deg passed while the feet and the CoM were still over the soles). This
attractor is a spring and a damper on the tilt of the site's z axis from the world's vertical,
its yaw left free; the spring acts only past ``free_tilt`` (as JLim acts only in its zone), so
at rest the trunk leans where the other attractors put it (MinEff leans COMAN's 7.9 deg
forward) and no joint is held between the two:

    a = z x e_z,   theta = atan2(|a|, z . e_z),   r = max(0, theta - free_tilt) a / |a|
    M = k_rot r - k_rot_damper (w - (w . e_z) e_z),   f = J_w^T M,   tau = P f

``z`` the site's z axis and ``w`` its angular velocity (world frame), ``J_w`` the site's
angular Jacobian (world axes). ``a / |a|`` is the axis of the shortest rotation taking ``z``
to the vertical (horizontal: no yaw). The spring is the gradient of ``V = k_rot max(0, theta -
free_tilt)^2 / 2``. Its C++ twin: cpp/attractors/upright.hpp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from wbmc.attractors.base import Attractor, param
from wbmc.robot_size import spring_scale
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.robot_size import RobotSize

# ``wbmc init``'s gains at COMAN's scale (scaled to the robot by :meth:`Upright.scaled`), chosen
# on Go2 (its scene: 118 N m/rad, 14.9 N m s/rad); a spring and damper heavier than the
# defaults (COMAN's stand), as a point-footed trunk turns on four legs
INIT_K_ROT = 400.0  # [N m/rad]
INIT_K_ROT_DAMPER = 72.0  # [N m s/rad]


def tilt_vector(z_axis: np.ndarray, free_tilt: float = 0.0) -> np.ndarray:
    """The rotation vector [rad] (world frame) of the shortest rotation taking the unit axis
    ``z_axis`` to the world's vertical, less ``free_tilt`` [rad] of its angle: ``max(0, theta -
    free_tilt) a / |a|``, ``a = z x e_z`` (zero yaw)."""
    z = np.asarray(z_axis, dtype=float)
    a = np.array([z[1], -z[0], 0.0])  # z x e_z
    s = math.hypot(a[0], a[1])
    if s <= 1e-12:
        return np.zeros(3)  # upright (upside down has no one shortest rotation: none either)
    excess = math.atan2(s, float(z[2])) - free_tilt
    return (excess / s) * a if excess > 0.0 else np.zeros(3)


@dataclass
class Upright(Attractor):
    """``M = k_rot r - k_rot_damper w_tilt``, ``tau = P J_w^T M`` (see the module docstring).

    Attributes:
        site: the trunk site whose z axis is kept upright (required; COMAN's scenes name
            its torso's).
        k_rot: the tilt spring [N m/rad], past ``free_tilt`` [rad]; k_rot_damper: the tilt
            damper [N m s/rad] (the angular velocity's horizontal part).
    """

    kind: ClassVar[str] = "upright"
    label: ClassVar[str] = "Upright: the trunk's tilt (Eq. 16's form)"
    short: ClassVar[str] = "Upright"
    equation: ClassVar[str] = (
        "M = k_r max(0, theta - theta_free) (z x e_z)/|z x e_z| - k_d w_tilt;  tau = P J_w^T M"
    )
    summary: ClassVar[str] = (
        "Turns the trunk back toward vertical after a push, so the robot does not bow over: a "
        "spring on the tilt of a trunk site past a free tilt, and a damper (its yaw left free)."
    )
    color: ClassVar[str] = "#d62728"
    order: ClassVar[float] = 7.5  # after the paper's, foot landing and stepping
    requires_feet: ClassVar[bool] = True  # a floating base standing on its feet
    # in a ``wbmc init`` scene on point feet (measured on Go2 only), on a site of the trunk
    init_points_only: ClassVar[bool] = True
    in_init_scene: ClassVar[bool] = True
    init_root_site: ClassVar[bool] = True
    init_comment: ClassVar[str] = "Upright: the trunk's tilt (Eq. 16's form)"
    enabled: bool = param(False, label="enabled")
    site: str = param("", gui=False)  # (required: the scene names it, COMAN's "torso")
    k_rot: float = param(
        500.0, lo=0.0, unit="N m/rad", label="k_rot", slider=(0.0, 2000.0), step=10.0
    )
    k_rot_damper: float = param(
        10.0, lo=0.0, unit="N m s/rad", label="k_rot,D", slider=(0.0, 100.0), step=0.5
    )
    free_tilt: float = param(0.2, lo=0.0, hi=1.5, unit="rad", label="free tilt", step=0.01)

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """On, ``k_rot`` [N m/rad] as ``m g L``, ``k_rot_damper`` [N m s/rad] as ``m g L /
        omega`` (:func:`~wbmc.robot_size.spring_scale`) from :data:`INIT_K_ROT` and
        :data:`INIT_K_ROT_DAMPER`, no free tilt (a quadruped's trunk stands level; the site:
        ``wbmc init`` names one on the root body)."""
        scale = spring_scale(robot)
        return {
            "enabled": True,
            "k_rot": INIT_K_ROT * scale["k_rot"],
            "k_rot_damper": INIT_K_ROT_DAMPER * scale["k_rot_damper"],
            "free_tilt": 0.0,
        }

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/upright.hpp: [site (-1: none named), k_rot, k_rot_damper,
        free_tilt]."""
        site = robot.site_index(self.site) if self.site else -1
        return np.array([site, self.k_rot, self.k_rot_damper, self.free_tilt], dtype=float)

    def compiles_for(self, robot: CompiledRobot) -> bool:
        """Whether the robot has the site, or none is named (compiled either way: an attractor
        in Python, even off, takes the stepping limit out of C++); an unknown site runs in
        Python, which says which sites there are."""
        if not self.site:
            return True
        try:
            robot.site_index(self.site)
        except (ValueError, KeyError, IndexError):
            return False
        return True

    def generalized_force(self, state: RobotState) -> np.ndarray:
        if not self.site:  # no trunk named (a robot's scene that does not use it): nothing
            return np.zeros(state.nv)
        jac_w = state.frame_jacobian(self.site)[3:]  # (3 x nv) world axes
        rotation = state.ws.data.oMf[state.ws.frame_id(self.site)].rotation
        w = jac_w @ state.v
        w_tilt = np.array([w[0], w[1], 0.0])
        tilt = tilt_vector(rotation[:, 2], self.free_tilt)
        moment = self.k_rot * tilt - self.k_rot_damper * w_tilt
        return jac_w.T @ moment
