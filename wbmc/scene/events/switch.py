"""``switch``: an attractor on or off."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from wbmc.scene.events.base import EventContext, SceneEvent
from wbmc.scene.schema import FieldPath, name_of
from wbmc.validation import Flag

if TYPE_CHECKING:
    from wbmc.sim import Simulation


@dataclass(frozen=True)
class SwitchEvent(SceneEvent):
    """Turns an attractor on or off."""

    type: ClassVar[str] = "switch"
    keys: ClassVar[tuple[str, ...]] = ("attractor", "enabled")
    order: ClassVar[float] = 5
    attractor: str
    enabled: bool

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> SwitchEvent:
        c = ec.ctx
        names = ec.attractor_names
        return cls(
            t=t,
            attractor=name_of(c, (*path, "attractor"), table["attractor"], names, "attractor"),
            enabled=c.check(Flag(), (*path, "enabled"), table["enabled"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.attractor(self.attractor).update(enabled=self.enabled)

    @property
    def label(self) -> str:
        return f"{self.attractor} {'on' if self.enabled else 'off'}"
