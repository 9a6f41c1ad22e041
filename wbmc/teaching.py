"""What the teaching views show that the tick itself does not keep: an attractor's generalized
force ``f`` beside the joint torque it becomes (Eqs. 1-3), and each attractor's share of the
torque.

Each attractor asks for a generalized force ``f`` (nv: 6 base components, then one per joint);
the robot can only apply joint torques, consistent with its contacts, so the controller applies
``P f`` (Eq. 3's contact-consistent projection; Eq. 16's form for every attractor). The view
puts ``w S f`` (the joint part of the weighted request) beside ``w tau_k`` (what the joints get):
their difference, and the base part ``w f_base`` (no actuator there), is what the projection
changes.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from wbmc.attractors import Attractor


@dataclass(frozen=True)
class ProjectionView:
    """One attractor's weighted request and what it becomes, one tick (copies).

    Attributes:
        name: the attractor.
        f_joints: ``w S f`` (n) [N m]: the joint part of the weighted generalized force.
        f_base: ``w f_base`` (6) [N, N m]: the base part (linear, angular), which no actuator
            applies.
        tau: ``w tau_k`` (n) [N m]: the weighted joint torque the controller applies (``w P f``;
            with the attractor's own bounds, e.g. MinEff's ``tau_max``).
        time: sim time [s].
    """

    name: str
    f_joints: np.ndarray
    f_base: np.ndarray
    tau: np.ndarray
    time: float

    @property
    def removed(self) -> np.ndarray:
        """``w (S f - tau_k)`` (n) [N m]: what the projection changed at each joint."""
        return self.f_joints - self.tau


def projection_view(
    state: object, attractor: Attractor, tau_weighted: np.ndarray, time: float = 0.0
) -> ProjectionView:
    """The :class:`ProjectionView` of ``attractor`` at ``state`` (a RobotState, or a compiled
    tick's state: its Python RobotState is computed). ``tau_weighted`` is the tick's weighted
    torque of the attractor (what the controller applied). The generalized force is computed on
    a copy of the attractor, so its memory between ticks (a touchdown pose, a cache) is left as
    the tick left it."""
    full = state.full() if hasattr(state, "full") else state
    probe = copy.deepcopy(attractor)
    f = np.asarray(probe.generalized_force(full), dtype=float)
    w = float(attractor.weight) if attractor.enabled else 0.0
    nb = f.shape[0] - np.asarray(tau_weighted).shape[0]
    return ProjectionView(
        name=attractor.name,
        f_joints=w * f[nb:],
        f_base=w * f[:nb],
        tau=np.array(tau_weighted, dtype=float),
        time=float(time),
    )


def torque_shares(tau_by_name: Mapping[str, np.ndarray], names: Sequence[str]) -> np.ndarray:
    """Each attractor's share of the attractors' torque right now: ``|w_k tau_k| / sum_j |w_j
    tau_j|`` (Euclidean norms over the joints); zeros when no attractor acts."""
    norms = np.array([float(np.linalg.norm(tau_by_name[n])) for n in names])
    total = float(norms.sum())
    return norms / total if total > 0.0 else np.zeros(len(names))


CANCEL_MIN_NM = 0.5  # [N m] a cancellation the board shows: opposed by more than this at a joint


def torque_cancellations(
    tau_by_name: Mapping[str, np.ndarray], names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """How much of each attractor's torque the others cancel right now: (fraction of
    ``sum_i |w_k tau_k,i|`` cancelled, largest cancelled torque at one joint [N m]).

    At joint i, the attractors pushing one way sum to ``P_i``, the others to ``N_i``;
    ``min(P_i, N_i)`` of each side is cancelled, shared within a side in proportion to each
    attractor's torque (a sole attractor, or all pushing one way: nothing cancelled). MinEff
    -3.2 N m against JLim +3.2 N m at a knee: both fully cancelled there."""
    tau = np.array([np.asarray(tau_by_name[n], dtype=float) for n in names]).reshape(len(names), -1)
    pos, neg = np.maximum(tau, 0.0), np.maximum(-tau, 0.0)
    side_pos, side_neg = pos.sum(axis=0), neg.sum(axis=0)
    cancelled = np.minimum(side_pos, side_neg)
    with np.errstate(divide="ignore", invalid="ignore"):
        part = np.where(side_pos > 0, pos * cancelled / side_pos, 0.0) + np.where(
            side_neg > 0, neg * cancelled / side_neg, 0.0
        )
    total = np.abs(tau).sum(axis=1)
    fraction = np.divide(part.sum(axis=1), total, out=np.zeros(len(names)), where=total > 0)
    peak = part.max(axis=1) if tau.shape[1] else np.zeros(len(names))
    return fraction, peak


__all__ = [
    "CANCEL_MIN_NM",
    "ProjectionView",
    "projection_view",
    "torque_cancellations",
    "torque_shares",
]
