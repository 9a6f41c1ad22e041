"""A running simulation's current settings written as a scene file (:func:`scene_text`).

The text is the format :mod:`wbmc.scene.loader` reads, and reads back into the same
attractors with the same values: every attractor's weight, enabled flag and parameters
(floats written with ``repr``, so they round-trip exactly), the end effectors with their
current targets, the scene-level fields, and the base scene's timed events. Each parameter's
line says its unit (from the attractor class's :class:`~wbmc.attractors.Param` metadata), e.g.
``k_spring = 200.0        # [N/m]``. A small TOML emitter of its own (basic strings escaped,
arrays, inline tables) keeps the project free of a TOML-writing dependency. This module
imports neither viser nor rerun.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from wbmc.attractors import Attractor, Param, kinds
from wbmc.controller import HoldGains
from wbmc.model import DEFAULT_EFFORT_LIMIT, REPO_ROOT
from wbmc.scene.events import SceneEvent

if TYPE_CHECKING:
    from wbmc.scene.loader import Scene
    from wbmc.sim import Simulation

COMMENT_COLUMN = 24  # where a line's "# [unit]" comment starts (the shipped scenes' style)
DEFAULT_DURATION_S = 30.0  # the stand scene's, for a simulation built without a scene

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f"}
_ESCAPES["\r"] = "\\r"


# --------------------------------------------------------------------------------------
# A small TOML emitter
# --------------------------------------------------------------------------------------


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string: quotes, backslashes and control characters escaped
    (``\\n``, ``\\u001b``, ...), any other Unicode kept as is. A lone surrogate (not a Unicode
    character, so not writable as UTF-8) becomes U+FFFD."""
    out = ['"']
    for ch in text:
        code = ord(ch)
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04x}")
        elif 0xD800 <= code <= 0xDFFF:
            out.append("\ufffd")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def toml_key(key: str) -> str:
    """A table or inline-table key: bare when it can be, else a quoted string."""
    return key if _BARE_KEY.match(key) else toml_string(key)


def toml_float(x: float, what: str = "value") -> str:
    """A finite float as TOML, exactly (``repr``: the shortest text that reads back the same
    double). Raises ``ValueError`` on inf or nan (the loader allows neither)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"{what}: cannot write the non-finite number {x!r} to a scene")
    text = repr(x)
    if "e" not in text and "." not in text:  # repr never gives this for a float, but be sure
        text += ".0"
    return text


def toml_value(value: Any, what: str = "value") -> str:
    """A TOML value from plain Python: bool, number, str, a sequence (array) or a mapping
    (inline table). ``what`` names the value in errors."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, (int, float, np.integer, np.floating)):
        return toml_float(float(value), what)
    if isinstance(value, Mapping):
        if not value:
            return "{}"
        items = (f"{toml_key(str(k))} = {toml_value(v, f'{what}.{k}')}" for k, v in value.items())
        return "{ " + ", ".join(items) + " }"
    if isinstance(value, (Sequence, np.ndarray)):
        return "[" + ", ".join(toml_value(v, f"{what}[{i}]") for i, v in enumerate(value)) + "]"
    raise ValueError(f"{what}: cannot write {type(value).__name__} {value!r} to a scene")


def comment_text(text: str) -> str:
    """``text`` made safe for a TOML comment: one line, no control characters."""
    out = []
    for ch in text:
        code = ord(ch)
        if (code < 0x20 and ch != "\t") or code == 0x7F or code in (0x2028, 0x2029):
            out.append(" ")
        elif 0xD800 <= code <= 0xDFFF:
            out.append("\ufffd")
        else:
            out.append(ch)
    return "".join(out)


def _commented(text: str, comment: str) -> str:
    """``text``, then ``# comment`` at :data:`COMMENT_COLUMN` (two spaces after a long text)."""
    if not comment:
        return text
    pad = COMMENT_COLUMN - len(text) if len(text) < COMMENT_COLUMN - 1 else 2
    return f"{text}{' ' * pad}# {comment_text(comment)}"


def _line(key: str, value: str, comment: str = "") -> str:
    """``key = value  # comment``."""
    return _commented(f"{toml_key(key)} = {value}", comment)


