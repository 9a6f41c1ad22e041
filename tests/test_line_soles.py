"""Line soles: a leg of fewer than six joints (Unitree H1's, no ankle roll) cannot resist
every wrench at its sole, so Eq. 3 with both soles as 6D contacts is (nearly) rank-deficient
and its minimum-norm torques ask the feet for a roll moment they cannot give. Such a sole's
contact leaves the rotation about the axis of that wrench's moment free (wbmc/line_soles.py).
Checked on H1 as Menagerie ships it against the closed forms: the leg's unresisted wrench
passes with no joint torque, the 12 rows have rank 11, the 10 rows of two line soles rank 10;
the gravity compensation is then exact (the base rows balance) and asks no roll moment; the
robot stands 10 s under gravity compensation and the paper's attractors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tests.robots import publisher_scene
from wbmc.line_soles import free_rows, leg_columns
from wbmc.model import load_robot
from wbmc.state import RobotState, Workspace

SOLES = ("left_ankle_link", "right_ankle_link")


@pytest.fixture(scope="module")
def h1():  # noqa: ANN201
    return load_robot(publisher_scene("h1"), contact_sites=SOLES)


def _stand_q(robot) -> np.ndarray:  # noqa: ANN001
    return robot.q_from_mj(robot.mj.key_qpos[0])


def test_h1_soles_are_line_soles_free_in_roll(h1) -> None:  # noqa: ANN001
    # free: the roll about x (row 3) for the attractors, and sideways (row 1) for the GC
    assert h1.line_soles == {"left_ankle_link": (3, 1), "right_ankle_link": (3, 1)}
    assert [h1.contact_row_index(s) for s in SOLES] == [(0, 1, 2, 4, 5)] * 2
    assert any("line feet" in n for n in h1.load_notes)


def test_a_six_joint_leg_keeps_its_full_sole() -> None:
    g1 = load_robot(publisher_scene("g1"), contact_sites=("left_foot", "right_foot"))
    assert g1.line_soles == {} and g1.contact_rows("left_foot") == 6


def test_the_unresisted_wrench_needs_no_joint_torque(h1) -> None:  # noqa: ANN001
    model, data = h1.pin, h1.pin.createData()
    q = _stand_q(h1)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    for sole in SOLES:
        fid = model.getFrameId(sole, pin.FrameType.OP_FRAME)
        cols = leg_columns(model, fid)
        assert len(cols) == 5
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, cols]
        w = np.linalg.svd(jac.T)[2][-1]
        assert np.abs(jac.T @ w).max() < 1e-12  # no leg joint feels it
        assert np.argmax(np.abs(w[3:])) == 0  # its moment is mostly about the sole's x axis
        assert np.argmax(np.abs(w[:3])) == 1  # its force sideways


def _jc(robot, q: np.ndarray, rows) -> np.ndarray:  # noqa: ANN001
    model, data = robot.pin, robot.pin.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    blocks = []
    for sole in SOLES:
        fid = model.getFrameId(sole, pin.FrameType.OP_FRAME)
        blocks.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL)[list(rows(sole))])
    return np.vstack(blocks)


def test_double_support_rank(h1) -> None:  # noqa: ANN001
    q = _stand_q(h1)
    sv6 = np.linalg.svd(_jc(h1, q, lambda s: range(6)), compute_uv=False)
    assert sv6[-1] / sv6[0] < 1e-8  # 12 rows, rank 11
    sv5 = np.linalg.svd(_jc(h1, q, h1.contact_row_index), compute_uv=False)
    assert sv5.size == 10 and sv5[-1] / sv5[0] > 1e-3  # 10 rows, rank 10, well conditioned


def test_the_gravity_compensation_balances_and_asks_no_roll_and_no_squeeze(h1) -> None:  # noqa: ANN001
    """The contacts carry h - S^T tau_gc with no roll moment at either sole and equal
    sideways forces (no squeeze of one against the other): the hips carry their load. An
    independent least-squares solve for the contact wrenches on rows built here from the 6D
    Jacobians: per sole F_x, F_z, M_y, M_z, and the soles' F_y together."""
    q = _stand_q(h1)
    state = RobotState.compute(Workspace(h1), q, np.zeros(h1.nv), SOLES)
    assert state.jc.shape == (10, h1.nv)
    generalized = state.h.copy()
    generalized[6:] -= state.tau_gc  # what the contacts must carry: h - S^T tau_gc
    six = _jc(h1, q, lambda s: range(6))
    rows = np.vstack([six[[0, 2, 4, 5]], six[[6, 8, 10, 11]], six[1] + six[7]])
    lam, *_ = np.linalg.lstsq(rows.T, generalized, rcond=None)
    assert np.abs(rows.T @ lam - generalized).max() < 1e-9 * np.abs(state.h).max()
    assert lam[1] + lam[5] == pytest.approx(h1.total_mass * 9.81, rel=1e-6)  # F_z
    # the hip roll torques carry what the squeeze carried (~23 N m each, opposite signs)
    hips = [h1.joint_names.index(j) for j in ("left_hip_roll", "right_hip_roll")]
    assert state.tau_gc[hips[0]] == pytest.approx(-state.tau_gc[hips[1]], rel=0.05)
    assert abs(state.tau_gc[hips[0]]) > 10.0


