"""The scene file's schema: errors that name the field, the model's names, field checkers, and
each attractor's table generated from its class's parameter metadata
(:class:`wbmc.attractors.Param`). This module imports neither viser nor rerun."""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import re
import reprlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from wbmc.attractors import Attractor, Param
from wbmc.model import SOLE_SITES

FieldPath = tuple[str | int, ...]  # a field's path: table keys and list indices


# --------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_short_repr = reprlib.Repr()
_short_repr.maxstring = 40
_short_repr.maxother = 40
_short_repr.maxlist = 4
_short_repr.maxdict = 4
_short_repr.maxlevel = 2


def show(value: Any) -> str:
    """A short, safe repr of a (possibly huge or odd) value for an error message."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**15:
        return f"{'-' if value < 0 else ''}<{value.bit_length()}-bit integer>"
    try:
        return _short_repr.repr(value)
    except Exception:  # noqa: BLE001 - a repr must never mask the real error
        return f"<{type(value).__name__}>"


def format_path(path: Sequence[str | int]) -> str:
    """``("events", 2, "force")`` -> ``events[2].force``; odd keys quoted as in TOML."""
    if not path:
        return "(top level)"
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        key = part if _BARE_KEY.match(part) else json.dumps(part)
        out += key if not out else f".{key}"
    return out


class SceneError(ValueError):
    """A scene that does not load: ``"<file>: <dotted.field>: <what is wrong>; allowed: ..."``.

    Attributes:
        source: the file (or ``"<scene>"`` for in-memory data).
        field: the dotted field, e.g. ``attractors.min_eff.gain``; None for TOML syntax errors.
        problem: what is wrong.
        allowed: the allowed range or choices ("" when not applicable).
    """

    def __init__(self, source: str, field: str | None, problem: str, allowed: str = "") -> None:
        self.source = source
        self.field = field
        self.problem = problem
        self.allowed = allowed
        if field is None:
            msg = f"{source}: {problem}"
        else:
            msg = f"{source}: {field}: {problem}"
        if allowed:
            msg += f"; allowed: {allowed}"
        super().__init__(msg)


# --------------------------------------------------------------------------------------
# Model names
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ModelInfo:
    """The model's names a scene is checked against.

    Attributes:
        keyframes: keyframe names.
        joints: the actuated (hinge) joints, in MuJoCo's order.
        bodies: body names (``world`` excluded: it cannot be pushed).
        sites: site names.
    """

    keyframes: tuple[str, ...]
    joints: tuple[str, ...]
    bodies: tuple[str, ...]
    sites: tuple[str, ...]
    contacts: tuple[str, ...] = SOLE_SITES  # the supports' sites (a fixed base: its base)

    @classmethod
    def from_mujoco(cls, model: Any, contacts: tuple[str, ...] = SOLE_SITES) -> ModelInfo:
        """Names from a ``mujoco.MjModel``."""
        import mujoco

        hinge = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        return cls(
            contacts=contacts,
            keyframes=tuple(model.key(i).name for i in range(model.nkey)),
            joints=tuple(
                model.joint(i).name for i in range(model.njnt) if int(model.jnt_type[i]) in hinge
            ),
            bodies=tuple(model.body(i).name for i in range(1, model.nbody)),
            sites=tuple(model.site(i).name for i in range(model.nsite)),
        )

    @property
    def ee_sites(self) -> tuple[str, ...]:
        """Sites that may carry an end effector: every site but the contacts."""
        return tuple(s for s in self.sites if s not in self.contacts and s not in SOLE_SITES)


@lru_cache(maxsize=16)
def model_info_for(xml_path: Path) -> ModelInfo:
    """Names of any MJCF robot (loaded once per file); its contacts as
    :func:`wbmc.model.load_robot` sets them."""
    from wbmc.model import BASE_SITE, load_mujoco

    model = load_mujoco(xml_path)
    import mujoco

    floating = bool(model.njnt) and int(model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
    info = ModelInfo.from_mujoco(model, SOLE_SITES if floating else (BASE_SITE,))
    if not floating:  # the base contact is pinocchio's frame, not a MuJoCo site
        info = dataclasses.replace(info, sites=tuple(s for s in info.sites if s != BASE_SITE))
    return info


@lru_cache(maxsize=1)
def default_model_info() -> ModelInfo:
    """Names of the project's COMAN (``assets/coman/coman.xml``), loaded once."""
    from wbmc.model import load_mujoco

    return ModelInfo.from_mujoco(load_mujoco())


# --------------------------------------------------------------------------------------
# Field checkers
# --------------------------------------------------------------------------------------


class Ctx:
    """The file being parsed and the model it is checked against."""

    def __init__(self, source: str, info: ModelInfo) -> None:
        self.source = source
        self.info = info

    def fail(self, path: Sequence[str | int], problem: str, allowed: str = "") -> SceneError:
        return SceneError(self.source, format_path(path), problem, allowed)


