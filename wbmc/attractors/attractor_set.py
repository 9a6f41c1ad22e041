"""The attractors of one controller, and the questions the core asks of them.

Eq. 1 sums over a set of attractors. The controller, the compiled tick and the tools ask
that set, never a particular attractor class: which attractors release supports (a swing
foot) or limit the total (its stance sole), the steps the set may take, the joint
thresholds it guards. An attractor that
works with another binds to it itself (:meth:`Attractor.bind`, e.g. MinEff to its JLim) when a
set is made of them.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np

from wbmc.attractors.base import Attractor

if TYPE_CHECKING:
    from wbmc.state import RobotState
    from wbmc.stepping.steps import StepLimits


def overrides(a: Attractor, hook: str) -> bool:
    """Whether ``a``'s class overrides :class:`Attractor`'s ``hook`` (a method's default)."""
    return getattr(type(a), hook) is not getattr(Attractor, hook)


class AttractorSet(Sequence[Attractor]):
    """An ordered, fixed set of attractors (a new set for a new list): made once, bound once.

    Attributes:
        members: the attractors, in the order of Eq. 1's sum (and of the torque rows).
        releasing: those whose class releases supports (:meth:`Attractor.released_sites`).
        limiting: those whose class limits the total (:meth:`Attractor.limit_total`).
    """

    def __init__(self, attractors: Iterable[Attractor] = ()) -> None:
        self.members: tuple[Attractor, ...] = tuple(attractors)
        for a in self.members:
            a.bind(self.members)
        self.releasing = tuple(a for a in self.members if overrides(a, "released_sites"))
        self.limiting = tuple(a for a in self.members if overrides(a, "limit_total"))

    # --- a sequence of attractors -------------------------------------------------------
    def __getitem__(self, i):  # type: ignore[override]
        return self.members[i]

    def __len__(self) -> int:
        return len(self.members)

    def __iter__(self) -> Iterator[Attractor]:
        return iter(self.members)

    # --- what the core asks ---------------------------------------------------------------
    def active(self, attractors: Iterable[Attractor]) -> Iterator[Attractor]:
        """Those of ``attractors`` that are on (enabled, weight not 0)."""
        return (a for a in attractors if a.enabled and a.weight != 0.0)

    def released_sites(self) -> tuple[str, ...]:
        """The support sites the attractors that are on release (a swing foot's)."""
        out: tuple[str, ...] = ()
        for a in self.active(self.releasing):
            out += a.released_sites()
        return out

    def step_limits(self) -> StepLimits | None:
        """Where the set's steps may land: the first member that takes steps (None: none)."""
        for a in self.members:
            limits = a.step_limits()
            if limits is not None:
                return limits
        return None

    def steps_taken(self) -> int:
        """The steps the members completed since the last reset."""
        return sum(a.steps_taken for a in self.members)

    def set_stepping(self, on: bool) -> bool:
        """Switch the members that release supports (stepping) on or off; whether there is
        one."""
        for a in self.releasing:
            a.enabled = on
        return bool(self.releasing)

    def joint_thresholds(self, state: RobotState) -> tuple[np.ndarray, np.ndarray] | None:
        """The (lower, upper) joint angles [rad] the first enabled member that guards joints
        keeps them within (None: no member guards any)."""
        for a in self.members:
            if a.enabled:
                found = a.joint_thresholds(state)
                if found is not None:
                    return found
        return None


def as_set(attractors: Iterable[Attractor]) -> AttractorSet:
    """``attractors`` as a set (itself when it is one; else a new set, bound)."""
    return attractors if isinstance(attractors, AttractorSet) else AttractorSet(attractors)