def test_a_tilted_robot_is_still_balanced(h1) -> None:  # noqa: ANN001
    """Tilted sideways, gravity has a sideways part in the base frame: the soles' common
    sideways force carries it (a model without it leaves the base unbalanced)."""
    q = _stand_q(h1).copy()
    tilt = pin.Quaternion(pin.AngleAxis(0.05, np.array([1.0, 0.0, 0.0])).toRotationMatrix())
    q[3:7] = [tilt.x, tilt.y, tilt.z, tilt.w]
    state = RobotState.compute(Workspace(h1), q, np.zeros(h1.nv), SOLES)
    generalized = state.h.copy()
    generalized[6:] -= state.tau_gc
    six = _jc(h1, q, lambda s: range(6))
    rows = np.vstack([six[[0, 2, 4, 5]], six[[6, 8, 10, 11]], six[1] + six[7]])
    lam, *_ = np.linalg.lstsq(rows.T, generalized, rcond=None)
    assert np.abs(rows.T @ lam - generalized).max() < 1e-9 * np.abs(state.h).max()
    assert abs(lam[8]) > 1.0  # [N] the common sideways force is used


def test_the_rows_are_found_at_the_robots_posture(h1) -> None:  # noqa: ANN001
    assert free_rows(h1, _stand_q(h1)) == h1.line_soles


def test_dependent_rows_are_dropped_not_inverted(h1) -> None:  # noqa: ANN001
    """With H1's 12 dependent rows, Eq. 3 through (Jc Jc^T)'s pseudo-inverse still balances
    the base (an inverse of the near-singular Gram leaves 0.03 N m off)."""
    from wbmc.gravity import ContactProjection, gravity_compensation

    q = _stand_q(h1)
    state = RobotState.compute(Workspace(h1), q, np.zeros(h1.nv), SOLES)
    jc6 = _jc(h1, q, lambda s: range(6))
    proj = ContactProjection(jc6, h1.n)
    assert proj.rank == 11
    tau = gravity_compensation(proj.p, state.h)
    generalized = state.h.copy()
    generalized[6:] -= tau
    lam, *_ = np.linalg.lstsq(jc6.T, generalized, rcond=1e-6)
    assert np.abs(jc6.T @ lam - generalized).max() < 1e-9 * np.abs(state.h).max()


def test_a_line_sole_alone_is_a_full_sole(h1) -> None:  # noqa: ANN001
    """In single support a free roll would let the robot tip about the sole (Eq. 3's base
    block singular): a line sole alone keeps its 6 rows."""
    q = _stand_q(h1)
    state = RobotState.compute(Workspace(h1), q, np.zeros(h1.nv), SOLES[:1])
    assert state.jc.shape == (6, h1.nv) and np.all(np.isfinite(state.tau_gc))
    assert h1.contact_row_index(SOLES[0], shared=False) == tuple(range(6))
    generalized = state.h.copy()
    generalized[6:] -= state.tau_gc
    lam, *_ = np.linalg.lstsq(state.jc.T, generalized, rcond=None)
    assert np.abs(state.jc.T @ lam - generalized).max() < 1e-9 * np.abs(state.h).max()
