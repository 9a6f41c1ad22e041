"""``hold``: joints held by the joint PD for a while."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from wbmc.scene.events.base import EventContext, SceneEvent
from wbmc.scene.schema import FieldPath, joint_list
from wbmc.validation import Number

if TYPE_CHECKING:
    from wbmc.sim import Simulation

DURATION = Number(0.0, lo_open=True, unit="s")


@dataclass(frozen=True)
class HoldEvent(SceneEvent):
    """Holds ``joints`` at their angle at ``t`` with the joint PD for ``duration``, then
    releases them to whatever drove them before (the WBMC if they are WBMC joints)."""

    type: ClassVar[str] = "hold"
    keys: ClassVar[tuple[str, ...]] = ("joints", "duration")
    order: ClassVar[float] = 7
    joints: tuple[str, ...]
    duration: float

    @property
    def end(self) -> float:
        return self.t + self.duration

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> HoldEvent:
        c = ec.ctx
        return cls(
            t=t,
            joints=joint_list(c, (*path, "joints"), table["joints"]),
            duration=c.check(DURATION, (*path, "duration"), table["duration"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.hold_joints(self.joints, self.duration)

    @property
    def label(self) -> str:
        return f"hold {', '.join(self.joints)} for {self.duration} s"