def choices(names: Iterable[str]) -> str:
    return ", ".join(json.dumps(n) for n in names)


def _fmt_num(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Num:
    """A finite real number in a range (TOML ints accepted, booleans rejected)."""

    lo: float | None = 0.0
    hi: float | None = None
    lo_open: bool = False
    unit: str = ""

    def describe(self) -> tuple[str, str]:
        """(requirement for the problem text, interval for "allowed")."""
        lo = "-inf" if self.lo is None else _fmt_num(self.lo)
        hi = "inf" if self.hi is None else _fmt_num(self.hi)
        left = "(" if self.lo is None or self.lo_open else "["
        right = ")" if self.hi is None else "]"
        interval = f"{left}{lo}, {hi}{right}" + (f" {self.unit}" if self.unit else "")
        if self.lo is not None and self.hi is not None:
            need = f"> {lo} and <= {hi}" if self.lo_open else f"in {left}{lo}, {hi}{right}"
        elif self.lo is not None:
            need = f"{'>' if self.lo_open else '>='} {lo}"
        elif self.hi is not None:
            need = f"<= {hi}"
        else:
            need = ""
        return need, interval

    def check(self, ctx: Ctx, path: FieldPath, value: Any) -> float:
        x = _as_float(value)
        ok = x is not None and math.isfinite(x)
        if ok and self.lo is not None:
            ok = x > self.lo if self.lo_open else x >= self.lo
        if ok and self.hi is not None:
            ok = x <= self.hi
        if not ok:
            need, interval = self.describe()
            what = f"must be a finite number {need}".rstrip()
            raise ctx.fail(path, f"{what}, got {show(value)}", interval)
        return float(x)  # type: ignore[arg-type]


def _as_float(value: Any) -> float | None:
    """``value`` as a float if it is a real number (not a bool), else None; huge ints -> inf."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    try:
        return float(value)
    except (OverflowError, ValueError, TypeError):
        return math.inf


@dataclass(frozen=True)
class Vec3:
    """Exactly three finite numbers (a list, tuple or numpy array), each checked by
    ``component`` when given (a range)."""

    unit: str = ""
    component: Num | None = None

    def check(self, ctx: Ctx, path: FieldPath, value: Any) -> tuple[float, float, float]:
        allowed = "[x, y, z] of finite numbers" + (
            f", world frame [{self.unit}]" if self.unit else ""
        )
        items = list(value) if isinstance(value, np.ndarray) and value.ndim == 1 else value
        if not isinstance(items, (list, tuple)) or len(items) != 3:
            raise ctx.fail(path, f"must be a list of 3 finite numbers, got {show(value)}", allowed)
        out = []
        for i, item in enumerate(items):
            x = _as_float(item)
            if x is None or not math.isfinite(x):
                raise ctx.fail((*path, i), f"must be a finite number, got {show(item)}", allowed)
            if self.component is not None:
                x = self.component.check(ctx, (*path, i), item)
            out.append(x)
        return (out[0], out[1], out[2])


@dataclass(frozen=True)
class Enum:
    """One string of ``choices``."""

    choices: tuple[str, ...]

    def check(self, ctx: Ctx, path: FieldPath, value: Any) -> str:
        if not isinstance(value, str) or value not in self.choices:
            raise ctx.fail(
                path, f"must be one of the choices, got {show(value)}", choices(self.choices)
            )
        return value


@dataclass(frozen=True)
class Text:
    """Any string."""

    def check(self, ctx: Ctx, path: FieldPath, value: Any) -> str:
        return string(ctx, path, value)


@dataclass(frozen=True)
class Bool:
    """``true`` or ``false``."""

    def check(self, ctx: Ctx, path: FieldPath, value: Any) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ctx.fail(path, f"must be a boolean, got {show(value)}", "true, false")
        return bool(value)


@dataclass(frozen=True)
class JointMap:
    """A table ``{ <joint name> = <number> }``."""

    num: Num

    def check(self, ctx: Ctx, path: FieldPath, value: Any) -> dict[str, float]:
        joints = ctx.info.joints
        tbl = table(ctx, path, value, joints, what="joint")
        return {name: self.num.check(ctx, (*path, name), x) for name, x in tbl.items()}


Checker = Num | Vec3 | Enum | Bool | JointMap | Text


def table(
    ctx: Ctx,
    path: FieldPath,
    value: Any,
    allowed: Sequence[str],
    required: Sequence[str] = (),
    what: str = "key",
) -> dict[str, Any]:
    """``value`` as a table whose keys are all in ``allowed`` and include ``required``."""
    if not isinstance(value, Mapping):
        raise ctx.fail(path, f"must be a table, got {show(value)}", f"a table of {what}s")
    for key in value:
        if not isinstance(key, str):
            raise ctx.fail(path, f"{what}s must be strings, got {show(key)}", choices(allowed))
        if key not in allowed:
            raise ctx.fail((*path, key), f"unknown {what}", choices(allowed))
    for key in required:
        if key not in value:
            raise ctx.fail((*path, key), f"missing required {what}", choices(allowed))
    return dict(value)


def string(ctx: Ctx, path: FieldPath, value: Any, allow_empty: bool = True) -> str:
    if not isinstance(value, str) or (not allow_empty and not value.strip()):
        need = "a string" if allow_empty else "a non-empty string"
        raise ctx.fail(path, f"must be {need}, got {show(value)}", need)
    return value


def name_of(ctx: Ctx, path: FieldPath, value: Any, names: Sequence[str], what: str) -> str:
    if not isinstance(value, str) or value not in names:
        raise ctx.fail(path, f"unknown {what}, got {show(value)}", choices(names))
    return value


def joint_list(ctx: Ctx, path: FieldPath, value: Any) -> tuple[str, ...]:
    """A non-empty list of distinct joint names."""
    joints = ctx.info.joints
    if not isinstance(value, (list, tuple)) or not value:
        raise ctx.fail(
            path, f"must be a non-empty list of joint names, got {show(value)}", choices(joints)
        )
    seen: list[str] = []
    for i, item in enumerate(value):
        name = name_of(ctx, (*path, i), item, joints, "joint")
        if name in seen:
            raise ctx.fail((*path, i), f"duplicate joint {json.dumps(name)}", "each joint once")
        seen.append(name)
    return tuple(seen)


# --------------------------------------------------------------------------------------
# Attractor tables, from the classes' parameter metadata
# --------------------------------------------------------------------------------------


def checker(p: Param) -> Checker:
    """The scene checker of one attractor parameter."""
    if p.kind == "number":
        return Num(p.lo, p.hi, lo_open=p.lo_open, unit=p.unit)
    if p.kind == "bool":
        return Bool()
    if p.kind in ("choice", "string"):
        return Enum(p.choices) if p.choices else Text()
    if p.kind == "vector":
        return Vec3(p.unit, Num(p.lo, p.hi, lo_open=p.lo_open, unit=p.unit))
    return JointMap(Num(p.lo, p.hi, lo_open=p.lo_open, unit=p.unit))


def attractor_checkers(cls: type[Attractor]) -> dict[str, Checker]:
    """Every key of a ``[attractors.<kind>]`` (or ``[end_effectors.<site>]``) table."""
    return {p.name: checker(p) for p in cls.params()}


@dataclass
class AttractorConfig:
    """One attractor's settings from the file.

    Attributes:
        name: the attractor's name (its kind, or ``<kind>_<site>`` for a per-site one).
        enabled: on at the start. A table present in the file enables it unless it says
            ``enabled = false``; an attractor absent from the file is off.
        params: validated overrides of the dataclass defaults (``weight`` included when
            given): floats, 3-tuples of floats, strings, ``{joint: float}`` dicts.
        listed: whether the file has a table for it.
        site: the end effector's site (per-site attractors only).
        cls: the attractor class.
    """

    name: str
    enabled: bool
    params: dict[str, Any] = field(default_factory=dict)
    listed: bool = False
    site: str | None = None
    cls: type[Attractor] | None = None

    def build(self, default_target: Any = None) -> Attractor:
        """A fresh attractor object; ``default_target`` fills an end effector's missing target."""
        from wbmc.attractors import attractor_class, site_class

        kwargs: dict[str, Any] = {}
        for key, value in self.params.items():
            if isinstance(value, tuple):
                kwargs[key] = np.array(value, dtype=float)
            elif isinstance(value, dict):
                kwargs[key] = dict(value)
            else:
                kwargs[key] = value
        if self.site is not None:
            cls = self.cls or site_class()
            if "target" not in kwargs and default_target is not None:
                kwargs["target"] = np.array(default_target, dtype=float).reshape(3)
            return cls(site=self.site, enabled=self.enabled, **kwargs)  # type: ignore[call-arg]
        cls = self.cls or attractor_class(self.name)
        return cls(enabled=self.enabled, **kwargs)


def attractor_config(
    ctx: Ctx, path: FieldPath, value: Any, name: str, cls: type[Attractor], site: str | None
) -> AttractorConfig:
    """Validate one attractor table against its class's parameters."""
    checkers = attractor_checkers(cls)
    tbl = table(ctx, path, value, tuple(checkers))
    out = {key: checkers[key].check(ctx, (*path, key), tbl[key]) for key in checkers if key in tbl}
    enabled = out.pop("enabled", True)
    return AttractorConfig(name=name, enabled=enabled, params=out, listed=True, site=site, cls=cls)
