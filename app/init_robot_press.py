"""``wbmc init``'s choice of FootLanding's ``press`` on a robot that stands on full soles.

After a push that lifts a foot, MinEff's gradient (a lifted leg costs it nothing to follow) can
hold the foot a centimetre or two over the floor against FootLanding's spring, and the robot
ends on one leg. ``press`` puts the lifted sole's target that far below where it stood. It
helps some robots and harms others (0.1 s torso pushes, feet in place, the weakest of 8
directions as a fraction of its capture limit): G1 0.54 -> 0.84 with :data:`PRESS_FRACTION` of
its leg, H1 (line soles) 0.53 -> 0.35-0.38, Go2 (point feet) 0.70 -> 0.40-0.57. So on full
soles (:func:`press_to_try`) ``wbmc init`` measures the scene with it too and keeps it only if
the robot still stands and its weakest push is stronger (:func:`choose_press`).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

PRESS_FRACTION = 0.09  # the press tried, x the leg length (COMAN's `stand`: 0.04 m of 0.44 m)
_TABLE = "[attractors.foot_land]"


def press_to_try(found: Any) -> float | None:  # noqa: ANN401 - a wbmc.bringup.InitScene
    """The press [m] worth measuring on this robot: :data:`PRESS_FRACTION` of its leg length
    when every support is a full sole (not a point foot, not a line sole); else None."""
    line_soles = set(found.robot.line_soles)
    supports = found.supports
    if not supports or any(s.kind != "sole" or s.name in line_soles for s in supports):
        return None
    return PRESS_FRACTION * float(found.size.leg_length_m)


def with_press(scene_text: str, press_m: float) -> str:
    """The scene text with ``press = press_m`` in its FootLanding table (a value already there
    replaced). Raises ValueError when the scene has no FootLanding table."""
    if not (press_m >= 0.0):
        raise ValueError(f"press: must be a number >= 0 [m], got {press_m!r}")
    lines = scene_text.splitlines()
    try:
        head = next(i for i, line in enumerate(lines) if line.split("#")[0].strip() == _TABLE)
    except StopIteration:
        raise ValueError(f"the scene has no {_TABLE} table") from None
    end = next(
        (i for i in range(head + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines)
    )
    body = [i for i in range(head + 1, end) if re.match(r"\s*press\s*=", lines[i])]
    line = f"press = {press_m:.4g}  # [m] a lifted sole's target below where it stood (measured)"
    if body:
        lines[body[0]] = line
    else:
        last = max((i for i in range(head + 1, end) if "=" in lines[i]), default=head)
        lines.insert(last + 1, line)
    return "\n".join(lines) + ("\n" if scene_text.endswith("\n") else "")


def choose_press(
    found: Any,  # noqa: ANN401 - a wbmc.bringup.InitScene
    path: Path,
    before: dict[str, Any],
) -> dict[str, Any] | None:
    """Measure the scene with :func:`press_to_try`'s press (as the init scene is,
    :func:`wbmc.app.init_robot.measure`); if the robot stands and its weakest push fraction is
    higher than ``before``'s, write it to ``path`` (``found.text`` too). Returns ``{"press_m",
    "kept", "push_fraction_min": [before, with it], "figures"}``, or None when no press is tried
    (not full soles, or the scene did not stand)."""
    from wbmc.app.init_robot import measure, min_fraction

    press = press_to_try(found)
    if press is None or not before.get("stands"):
        return None
    text = with_press(found.text, press)
    figures = measure(text, found.hands)
    weakest = (min_fraction(before), min_fraction(figures))
    kept = bool(figures.get("stands")) and weakest[1] > weakest[0]
    if kept:
        found.text = text
        found.write(path)
    return {"press_m": press, "kept": kept, "push_fraction_min": list(weakest), "figures": figures}


__all__ = ["PRESS_FRACTION", "choose_press", "press_to_try", "with_press"]
