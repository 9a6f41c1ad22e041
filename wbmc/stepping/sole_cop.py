"""What a stance sole can push: the ankle torques limited to a centre of pressure inside the
sole (single support while a foot swings).

Eqs. 2-3 project gravity compensation (and every attractor) through the contact null space
of the supports: they take each support for a rigid 6D contact, able to push any wrench. A
sole on a floor pushes only down, with its centre of pressure (CoP) inside the sole. In
double support the two soles share the load and the assumption holds for the pushes the feet
in place recover; on one sole it does not: the ankles ask for a CoP past the heel or the toe,
and the stance foot rolls (measured: 22 deg within 80 ms of lift-off).

The distal-most joints of the stance leg (the ankle) carry the foot's whole ground wrench:
for a vertical force ``N`` at a point ``p`` of the sole, ``tau_j = -N e_z . J_lin(p)[:, j]``
(the foot's own weight and inertia neglected), with ``J_lin(p) = J_lin(site) + J_ang x r``,
``r = p - site``. Over the sole's four corners that gives each ankle joint the interval its
torque must stay in for some CoP inside the sole to exist (the box around that set; exact
when the ankle axes are the sole's). ``N``: the robot's weight, ``m g``. The total torque's
ankle entries are clipped to ``margin`` of each interval, about its middle.
"""

from __future__ import annotations

import numpy as np

from wbmc.stepping.steps import G

ANKLE_JOINTS = 2  # the distal-most hinges of a stance leg that the sole's wrench loads


def ankle_joints(robot, site: str, count: int = ANKLE_JOINTS) -> tuple[int, ...]:  # noqa: ANN001
    """The ``count`` joints (indices into the actuated joints) nearest the sole ``site`` on
    its chain to the base: those whose Jacobian column moves the site, deepest first."""
    model = robot.pin
    frame = model.frames[model.getFrameId(site)]
    joint = frame.parentJoint
    chain: list[int] = []
    while joint > 0 and len(chain) < count:
        idx_v = model.joints[joint].idx_v
        if idx_v >= 6:  # an actuated joint (not the floating base)
            chain.append(idx_v - 6)
        joint = model.parents[joint]
    return tuple(chain)


def cop_torque_bounds(
    state, site: str, corners_local: np.ndarray, joints: tuple[int, ...], normal_n: float
) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """Each ankle joint's torque interval [N m] (lo, hi) for a CoP inside the sole.

    Args:
        state: a RobotState (its ws.data at this tick's kinematics).
        site: the stance sole's site.
        corners_local: the sole's 4 corners in the site's frame (x-y, z = 0) [m].
        joints: the joints' indices into the actuated joints.
        normal_n: the sole's normal force [N].
    """
    jac = state.frame_jacobian(site)  # 6 x nv, LOCAL_WORLD_ALIGNED
    placement = state.ws.data.oMf[state.ws.frame_id(site)]
    rot = placement.rotation
    cols = [6 + j for j in joints]
    j_lin = jac[:3, cols]  # (3 x k)
    j_ang = jac[3:, cols]
    values = []
    for corner in np.asarray(corners_local, dtype=float):
        r = rot @ np.array([corner[0], corner[1], 0.0])  # site -> corner, world axes
        lin = j_lin + np.cross(j_ang.T, r).T  # J_lin at the corner
        values.append(-normal_n * lin[2])  # tau_j for N at that corner
    values = np.array(values)  # (4 x k)
    return values.min(axis=0), values.max(axis=0)


def clip_to_sole(
    state,  # noqa: ANN001
    tau_total: np.ndarray,
    site: str,
    corners_local: np.ndarray,
    joints: tuple[int, ...],
    margin: float,
    share: float = 1.0,
) -> np.ndarray:
    """``tau_total`` with the stance ankle's joints clipped to ``margin`` (0-1) of what the sole
    can push (see the module docstring), ``share`` (0-1) of the weight on it; the other
    joints untouched."""
    mass = float(state.robot.total_mass)
    lo, hi = cop_torque_bounds(state, site, corners_local, joints, share * mass * G)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * margin
    out = np.array(tau_total, dtype=float, copy=True)
    idx = list(joints)
    out[idx] = np.clip(out[idx], mid - half, mid + half)
    return out


__all__ = ["ANKLE_JOINTS", "ankle_joints", "clip_to_sole", "cop_torque_bounds"]
