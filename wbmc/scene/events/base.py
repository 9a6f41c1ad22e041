"""The scene event interface and its registry.

A scene event is one frozen dataclass in one file of ``wbmc/scene/events/``::

    from dataclasses import dataclass
    from typing import ClassVar

    from wbmc.scene.events.base import SceneEvent
    from wbmc.scene.schema import name_of

    @dataclass(frozen=True)
    class Beep(SceneEvent):
        \"\"\"Sets an attractor's weight to 0 for a moment (an example).\"\"\"

        type: ClassVar[str] = "beep"
        keys: ClassVar[tuple[str, ...]] = ("attractor",)
        attractor: str

        @classmethod
        def parse(cls, ec, path, t, table):
            names = ec.attractor_names
            return cls(t=t, attractor=name_of(ec.ctx, (*path, "attractor"), table["attractor"],
                                              names, "attractor"))

        def apply(self, sim):
            sim.attractor(self.attractor).update(weight=0.0)

Defining the class registers it under ``type`` (:func:`event_types`); the package imports
every module of its folder, so a new file is all it takes: the loader reads ``[[events]]``
tables of that ``type`` with ``t`` and the class's ``keys``, and the simulation runs
:meth:`SceneEvent.apply` when its sim time reaches ``t``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from wbmc.scene.schema import Ctx, FieldPath

if TYPE_CHECKING:
    from wbmc.sim import Simulation

EVENT_TYPES: dict[str, type[SceneEvent]] = {}  # the registry: type -> class


@dataclass(frozen=True)
class EventContext:
    """What an event is checked against: the file, the end-effector sites, the attractors."""

    ctx: Ctx
    ee_sites: Sequence[str]
    attractor_names: Sequence[str]


@dataclass(frozen=True)
class SceneEvent:
    """Something that happens at sim time ``t`` [s].

    Class attributes:
        type: the registry key and the ``type`` of its ``[[events]]`` tables.
        keys: the table's keys besides ``type`` and ``t`` (all required).
        order: where it comes in lists (the loader's "allowed" text, the docs).
    """

    type: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()
    order: ClassVar[float] = 100.0
    t: float

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("type")
        if not kind:
            return  # an intermediate base class: not registered
        old = EVENT_TYPES.get(kind)
        if old is not None and old.__qualname__ != cls.__qualname__:
            raise TypeError(f"event type {kind!r} is already {old.__module__}.{old.__name__}")
        EVENT_TYPES[kind] = cls

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> SceneEvent:
        """The event from its validated-keys table (every key of ``keys`` present)."""
        raise NotImplementedError

    def apply(self, sim: Simulation) -> None:
        """What the event does to the simulation (in the loop thread)."""

    @property
    def label(self) -> str:
        return self.type


def event_types() -> dict[str, type[SceneEvent]]:
    """Every registered event class by ``type``, in ``order`` (then type)."""
    ordered = sorted(EVENT_TYPES.values(), key=lambda c: (c.order, c.type))
    return {c.type: c for c in ordered}


@contextmanager
def registered(*classes: type[SceneEvent]) -> Iterator[None]:
    """Keep event classes registered only inside the block (for tests and notebooks): the
    registry is restored on exit (a class defined inside the block is forgotten too)."""
    saved = dict(EVENT_TYPES)
    try:
        for cls in classes:
            EVENT_TYPES[cls.type] = cls
        yield
    finally:
        EVENT_TYPES.clear()
        EVENT_TYPES.update(saved)
