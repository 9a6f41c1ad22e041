"""mkdocs hook: the scene file's reference, generated from the code's own rules.

Nothing here states a range, a unit or a choice: every attractor's parameters come from its
class's field metadata (:meth:`wbmc.attractors.Attractor.params`, each :class:`Param`'s rule and
``interval()``), in registry order (:func:`wbmc.attractors.attractor_classes`); the top-level
keys from the loader's own list, the ``[realism]`` keys from ``wbmc.realism.REALISM_RULES``, the
event types from their registry. Change a range in code and the page changes.

The page is served as ``scene-reference.md`` (a generated file, never written to ``docs/``).
The hook also serves the repository's images (``assets/figures``, ``assets/screenshots``) at
the same paths in the site, so the pages show the README's pictures without a second copy.
"""

from __future__ import annotations

import inspect
import re
import sys
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
PAGE = "scene-reference.md"
IMAGE_DIRS = ("assets/figures", "assets/screenshots")

# What each top-level key is for: the keys themselves come from the loader (a key the loader
# accepts and this table lacks stops the build, so the page cannot fall behind the code).
TOP_KEY_NOTES = {
    "name": "the scene's name (a non-empty string)",
    "description": "one line shown in the playground",
    "model": "any MJCF robot, repository-relative or next to the scene file (none: COMAN)",
    "contacts": "the supports: sites, geoms or bodies of the model (none: the model's feet)",
    "preset": "makes the scene a preset button with this label (at most 40 characters)",
    "keyframe": "one of the model's keyframes as the start posture (none: its `qpos0`)",
    "initial_q": "`{ joint = angle }` [rad] set on top of the keyframe or `qpos0`",
    "base_height": "[m] a floating base's root height at the start, in (0, 10]",
    "duration": "[s] how long the scene runs, in (0, 3600]",
    "wbmc_start": "[s] when the WBMC takes over from the joint PD (default 0)",
    "wbmc_joints": '`"all"` or a list of joint names; the others stay held by the joint PD',
    "effort_limit": "[N m] a cap on every motor's torque below the model's own limits",
    "servos_as_motors": "drive position/velocity actuators as torque motors (default false)",
    "gc_method": "the projection of Eqs. 2-3",
    "hold": "the joint PD of the held joints: `kp` [N m/rad], `kd` [N m s/rad]",
    "realism": "actuator, sensor and model errors, every key off (0) by default (below)",
    "attractors": "one `[attractors.<kind>]` table per attractor (below)",
    "end_effectors": "one `[end_effectors.<site>]` table per end-effector site (below)",
    "events": "`[[events]]` tables: timed events (below)",
}


def _code(text: Any) -> str:
    """``text`` as a Markdown code span inside a table cell."""
    s = str(text).replace("|", "\\|")
    return f"`{s}`" if s else ""


def _value(x: Any) -> str:
    """A default as a scene file writes it."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return f'"{x}"'
    if isinstance(x, float):
        return f"{x:g}"
    if isinstance(x, dict):
        return "{" + ", ".join(f"{k} = {_value(v)}" for k, v in x.items()) + "}"
    if hasattr(x, "__len__"):
        return "[" + ", ".join(_value(float(v)) for v in x) + "]"
    return str(x)


def allowed(p: Any) -> str:
    """What the parameter's rule allows, in the words of the loader's messages."""
    if p.kind == "number":
        return p.interval()
    if p.kind == "bool":
        return "true, false"
    if p.kind == "choice":
        return ", ".join(f'"{c}"' for c in p.choices)
    if p.kind == "string":
        return "a string"
    if p.kind == "vector":
        return p.rule.allowed()
    return f"{{ joint = number }}, each in {p.interval()}"


def _markdown(doc: str) -> str:
    """A docstring's reST roles (``:attr:`X` ``) as Markdown code spans."""
    return re.sub(r":\w+:`~?([^`]+)`", r"`\1`", doc)


def _cell(text: str) -> str:
    """``text`` inside a table cell (one line, ``|`` escaped)."""
    return " ".join(text.split()).replace("|", "\\|")


def _attribute_notes(cls: type) -> dict[str, str]:
    """``name: text`` entries of the ``Attributes:`` sections of the class and its bases
    (``a: text; b: text`` on one line gives each its own)."""
    names = {p.name for p in cls.params()}
    notes: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        doc = inspect.getdoc(klass) or ""
        if "Attributes:" not in doc:
            continue
        current, indent = None, 0
        for line in doc.split("Attributes:", 1)[1].splitlines()[1:]:
            entry = re.match(r"^( *)(\w+): (.*)$", line)
            if entry and entry.group(2) in names:
                current, indent = entry.group(2), len(entry.group(1))
                notes[current] = entry.group(3).strip()
            elif current and line.strip() and len(line) - len(line.lstrip()) > indent:
                notes[current] += " " + line.strip()
            else:
                current = None
    for name, text in list(notes.items()):
        parts = re.split(r";\s+(\w+): ", text)
        notes[name] = parts[0]
        for other, rest in zip(parts[1::2], parts[2::2], strict=False):
            if other in names:
                notes.setdefault(other, rest)
    return notes


