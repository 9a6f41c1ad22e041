"""FootLanding: a lifted foot is attracted back to where it last stood (an EEff on the feet).

When a push unloads a foot, the contact set loses that sole and the controller treats the leg
as a free limb: nothing in Eq. 17 brings it back down, and COMAN ends up standing on one leg.
This attractor is the paper's EEff (Eq. 16) applied to each sole, switched on only while that
sole does not press on the floor (``state.touching``; the controller may still count it as a
support for a moment, see :class:`wbmc.contacts.SoleContacts`), with its touchdown pose
(position and orientation, remembered from the last tick it pressed) as the target:

    F = k_s (x_td - x) - k_d xd,   M = k_r log(R_td R^T) - k_rd w,   f = J^T [F; M]

(world axes, J the sole's 6D Jacobian). The force is bounded by ``max_force``. With ``press``
> 0 the position target is that far below the touchdown pose (``x_td - press e_z``): without
it MinEff's gradient, which a lifted leg costs nothing to follow, balances the spring with the
foot a centimetre or two above the floor, and COMAN stands on one leg after a sideways push.

While the controller still counts the lifted sole as a support, P treats that sole as fixed
and would remove any force on it: the force then acts at the leg's own joints, ``tau =
(J^T [F; M])`` without the base columns (the swing leg's Jacobian transpose), the stance leg
taking the reaction. Once the sole is no longer a support, the force is projected like any
EEff (Eq. 16), ``tau = P J^T [F; M]``: the stance leg moves too (it levels a tilted pelvis, so
the swing hip is not pushed into its joint-limit zone and held there by JLim).

A point foot (a quadruped's, a 3D contact) gets the position spring alone (``M = 0``, no
orientation to hold). An unloaded foot may also slide while it still touches (Go2's front point
feet under a backward push, on friction 0.4; COMAN's unloaded sole under a push diagonally in
front with the trunk kept upright): with ``slide_speed`` > 0 a touching support moving faster
than it keeps its touchdown pose and is pulled back to it like a lifted one (a sole released for
a step is no support: it swings, it does not slide).

A support may also creep: MuJoCo's soft friction lets a sole under a steady tangential force
slip at a speed in proportion to it (G1's soles, pushed apart by Eq. 3's contact forces at
0.7 N of 158 N, spread from 0.12 to 0.46 m from its centre in 110 s and the robot fell; a
wider stance pushes harder, so the creep grows). With ``creep_tolerance`` > 0 each sole that
is a support keeps where it landed (``x_land``, from its first tick as a support) and, once it
is farther than the tolerance from it, is pulled back at its leg's joints by the position
spring on the excess alone (zero at the tolerance: no step in the torque). Point feet and
line soles are left out: Go2 stands without any creep (0.5 mm in 10 s), and held its pushes
survived 0.38 of its limit in front instead of 0.75 (their slip under a push is
ContactShare's); H1's line soles turn out about the vertical and slip 8-10 cm 15-25 s after
the start, then stand, and held H1 fell at 34 s:

    d = x - x_land,   F = -k_s max(0, |d| - creep_tolerance) d / |d|,   tau = (J^T [F; 0])_joints
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from wbmc.attractors.base import Attractor, param, runtime
from wbmc.robot_size import G, spring_scale
from wbmc.state import RobotState

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot
    from wbmc.model import Robot
    from wbmc.robot_size import RobotSize

SLIDE_FRACTION = 0.03  # slide_speed in a scene wbmc init writes, x sqrt(g L) [m/s]
CREEP_FRACTION = 0.01  # creep_tolerance in a scene wbmc init writes, x the leg length [m]


def feet_of(robot: Robot) -> tuple[str, ...]:
    """The feet FootLanding returns: a floating base's supports (soles and point feet)."""
    return tuple(robot.contact_sites) if robot.floating else ()