# --------------------------------------------------------------------------------------
# The scene
# --------------------------------------------------------------------------------------


def _param_comment(p: Param) -> str:
    """A parameter's comment: its unit, its choices, what a joint table holds."""
    unit = f"[{p.unit}]" if p.unit else ""
    if p.kind == "choice":
        return " | ".join(toml_string(c) for c in p.choices)
    if p.kind == "vector":
        return f"{unit}, world" if unit else ""
    if p.kind == "joint_map":
        return "{ <joint> = <value> }" + (f" {unit}" if unit else "")
    if p.name == "weight":
        return "weight in Eq. 1"
    return unit


def _attractor_lines(att: Attractor) -> list[str]:
    """One attractor's table: its weight, enabled flag and every parameter."""
    att.validate()  # a value of the wrong type or out of range: a ValueError naming it
    values = att.values()
    cls = type(att)
    if cls.per_site:
        head = _commented(f"[end_effectors.{toml_key(str(values['site']))}]", cls.label)
    else:
        head = _commented(f"[attractors.{toml_key(cls.kind)}]", cls.label)
    lines = [head]
    for p in cls.params():
        text = toml_value(values[p.name], f"{att.name}.{p.name}")
        lines.append(_line(p.name, text, _param_comment(p)))
    return lines


_EVENT_COMMENTS = {"t": "[s]", "duration": "[s]", "force": "[N], world", "target": "[m], world"}


def _event_lines(event: SceneEvent) -> list[str]:
    """One ``[[events]]`` table: its type, t and the class's keys."""
    lines = [_commented("[[events]]", event.label), _line("type", toml_string(event.type))]
    names = {f.name for f in fields(event)}
    for key in ("t", *event.keys):
        if key not in names:
            raise ValueError(f"event {event.type!r}: no field {key!r} to write")
        value = getattr(event, key)
        comment = _EVENT_COMMENTS.get(key, "")
        lines.append(_line(key, toml_value(value, f"events.{key}"), comment))
    return lines


def _effort_limit(sim: Simulation, scene: Scene | None) -> float | None:
    """The scene's cap (None: it had none, the model's limits apply)."""
    if scene is not None:
        return None if scene.effort_limit is None else float(scene.effort_limit)
    limits = np.asarray(getattr(sim.robot, "tau_limit", []), dtype=float)
    if limits.size and np.all(limits == limits.flat[0]) and limits.flat[0] > 0:
        return float(limits.flat[0])
    return DEFAULT_EFFORT_LIMIT


def _posture_lines(sim: Simulation) -> list[str]:
    """The start posture's lines: ``keyframe`` (when the simulation has one), ``initial_q``
    (an inline table, exact floats), ``base_height``."""
    lines = []
    keyframe = getattr(sim, "keyframe", None)
    if keyframe is not None:
        lines.append(_line("keyframe", toml_string(keyframe)))
    initial_q = dict(getattr(sim, "initial_q", None) or {})
    if initial_q:
        lines.append(_line("initial_q", toml_value(initial_q, "initial_q"), "[rad]"))
    base_height = getattr(sim, "base_height", None)
    if base_height is not None:
        lines.append(_line("base_height", toml_float(base_height, "base_height"), "[m]"))
    return lines


