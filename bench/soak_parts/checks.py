"""The end-of-run check: what the shared GUI shows against what the simulation uses."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from wbmc.app.playground import Playground

from .settings import WEIGHT_LOG10_RANGE


def gui_mismatches(app: Playground) -> list[str]:
    """Where the (shared) GUI shows something other than what the simulation uses."""
    lo, hi = WEIGHT_LOG10_RANGE

    def read(sim: Any) -> dict[str, dict[str, Any]]:
        out = {}
        for a in sim.attractors:
            fields = {f: getattr(a, f) for (n, f) in app.gui.params if n == a.name}
            fields = {f: v.copy() if isinstance(v, np.ndarray) else v for f, v in fields.items()}
            target = getattr(a, "target", None)
            out[a.name] = {
                "enabled": bool(a.enabled),
                "weight": float(a.weight),
                "target": None if target is None else np.array(target, dtype=float),
                **fields,
            }
        return out

    sim_values = app.loop.submit(read, wait=True)
    assert isinstance(sim_values, dict)
    problems = []
    if app.gui.scene.value != app.scene_path.stem:
        problems.append(f"scene dropdown {app.gui.scene.value!r}, scene {app.scene_path.stem!r}")
    for name, values in sim_values.items():
        if name in app.gui.enabled and bool(app.gui.enabled[name].value) != values["enabled"]:
            problems.append(f"{name}.enabled: GUI {app.gui.enabled[name].value}, sim {values}")
        if name in app.gui.weight:
            shown = float(app.gui.weight[name].value)
            w = values["weight"]
            used = math.log10(w) if w > 0 and math.isfinite(w) else lo
            if not (abs(shown - used) < 1e-6 or abs(shown - float(np.clip(used, lo, hi))) < 1e-6):
                problems.append(f"{name}.weight: GUI log10 {shown}, sim weight {w}")
        for (n, f), h in app.gui.params.items():
            if n != name:
                continue
            shown, used = h.value, values[f]
            if isinstance(shown, tuple):
                ok = np.allclose(np.array(shown, dtype=float), used, atol=1e-9)
            elif isinstance(shown, float):
                clipped = float(np.clip(used, float(h.min), float(h.max)))
                ok = abs(shown - used) < 1e-9 or abs(shown - clipped) < 1e-9
            else:
                ok = shown == used
            if not ok:
                problems.append(f"{name}.{f}: GUI {shown!r}, sim {used!r}")
    for name, gizmo in app.view("targets").handles.items():
        site = app.view("targets").sites[name]
        values = sim_values.get(name)
        pos = np.array(gizmo.position, dtype=float)
        if not np.all(np.isfinite(pos)):
            problems.append(f"gizmo {site} at {pos.tolist()} (not finite)")
        elif values is not None and values["enabled"] and values["target"] is not None:
            if not np.allclose(pos, values["target"], atol=1e-4):
                problems.append(f"gizmo {site} at {pos.tolist()}, target {values['target']}")
    return problems