@dataclass
class FootLanding(Attractor):
    """Attributes:
    k_spring: [N/m]; k_damper: [N s/m] (position of the sole).
    k_rot: [N m/rad]; k_rot_damper: [N m s/rad] (orientation of the sole).
    max_force: bound on |F| [N] (the moment is bounded by the same factor).
    slide_speed: a touching foot that is a support and moves faster than this [m/s] is
        sliding: pulled back to its touchdown pose (a sole released for a step is not); 0 =
        only a lifted one (the paper's robot's default).
    creep_tolerance: how far a full sole (not a point foot, not a line sole) that is a
        support may creep from where it landed [m] before it is pulled back (the module
        docstring); 0 = off (COMAN's scenes).
    press: a lifted foot's position target this far below its touchdown pose [m], so it
        comes down onto the floor; 0 = at the pose (the default; `stand` presses 0.04).
    """

    kind: ClassVar[str] = "foot_land"
    label: ClassVar[str] = "FootLanding: a lifted foot back to its place"
    short: ClassVar[str] = "FootLanding"
    requires_feet: ClassVar[bool] = True  # a floating base's supports (:func:`feet_of`)
    equation: ClassVar[str] = (
        "F = k_s (x_td - press e_z - x) - k_d xd,  M = k_r log(R_td R^T) - k_rd w;  "
        "tau = P J^T [F; M]"
    )
    summary: ClassVar[str] = "Brings a foot that a push lifted back down to where it stood."
    color: ClassVar[str] = "#8c564b"
    order: ClassVar[float] = 6.0
    in_init_scene: ClassVar[bool] = True
    init_tuned: ClassVar[bool] = True
    init_comment: ClassVar[str] = "a lifted or sliding foot returns to where it stood"
    k_spring: float = param(4000.0, lo=0.0, unit="N/m", slider=(0.0, 8000.0), step=50.0)
    k_damper: float = param(120.0, lo=0.0, unit="N s/m", slider=(0.0, 300.0), step=1.0)
    k_rot: float = param(150.0, lo=0.0, unit="N m/rad", slider=(0.0, 300.0), step=1.0)
    k_rot_damper: float = param(3.0, lo=0.0, unit="N m s/rad", slider=(0.0, 10.0), step=0.1)
    max_force: float = param(300.0, lo=0.0, unit="N", slider=(0.0, 500.0), step=5.0)
    slide_speed: float = param(0.0, lo=0.0, unit="m/s", slider=(0.0, 0.5), step=0.01)
    creep_tolerance: float = param(0.0, lo=0.0, unit="m", slider=(0.0, 0.05), step=0.001)
    press: float = param(0.0, lo=0.0, hi=0.1, unit="m", step=0.001)
    # each foot's last pose in contact: site -> (position [m], rotation), world frame
    touchdown: dict[str, tuple[np.ndarray, np.ndarray]] = runtime(dict)
    # each support's position where it landed (its first tick as a support) [m], world frame
    landed: dict[str, np.ndarray] = runtime(dict)

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """A Cartesian spring-damper scaled by the robot's weight and rate
        (:func:`~wbmc.robot_size.spring_scale`): ``k_spring`` [N/m] as ``m g / L``,
        ``k_damper`` [N s/m] as ``m omega``, ``k_rot`` [N m/rad] as ``m g L``, ``k_rot_damper``
        [N m s/rad] as ``m g L / omega``, ``max_force`` [N] as ``m g``. ``slide_speed``
        [m/s] :data:`SLIDE_FRACTION` of ``sqrt(g L)``, ``creep_tolerance`` [m]
        :data:`CREEP_FRACTION` of ``L`` (COMAN's 0 for both: off)."""
        scale = spring_scale(robot)
        out = {k: cls.default_value(k) * f for k, f in scale.items()}
        out["slide_speed"] = SLIDE_FRACTION * math.sqrt(G * robot.leg_length_m)
        out["creep_tolerance"] = CREEP_FRACTION * robot.leg_length_m
        return out

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray:
        """cpp/attractors/foot_landing.hpp: [k_s, k_d, k_rot, k_rot_d, max_force, slide_speed,
        creep_tolerance, press, feet...]."""
        gains = [self.k_spring, self.k_damper, self.k_rot, self.k_rot_damper, self.max_force]
        feet = [robot.site_index(s) for s in feet_of(robot.robot)]
        extra = [self.slide_speed, self.creep_tolerance, self.press]
        return np.array([*gains, *extra, *feet], dtype=float)

    def generalized_force(self, state: RobotState) -> np.ndarray:
        f = np.zeros(state.nv)
        for f_sole in self.sole_forces(state).values():
            f += f_sole
        return f

    def sole_forces(self, state: RobotState) -> dict[str, np.ndarray]:
        """Each lifted (sliding, creeping) foot's generalized force ``J^T [F; M]`` (nv), by
        site."""
        out: dict[str, np.ndarray] = {}
        memory = self.touchdown
        data = state.ws.data
        points = state.ws.robot.point_contacts
        for site in feet_of(state.ws.robot):
            placement = data.oMf[state.ws.frame_id(site)]
            point = site in points
            support = site in state.contacts
            if site in state.touching:
                sliding = (  # (a support: a sole released for its step swings, it does not slide)
                    self.slide_speed > 0
                    and site in memory
                    and support
                    and float(np.linalg.norm(state.frame_jacobian(site)[:3] @ state.v))
                    > self.slide_speed
                )
                if not sliding:
                    memory[site] = (placement.translation.copy(), placement.rotation.copy())
                    full_sole = not point and site not in state.ws.robot.line_soles
                    creep = self.creep_force(site, placement.translation, support and full_sole)
                    if creep is not None:
                        out[site] = state.frame_jacobian(site)[:3].T @ creep
                    continue
            else:
                self.landed.pop(site, None)
            if site not in memory:
                continue  # never stood on it (e.g. started in the air): nothing to return to
            x_td, r_td = memory[site]
            jac = state.frame_jacobian(site)
            vel = jac @ state.v
            target = x_td - np.array([0.0, 0.0, self.press])  # (world z: onto the floor)
            force = self.k_spring * (target - placement.translation) - self.k_damper * vel[:3]
            if point:
                moment = np.zeros(3)  # a point foot: no orientation to hold
            else:
                moment = self.k_rot * pin.log3(r_td @ placement.rotation.T)
                moment -= self.k_rot_damper * vel[3:]
            norm = float(np.linalg.norm(force))
            if self.max_force > 0 and norm > self.max_force:
                scale = self.max_force / norm
                force *= scale
                moment *= scale
            out[site] = jac.T @ np.concatenate([force, moment])
        return out

    def creep_force(self, site: str, position: np.ndarray, holds: bool) -> np.ndarray | None:
        """The pull [N] (world) on a touching foot at ``position`` [m] back toward where it
        landed, past ``creep_tolerance``; None within it, off, or unless ``holds`` (a sole that
        is a support: one released for a step forgets where it landed)."""
        if self.creep_tolerance <= 0.0 or not holds:
            self.landed.pop(site, None)
            return None
        anchor = self.landed.setdefault(site, position.copy())
        d = position - anchor
        dist = float(np.linalg.norm(d))
        excess = dist - self.creep_tolerance
        if excess <= 0.0:
            return None
        force = (-self.k_spring * excess / dist) * d
        norm = float(np.linalg.norm(force))
        if self.max_force > 0 and norm > self.max_force:
            force *= self.max_force / norm
        return force

    def torque(self, state: RobotState) -> np.ndarray:
        """Joint torques (n) [N m]: a sole still counted as a support acts at its leg's joints
        (the joint part of its force, unprojected); a sole that is not, through P."""
        tau = np.zeros(state.n)
        for site, f_sole in self.sole_forces(state).items():
            tau += f_sole[6:] if site in state.contacts else state.project(f_sole)
        return tau
