"""The playground page's views, one module each (see :mod:`wbmc.app.playground.views.base`).

Every module of this package is imported here, so each view class registers itself: a new view
is one new file in this folder, nothing else edited.
"""

from __future__ import annotations

import importlib
import pkgutil

from wbmc.app.playground.views.base import View, registered, view_classes

for _module in pkgutil.iter_modules(__path__):
    if _module.name != "base":
        importlib.import_module(f"{__name__}.{_module.name}")

__all__ = ["View", "registered", "view_classes"]