def attractor_section(cls: type) -> list[str]:
    """The Markdown of one attractor class: its table header, law and parameters."""
    table = "[end_effectors.<site>]" if cls.per_site else f"[attractors.{cls.kind}]"
    out = [f"### `{table}`: {cls.label or cls.kind}", ""]
    if cls.summary:
        out += [cls.summary, ""]
    if cls.equation:
        out += [f"Law: `{cls.equation}`", ""]
    if cls.per_site:
        out += [
            f"One per site (the attractor is named `{cls.kind}_<site>`, e.g. "
            f"`{cls.kind}_r_wrist`); the model's hands have one by default.",
            "",
        ]
    notes = _attribute_notes(cls)
    out += [
        "| parameter | allowed | default | unit | what it is |",
        "|---|---|---|---|---|",
    ]
    for p in cls.params():
        what = notes.get(p.name) or p.label or ""
        if not p.gui:
            what = (what + " " if what else "") + "(scene only: not on the page)"
        out.append(
            f"| `{p.name}` | {_code(allowed(p))} | {_code(_value(p.default))} "
            f"| {_code(p.unit)} | {_cell(_markdown(what))} |"
        )
    return [*out, ""]


def render() -> str:
    """The reference page's Markdown, from the code as it is now."""
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from wbmc.attractors import attractor_classes
    from wbmc.gravity import GC_METHODS
    from wbmc.realism import REALISM_RULES, RealismSettings
    from wbmc.scene import loader
    from wbmc.scene.events import event_types

    missing = [k for k in loader._TOP_KEYS if k not in TOP_KEY_NOTES]
    if missing:
        raise RuntimeError(f"docs/hooks/scene_reference.py: no note for the scene keys {missing}")
    notes = dict(TOP_KEY_NOTES)
    notes["gc_method"] += ": " + ", ".join(f'"{m}"' for m in GC_METHODS) + ' (default "eq3")'

    out = [
        "# Scene file reference",
        "",
        "Generated when the site is built, from the code's own rules: the attractor classes' "
        "field metadata (`wbmc/attractors/`), the scene loader's keys (`wbmc/scene/loader.py`), "
        "the realism knobs' rules (`wbmc/realism.py`) and the scene events' registry "
        "(`wbmc/scene/events/`). The loader checks a scene file against exactly these rules and "
        "names the field and what is allowed when a value is refused. For what the keys mean "
        "in practice, see [Scenes](scenes.md).",
        "",
        "## Top-level keys",
        "",
        "| key | required | what it is |",
        "|---|---|---|",
    ]
    for key in loader._TOP_KEYS:
        required = "yes" if key in loader._REQUIRED else ""
        out.append(f"| `{key}` | {required} | {notes[key]} |")
    out += ["", "An example (the loader's own docstring):", "", "```toml"]
    doc = inspect.getdoc(loader) or ""
    example = []
    for line in doc.split("Example::", 1)[1].splitlines()[1:]:
        if line.strip() and not line.startswith("    "):
            break  # the example ends at the first unindented line
        example.append(line[4:])
    out += [*"\n".join(example).strip("\n").splitlines(), "```", ""]

    out += [
        "## Attractors",
        "",
        "An attractor's table accepts exactly its class's parameters; a table left out leaves "
        "the attractor off with its defaults. `weight` and `enabled` come first in every "
        "table. Ranges are as the loader's messages print them: `[lo, hi]` closed, `(` or `)` "
        "open, `inf` unbounded.",
        "",
    ]
    for cls in attractor_classes():
        out += attractor_section(cls)

    out += [
        "## `[realism]`",
        "",
        "Every knob off (0) by default; see [Realism](realism.md).",
        "",
        "| key | allowed | what it is |",
        "|---|---|---|",
    ]
    knob_notes = dict(  # the settings' own comments: ``name: float = 0.0  # comment``
        re.findall(r"^\s+(\w+): \w+ = [^#\n]+#\s*(.+)$", inspect.getsource(RealismSettings), re.M)
    )
    out += [
        f"| `{k}` | {_code(rule.interval())} | {_cell(knob_notes.get(k, ''))} |"
        for k, rule in REALISM_RULES.items()
    ]

    out += [
        "",
        "## `[[events]]`",
        "",
        "Each event is a table with `type`, `t` [s] (before the scene's end) and its own keys, "
        "all required.",
        "",
        "| type | keys besides `type` and `t` | what it does |",
        "|---|---|---|",
    ]
    for name, cls in event_types().items():
        keys = ", ".join(f"`{k}`" for k in cls.keys) or "(none)"
        first = (inspect.getdoc(cls) or "").split("\n\n")[0]
        out.append(f"| `{name}` | {keys} | {_cell(_markdown(first))} |")
    return "\n".join(out) + "\n"


def on_files(files: Any, config: Any) -> Any:
    """Add the generated reference page and the repository's images to the site."""
    from mkdocs.structure.files import File

    files.append(File.generated(config, PAGE, content=render()))
    for folder in IMAGE_DIRS:
        for path in sorted((REPO / folder).rglob("*.png")):
            rel = path.relative_to(REPO).as_posix()
            files.append(File(rel, str(REPO), config["site_dir"], config["use_directory_urls"]))
    return files


def on_config(config: Any) -> Any:
    """``mkdocs serve`` also watches the images it serves. (A change of the attractors' code
    shows after a restart of ``mkdocs serve``: Python keeps the modules it imported; ``mkdocs
    build`` always renders the code as it is.)"""
    for folder in IMAGE_DIRS:
        path = str(REPO / folder)
        if path not in config["watch"]:
            config["watch"].append(path)
    return config
