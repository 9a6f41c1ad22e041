"""``start_wbmc``: the WBMC takes over its joints from the joint PD."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from wbmc.scene.events.base import EventContext, SceneEvent
from wbmc.scene.schema import FieldPath


@dataclass(frozen=True)
class StartWbmcEvent(SceneEvent):
    """The WBMC takes over ``wbmc_joints``; folded into :attr:`Scene.wbmc_start` by the loader
    (applying it does nothing more)."""

    type: ClassVar[str] = "start_wbmc"
    order: ClassVar[float] = 6

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> StartWbmcEvent:
        return cls(t=t)
