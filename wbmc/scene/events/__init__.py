"""A scene's timed events, each type one module behind :class:`SceneEvent`.

Every module of this package is imported here, so each event class registers itself
(:func:`event_types`) and is exported by its class name: a new event type is one new file,
nothing else edited (see :mod:`wbmc.scene.events.base`). The push bound the ``push`` and
``known_force`` events share lives here (:func:`bounded_force`).
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any

import numpy as np

from wbmc.scene.events.base import (
    EVENT_TYPES,
    EventContext,
    SceneEvent,
    event_types,
    registered,
)
from wbmc.scene.schema import Ctx, FieldPath
from wbmc.sim import PUSH_MAX_FORCE_N
from wbmc.validation import Number, Vector

_PUSH_COMPONENT = Number(-PUSH_MAX_FORCE_N, PUSH_MAX_FORCE_N, unit="N")


def bounded_force(c: Ctx, path: FieldPath, value: Any) -> tuple[float, float, float]:
    """A world force [N] of finite components and magnitude at most ``PUSH_MAX_FORCE_N``."""
    force = c.check(Vector.of(_PUSH_COMPONENT), path, value)
    norm = float(np.linalg.norm(force))
    if norm > PUSH_MAX_FORCE_N:
        raise c.fail(
            path,
            f"must be at most {PUSH_MAX_FORCE_N:g} N in magnitude, got {norm:.4g} N",
            f"|force| <= {PUSH_MAX_FORCE_N:g} N",
        )
    return force


for _module in pkgutil.iter_modules(__path__):
    if _module.name != "base":
        importlib.import_module(f"{__name__}.{_module.name}")

for _cls in event_types().values():
    if _cls.__module__.startswith(f"{__name__}."):
        globals()[_cls.__name__] = _cls

__all__ = [  # noqa: PLE0604 - the event classes are added from the registry
    "EVENT_TYPES",
    "EventContext",
    "SceneEvent",
    "bounded_force",
    "event_types",
    "registered",
    *(c.__name__ for c in event_types().values() if c.__module__.startswith(f"{__name__}.")),
]
