"""The attractors of the paper, each one module behind :class:`Attractor`.

Every module of this package is imported here, so each attractor class registers itself
(:func:`attractor_classes`) and is exported by its class name: a new attractor is one new file,
nothing else edited.
"""

from __future__ import annotations

import importlib
import pkgutil

from wbmc.attractors.base import (
    Attractor,
    Param,
    attractor_class,
    attractor_classes,
    color_of,
    kinds,
    label_of,
    param,
    registered,
    runtime,
    site_attractor_name,
    site_class,
)

for _module in pkgutil.iter_modules(__path__):
    if _module.name != "base":
        importlib.import_module(f"{__name__}.{_module.name}")

from wbmc.attractors.attractor_set import AttractorSet  # noqa: E402 (after the classes)

for _cls in attractor_classes():
    if _cls.__module__.startswith(f"{__name__}."):
        globals()[_cls.__name__] = _cls

__all__ = [  # noqa: PLE0604 - the attractor classes are added from the registry
    "Attractor",
    "AttractorSet",
    "Param",
    "attractor_class",
    "attractor_classes",
    "color_of",
    "kinds",
    "label_of",
    "param",
    "registered",
    "runtime",
    "site_attractor_name",
    "site_class",
    *(c.__name__ for c in attractor_classes() if c.__module__.startswith(f"{__name__}.")),
]