def scene_text(sim: Simulation, *, name: str, description: str = "") -> str:
    """The scene file of ``sim``'s current settings, as TOML text.

    :func:`wbmc.scene.parse_scene_text` accepts it and :func:`wbmc.scene.simulation_from_scene`
    rebuilds from it the same attractors with the same values (every weight, enabled flag and
    parameter, the end effectors' current targets and modes). The start posture (keyframe,
    ``initial_q``, ``base_height``; no ``keyframe`` line when it has none), the WBMC's start
    and joints, the hold gains and the projection method are the simulation's (its scene's
    unless changed since); the duration, the effort limit and the timed events are its base
    scene's (``sim.scene``; without one: the loader's defaults, the stand scene's 30 s, no
    events). The events are kept so that a saved variant still runs the same experiment. The
    base scene's ``preset`` label is not copied: a variant is not the preset.

    Args:
        sim: the simulation (read from the thread that drives it, or while it is paused).
        name: the scene's ``name`` (non-empty).
        description: any text (escaped).

    Raises:
        ValueError: an empty name, or an attractor that cannot be written (a kind the loader
            does not know, two of one kind, a value of the wrong type or out of range).
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"name: must be a non-empty string, got {name!r}")
    if not isinstance(description, str):
        raise ValueError(f"description: must be a string, got {description!r}")
    scene = sim.scene
    controller = sim.controller
    joint_names = tuple(sim.robot.joint_names)
    driven = tuple(n for n, on in zip(joint_names, controller.driven, strict=True) if on)
    wbmc_start = float(controller.wbmc_start)
    duration = float(scene.duration) if scene is not None else DEFAULT_DURATION_S
    duration = max(duration, wbmc_start)
    hold = controller.hold or HoldGains()
    events = tuple(scene.events) if scene is not None else ()

    lines: list[str] = []
    if scene is not None:
        base = scene.name + (f" ({scene.path})" if scene.path is not None else "")
        lines.append(f"# A variant of the scene {comment_text(base)}: its settings as they were")
        lines.append("# when it was saved (attractors, weights, gains, end-effector targets).")
        if events:
            lines.append("# The timed events below are the base scene's, kept so that the variant")
            lines.append("# still runs the same experiment.")
    else:
        lines.append("# A simulation's settings as they were when it was saved (no base scene:")
        lines.append("# the loader's defaults for the rest).")
    lines.append("# Written by wbmc.scene.scene_text.")
    lines.append(_line("name", toml_string(name)))
    lines.append(_line("description", toml_string(description)))
    model = getattr(sim.scene, "model", None)
    if model is not None:  # another robot than COMAN: its MJCF, repository-relative if inside
        try:
            shown = Path(model).resolve().relative_to(REPO_ROOT)
        except ValueError:
            shown = Path(model)
        lines.append(_line("model", toml_string(shown.as_posix())))
    contacts = getattr(sim.scene, "contacts", None)
    if contacts is not None:
        lines.append(_line("contacts", "[" + ", ".join(toml_string(c) for c in contacts) + "]"))
    lines.extend(_posture_lines(sim))
    lines.append(_line("duration", toml_float(duration, "duration"), "[s]"))
    lines.append(_line("wbmc_start", toml_float(wbmc_start, "wbmc_start"), "[s]"))
    if driven == joint_names:
        lines.append(_line("wbmc_joints", toml_string("all")))
    else:
        lines.append(_line("wbmc_joints", toml_value(list(driven), "wbmc_joints")))
    limit = _effort_limit(sim, scene)
    if limit is not None:
        lines.append(_line("effort_limit", toml_float(limit, "effort_limit"), "[N m]"))
    if getattr(sim.scene, "servos_as_motors", False):
        lines.append(_line("servos_as_motors", "true", "servos driven as torque motors"))
    lines.append(_line("gc_method", toml_string(str(controller.gc_method))))
    lines.append("")
    lines.append(_commented("[hold]", "joint PD of the joints not under the WBMC"))
    lines.append(_line("kp", toml_float(hold.kp, "hold.kp"), "[N m/rad]"))
    lines.append(_line("kd", toml_float(hold.kd, "hold.kd"), "[N m s/rad]"))
    realism = getattr(sim, "realism", None)
    if realism is not None and realism.settings.active:  # the knobs on, and the seed
        lines.append("")
        lines.append(_commented("[realism]", "actuator, sensor and model errors (wbmc/realism.py)"))
        for key, value in realism.settings.as_table().items():
            if value or key == "seed":
                text = str(int(value)) if key == "seed" else toml_float(value, f"realism.{key}")
                lines.append(_line(key, text))

    scene_kinds = set(kinds())
    seen: set[str] = set()
    for att in sim.attractors:
        cls = type(att)
        if not cls.per_site and cls.kind not in scene_kinds:
            raise ValueError(f"attractor {att.name!r}: kind {cls.kind!r} is not registered")
        if att.name in seen:
            raise ValueError(f"attractor {att.name!r}: more than one; a scene holds one of each")
        seen.add(att.name)
        lines.append("")
        lines.extend(_attractor_lines(att))

    for event in events:
        lines.append("")
        lines.extend(_event_lines(event))
    return "\n".join(lines) + "\n"
