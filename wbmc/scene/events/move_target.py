"""``move_target``: a new position target for an end effector."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from wbmc.attractors import site_attractor_name, site_class
from wbmc.scene.events.base import EventContext, SceneEvent
from wbmc.scene.schema import FieldPath, name_of

if TYPE_CHECKING:
    from wbmc.sim import Simulation


@dataclass(frozen=True)
class MoveTargetEvent(SceneEvent):
    """Sets the end effector on ``site`` to a new position target (world, [m])."""

    type: ClassVar[str] = "move_target"
    keys: ClassVar[tuple[str, ...]] = ("site", "target")
    order: ClassVar[float] = 3
    site: str
    target: tuple[float, float, float]

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> MoveTargetEvent:
        c = ec.ctx
        rule = {p.name: p.rule for p in site_class().params()}["target"]
        return cls(
            t=t,
            site=name_of(c, (*path, "site"), table["site"], ec.ee_sites, "end-effector site"),
            target=c.check(rule, (*path, "target"), table["target"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.attractor(site_attractor_name(self.site)).update(target=self.target)

    @property
    def label(self) -> str:
        return f"move {self.site} target to {self.target}"
