"""``set_weight``: a new weight for an attractor."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from wbmc.attractors import Attractor
from wbmc.scene.events.base import EventContext, SceneEvent
from wbmc.scene.schema import FieldPath, name_of

if TYPE_CHECKING:
    from wbmc.sim import Simulation


@dataclass(frozen=True)
class SetWeightEvent(SceneEvent):
    """Sets an attractor's weight (its name: a kind, e.g. ``min_eff``, or ``ee_<site>``)."""

    type: ClassVar[str] = "set_weight"
    keys: ClassVar[tuple[str, ...]] = ("attractor", "weight")
    order: ClassVar[float] = 4
    attractor: str
    weight: float

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> SetWeightEvent:
        c = ec.ctx
        names = ec.attractor_names
        rule = {p.name: p.rule for p in Attractor.params()}["weight"]  # every attractor's
        return cls(
            t=t,
            attractor=name_of(c, (*path, "attractor"), table["attractor"], names, "attractor"),
            weight=c.check(rule, (*path, "weight"), table["weight"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.attractor(self.attractor).update(weight=self.weight)

    @property
    def label(self) -> str:
        return f"{self.attractor} weight {self.weight}"
