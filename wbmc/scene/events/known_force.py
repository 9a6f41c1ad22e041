"""``known_force``: an external force at a site that the controller knows (Eq. 4)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from wbmc.scene.events import bounded_force
from wbmc.scene.events.base import EventContext, SceneEvent
from wbmc.scene.schema import FieldPath, name_of
from wbmc.validation import Number

if TYPE_CHECKING:
    from wbmc.sim import Simulation

DURATION = Number(0.0, lo_open=True, unit="s")


@dataclass(frozen=True)
class KnownForceEvent(SceneEvent):
    """A constant external force at a site, world frame, from ``t`` for ``duration``, that the
    controller knows: the gravity compensation compensates it and MinEff's effort counts it
    (the paper's "gravity (plus external forces) compensation", Eq. 4; Fig. 3b)."""

    type: ClassVar[str] = "known_force"
    keys: ClassVar[tuple[str, ...]] = ("site", "force", "duration")
    order: ClassVar[float] = 2
    site: str
    force: tuple[float, float, float]  # [N], world
    duration: float  # [s]

    @property
    def end(self) -> float:
        return self.t + self.duration

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> KnownForceEvent:
        c = ec.ctx
        force = bounded_force(c, (*path, "force"), table["force"])
        sites = tuple(s for s in c.info.sites if s not in c.info.contacts)
        return cls(
            t=t,
            site=name_of(c, (*path, "site"), table["site"], sites, "site"),
            force=force,
            duration=c.check(DURATION, (*path, "duration"), table["duration"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.add_known_force(self.site, np.array(self.force), self.duration)

    @property
    def label(self) -> str:
        return f"known force at {self.site} {self.force} N for {self.duration} s"
