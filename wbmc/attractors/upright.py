"""Upright: the trunk turned back to vertical after a push (an orientation end effector,
Eq. 16's form, on a trunk site).

A push on the upper body rotates the trunk about the hips. Nothing in Eq. 17's attractors
turns it back: MomJ and AMomCOM brake the motion, MinEff pulls toward less effort slowly,
and the trunk bows (measured on COMAN: 70 deg of pelvis pitch after a 13.5 N s push in front,
the fall rule's 50 deg passed while the feet and the CoM were still over the soles). This
attractor is a spring and a damper on the tilt of the site's z axis from the world's vertical,
its yaw left free:

    a = z x e_z,   theta = atan2(|a|, z . e_z),   r = theta a / |a|   (r = 0 when upright)
    M = k_rot r - k_rot_damper (w - (w . e_z) e_z),   f = J_w^T M,   tau = P f

``z`` the site's z axis and ``w`` its angular velocity (world frame), ``J_w`` the site's
angular Jacobian (world axes). ``r`` is the rotation vector of the shortest rotation taking
``z`` to the vertical (its yaw component is zero). Its C++ twin: cpp/attractors/upright.hpp.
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


def tilt_vector(z_axis: np.ndarray) -> np.ndarray:
    """The rotation vector [rad] (world frame) of the shortest rotation taking the unit axis
    ``z_axis`` to the world's vertical: ``theta a / |a|``, ``a = z x e_z`` (zero yaw)."""
    z = np.asarray(z_axis, dtype=float)
    a = np.array([z[1], -z[0], 0.0])  # z x e_z
    s = math.hypot(a[0], a[1])
    if s <= 1e-12:
        return np.zeros(3)  # upright (upside down has no one shortest rotation: none either)
    return (math.atan2(s, float(z[2])) / s) * a


@dataclass
class Upright(Attractor):
    """``M = k_rot r - k_rot_damper w_tilt``, ``tau = P J_w^T M`` (see the module docstring).

    Attributes:
        site: the trunk site whose z axis is kept vertical (COMAN's ``torso``).
        k_rot: the tilt spring [N m/rad]; k_rot_damper: the tilt damper [N m s/rad] (the
            angular velocity's horizontal part).
    """

    kind: ClassVar[str] = "upright"
    label: ClassVar[str] = "Upright: the trunk's tilt (Eq. 16's form)"
    short: ClassVar[str] = "Upright"
    equation: ClassVar[str] = "M = k_r theta (z x e_z)/|z x e_z| - k_d w_tilt;  tau = P J_w^T M"
    summary: ClassVar[str] = (
        "Turns the trunk back to vertical after a push, so the robot does not bow over: a "
        "spring and a damper on the tilt of a trunk site (its yaw left free)."
    )
    color: ClassVar[str] = "#d62728"
    order: ClassVar[float] = 4.5  # after AMomCOM, before JLim
    # in a ``wbmc init`` scene on point feet (measured on Go2 only), on a site of the trunk
    init_points_only: ClassVar[bool] = True
    in_init_scene: ClassVar[bool] = True
    init_root_site: ClassVar[bool] = True
    init_comment: ClassVar[str] = "Upright: the trunk's tilt (Eq. 16's form)"
    enabled: bool = param(False, label="enabled")
    site: str = param("torso", gui=False)
    k_rot: float = param(
        500.0, lo=0.0, unit="N m/rad", label="k_rot", slider=(0.0, 2000.0), step=10.0
    )
    k_rot_damper: float = param(
        10.0, lo=0.0, unit="N m s/rad", label="k_rot,D", slider=(0.0, 100.0), step=0.5
    )

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """On, ``k_rot`` [N m/rad] as ``m g L``, ``k_rot_damper`` [N m s/rad] as ``m g L /
        omega`` (:func:`~wbmc.robot_size.spring_scale`) from :data:`INIT_K_ROT` and
        :data:`INIT_K_ROT_DAMPER` (the site: ``wbmc init`` names one on the root body)."""
        scale = spring_scale(robot)
        return {
            "enabled": True,
            "k_rot": INIT_K_ROT * scale["k_rot"],
            "k_rot_damper": INIT_K_ROT_DAMPER * scale["k_rot_damper"],
        }

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/upright.hpp: [site, k_rot, k_rot_damper]."""
        return np.array([robot.site_index(self.site), self.k_rot, self.k_rot_damper], dtype=float)

    def compiles_for(self, robot: CompiledRobot) -> bool:
        """Whether the robot has the site (else it runs in Python, where an enabled one on a
        missing site says which sites there are)."""
        try:
            robot.site_index(self.site)
        except (ValueError, KeyError, IndexError):
            return False
        return True

    def generalized_force(self, state: RobotState) -> np.ndarray:
        jac_w = state.frame_jacobian(self.site)[3:]  # (3 x nv) world axes
        rotation = state.ws.data.oMf[state.ws.frame_id(self.site)].rotation
        w = jac_w @ state.v
        w_tilt = np.array([w[0], w[1], 0.0])
        moment = self.k_rot * tilt_vector(rotation[:, 2]) - self.k_rot_damper * w_tilt
        return jac_w.T @ moment
