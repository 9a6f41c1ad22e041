"""Soles a leg cannot load in every direction: the contact rows it leaves to the foot.

A leg with fewer than six joints (Unitree H1's: hip yaw, roll, pitch, knee, ankle pitch; no
ankle roll) cannot resist every wrench at its sole: one wrench ``w`` (the left null vector of
the sole's Jacobian over the leg's joints, ``J_leg^T w = 0``) passes through the leg with no
joint torque. With both soles as 6D contacts (Eq. 3's ``Jc``), double support's rows are then
(nearly) dependent (H1: rank 11 of 12, smallest singular value 1.6e-9 of 2.8), and Eq. 3's
minimum-norm torque leaves the leg's share of that load to the foot: H1's soles would need a
roll moment of 15 N m each, a centre of pressure 6 cm beside a foot that has 1 cm, and the
feet roll. Such a sole is held as a *line foot*: its rotational row most aligned with ``w``'s
moment (H1's: the roll about the foot's x axis) is not a constraint (5 rows) while another
support shares the load, so the contact takes no moment about that axis (alone, the sole keeps
its 6 rows: a free roll would let the robot tip about it). In double support the gravity
compensation also replaces the soles' force rows most aligned with ``w``'s force (H1's:
sideways) by their sum: the soles may push sideways together (holding a tilted base) but not
squeeze the floor against each other.
Else its minimum-norm torques leave the hips' roll load to that squeeze (31 N each on H1, a
wrench no joint feels), which MuJoCo's soft friction lets creep apart ~1 cm/s; now the hip
rolls carry it (about 23 N m each).

:func:`free_rows` finds them once, when a robot loads, at its first keyframe (else ``qpos0``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from wbmc.model import Robot

FULL_LEG_JOINTS = 6  # a leg with this many joints can resist any wrench at its sole


def leg_columns(model: pin.Model, frame_id: int) -> list[int]:
    """The velocity columns of the joints between the root and a frame (the leg's)."""
    joint = model.frames[frame_id].parentJoint
    return [model.joints[j].idx_v for j in model.supports[joint] if j > 1]


def free_rows(robot: Robot, q: np.ndarray) -> dict[str, tuple[int, int]]:
    """For each sole of ``robot`` carried by a leg of fewer than :data:`FULL_LEG_JOINTS`
    joints: (its free rotational row, 3-5: about the sole's x, y, z; its free force row, 0-2)
    the rows most aligned with the moment and the force of the wrench ``w`` the leg cannot
    resist (at ``q``)."""
    model = robot.pin
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    out: dict[str, int] = {}
    for site in robot.soles:
        fid = model.getFrameId(site, pin.FrameType.OP_FRAME)
        cols = leg_columns(model, fid)
        if not cols or len(cols) >= FULL_LEG_JOINTS:
            continue
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, cols]
        _, _, vt = np.linalg.svd(jac.T)  # (n_leg x 6): its last right singular vector is w
        w = vt[-1]
        out[site] = (3 + int(np.argmax(np.abs(w[3:]))), int(np.argmax(np.abs(w[:3]))))
    return out
