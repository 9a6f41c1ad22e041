"""``push``: an external force on a body's CoM, unknown to the controller."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from wbmc.scene.events import bounded_force
from wbmc.scene.events.base import EventContext, SceneEvent
from wbmc.scene.schema import FieldPath, name_of
from wbmc.sim import PUSH_MAX_DURATION_S
from wbmc.validation import Number

if TYPE_CHECKING:
    from wbmc.sim import Simulation

PUSH_DURATION = Number(0.0, PUSH_MAX_DURATION_S, lo_open=True, unit="s")


@dataclass(frozen=True)
class PushEvent(SceneEvent):
    """An external force on a body's CoM, world frame, from ``t`` for ``duration``."""

    type: ClassVar[str] = "push"
    keys: ClassVar[tuple[str, ...]] = ("body", "force", "duration")
    order: ClassVar[float] = 1
    body: str
    force: tuple[float, float, float]  # [N], world
    duration: float  # [s]

    @property
    def end(self) -> float:
        return self.t + self.duration

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> PushEvent:
        c = ec.ctx
        force = bounded_force(c, (*path, "force"), table["force"])
        return cls(
            t=t,
            body=name_of(c, (*path, "body"), table["body"], c.info.bodies, "body"),
            force=force,
            duration=c.check(PUSH_DURATION, (*path, "duration"), table["duration"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.add_push(self.body, np.array(self.force), self.duration)

    @property
    def label(self) -> str:
        return f"push {self.body} {self.force} N for {self.duration} s"
