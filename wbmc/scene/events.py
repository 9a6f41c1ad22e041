"""A scene's timed events: each type one class that parses its table and applies itself.

Every event is a frozen dataclass with ``t`` [s]; defining a subclass of :class:`SceneEvent`
with a ``type`` registers it (:data:`EVENT_TYPES`): its ``[[events]]`` tables have ``type``,
``t`` and the class's ``keys``, validated by :meth:`SceneEvent.parse`, and the simulation runs
:meth:`SceneEvent.apply` when its sim time reaches ``t``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from wbmc.scene.schema import (
    Bool,
    Ctx,
    FieldPath,
    Num,
    Vec3,
    joint_list,
    name_of,
)
from wbmc.sim import PUSH_MAX_DURATION_S, PUSH_MAX_FORCE_N

if TYPE_CHECKING:
    from wbmc.sim import Simulation

_WEIGHT = Num(0.0)
_DURATION = Num(0.0, lo_open=True, unit="s")
_PUSH_DURATION = Num(0.0, PUSH_MAX_DURATION_S, lo_open=True, unit="s")
_PUSH_COMPONENT = Num(-PUSH_MAX_FORCE_N, PUSH_MAX_FORCE_N, unit="N")

EVENT_TYPES: dict[str, type[SceneEvent]] = {}


@dataclass(frozen=True)
class EventContext:
    """What an event is checked against: the file, the end-effector sites, the attractors."""

    ctx: Ctx
    ee_sites: Sequence[str]
    attractor_names: Sequence[str]


@dataclass(frozen=True)
class SceneEvent:
    """Something that happens at sim time ``t`` [s]."""

    type: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()  # the table's keys besides type and t
    t: float

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("type"):
            EVENT_TYPES[cls.type] = cls

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> SceneEvent:
        """The event from its validated-keys table (every key of ``keys`` present)."""
        raise NotImplementedError

    def apply(self, sim: Simulation) -> None:
        """What the event does to the simulation (in the loop thread)."""

    @property
    def label(self) -> str:
        return self.type


def _bounded_force(c: Ctx, path: FieldPath, value: Any) -> tuple[float, float, float]:
    """A world force [N] of finite components and magnitude at most ``PUSH_MAX_FORCE_N``."""
    force = Vec3("N", _PUSH_COMPONENT).check(c, path, value)
    norm = float(np.linalg.norm(force))
    if norm > PUSH_MAX_FORCE_N:
        raise c.fail(
            path,
            f"must be at most {PUSH_MAX_FORCE_N:g} N in magnitude, got {norm:.4g} N",
            f"|force| <= {PUSH_MAX_FORCE_N:g} N",
        )
    return force


@dataclass(frozen=True)
class PushEvent(SceneEvent):
    """An external force on a body's CoM, world frame, from ``t`` for ``duration``."""

    type: ClassVar[str] = "push"
    keys: ClassVar[tuple[str, ...]] = ("body", "force", "duration")
    body: str
    force: tuple[float, float, float]  # [N], world
    duration: float  # [s]

    @property
    def end(self) -> float:
        return self.t + self.duration

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> PushEvent:
        c = ec.ctx
        force = _bounded_force(c, (*path, "force"), table["force"])
        return cls(
            t=t,
            body=name_of(c, (*path, "body"), table["body"], c.info.bodies, "body"),
            force=force,
            duration=_PUSH_DURATION.check(c, (*path, "duration"), table["duration"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.add_push(self.body, np.array(self.force), self.duration)

    @property
    def label(self) -> str:
        return f"push {self.body} {self.force} N for {self.duration} s"


@dataclass(frozen=True)
class KnownForceEvent(SceneEvent):
    """A constant external force at a site, world frame, from ``t`` for ``duration``, that the
    controller knows: the gravity compensation compensates it and MinEff's effort counts it
    (the paper's "gravity (plus external forces) compensation", Eq. 4; Fig. 3b)."""

    type: ClassVar[str] = "known_force"
    keys: ClassVar[tuple[str, ...]] = ("site", "force", "duration")
    site: str
    force: tuple[float, float, float]  # [N], world
    duration: float  # [s]

    @property
    def end(self) -> float:
        return self.t + self.duration

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> KnownForceEvent:
        c = ec.ctx
        force = _bounded_force(c, (*path, "force"), table["force"])
        sites = tuple(s for s in c.info.sites if s not in c.info.contacts)
        return cls(
            t=t,
            site=name_of(c, (*path, "site"), table["site"], sites, "site"),
            force=force,
            duration=_DURATION.check(c, (*path, "duration"), table["duration"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.add_known_force(self.site, np.array(self.force), self.duration)

    @property
    def label(self) -> str:
        return f"known force at {self.site} {self.force} N for {self.duration} s"


@dataclass(frozen=True)
class MoveTargetEvent(SceneEvent):
    """Sets the end effector on ``site`` to a new position target (world, [m])."""

    type: ClassVar[str] = "move_target"
    keys: ClassVar[tuple[str, ...]] = ("site", "target")
    site: str
    target: tuple[float, float, float]

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> MoveTargetEvent:
        c = ec.ctx
        return cls(
            t=t,
            site=name_of(c, (*path, "site"), table["site"], ec.ee_sites, "end-effector site"),
            target=Vec3("m").check(c, (*path, "target"), table["target"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.attractor(f"ee_{self.site}").target = np.array(self.target, dtype=float)

    @property
    def label(self) -> str:
        return f"move {self.site} target to {self.target}"


@dataclass(frozen=True)
class SetWeightEvent(SceneEvent):
    """Sets an attractor's weight (its name: ``min_eff`` ... ``jlim``, ``ee_<site>``)."""

    type: ClassVar[str] = "set_weight"
    keys: ClassVar[tuple[str, ...]] = ("attractor", "weight")
    attractor: str
    weight: float

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> SetWeightEvent:
        c = ec.ctx
        names = ec.attractor_names
        return cls(
            t=t,
            attractor=name_of(c, (*path, "attractor"), table["attractor"], names, "attractor"),
            weight=_WEIGHT.check(c, (*path, "weight"), table["weight"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.attractor(self.attractor).weight = float(self.weight)

    @property
    def label(self) -> str:
        return f"{self.attractor} weight {self.weight}"


@dataclass(frozen=True)
class SwitchEvent(SceneEvent):
    """Turns an attractor on or off."""

    type: ClassVar[str] = "switch"
    keys: ClassVar[tuple[str, ...]] = ("attractor", "enabled")
    attractor: str
    enabled: bool

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> SwitchEvent:
        c = ec.ctx
        names = ec.attractor_names
        return cls(
            t=t,
            attractor=name_of(c, (*path, "attractor"), table["attractor"], names, "attractor"),
            enabled=Bool().check(c, (*path, "enabled"), table["enabled"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.attractor(self.attractor).enabled = bool(self.enabled)

    @property
    def label(self) -> str:
        return f"{self.attractor} {'on' if self.enabled else 'off'}"


@dataclass(frozen=True)
class StartWbmcEvent(SceneEvent):
    """The WBMC takes over ``wbmc_joints``; folded into :attr:`Scene.wbmc_start` by the loader
    (applying it does nothing more)."""

    type: ClassVar[str] = "start_wbmc"

    @classmethod
    def parse(cls, ec: EventContext, path: FieldPath, t: float, table: dict) -> StartWbmcEvent:
        return cls(t=t)


@dataclass(frozen=True)
class HoldEvent(SceneEvent):
    """Holds ``joints`` at their angle at ``t`` with the joint PD for ``duration``, then
    releases them to whatever drove them before (the WBMC if they are WBMC joints)."""

    type: ClassVar[str] = "hold"
    keys: ClassVar[tuple[str, ...]] = ("joints", "duration")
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
            duration=_DURATION.check(c, (*path, "duration"), table["duration"]),
        )

    def apply(self, sim: Simulation) -> None:
        sim.hold_joints(self.joints, self.duration)

    @property
    def label(self) -> str:
        return f"hold {', '.join(self.joints)} for {self.duration} s"
