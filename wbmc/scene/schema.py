"""The scene file's schema: errors that name the field, the model's names, and each
attractor's table generated from its class's parameter metadata
(:class:`wbmc.attractors.Param`). Every value is checked by a rule of the one validation
engine, :mod:`wbmc.validation`; :meth:`Ctx.check` turns its error into a :class:`SceneError`
naming the file. This module imports neither viser nor rerun."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from wbmc.attractors import Attractor, Param
from wbmc.validation import (
    FieldPath,
    JointTable,
    Number,
    Rule,
    Text,
    ValidationError,
    choices,
    format_path,
    show,
)

Num = Number  # the name the scene code used for a number's rule

# --------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------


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
    contacts: tuple[str, ...] = ()  # the supports' sites (the model's feet; a fixed base: its base)
    feet: tuple[str, ...] = ()  # the model's feet (``wbmc:feet``): no end effector on them
    hands: tuple[str, ...] = ()  # the sites with an end effector by default (``wbmc:hands``)
    floating: bool = True  # a free root (else a fixed base)
    point_feet: tuple[str, ...] = ()  # the sites that would be point feet (a sphere foot geom)

    @classmethod
    def from_mujoco(cls, model: Any, contacts: tuple[str, ...] | None = None) -> ModelInfo:
        """Names from a ``mujoco.MjModel``; its feet and hands from the model's data
        (:func:`wbmc.model.model_data`); ``contacts`` default to the feet."""
        import mujoco

        from wbmc.model import is_point_foot, model_data

        data = model_data(model)
        hinge = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        floating = bool(model.njnt) and int(model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
        sites = [model.site(i).name for i in range(model.nsite)]
        return cls(
            contacts=data.feet if contacts is None else tuple(contacts),
            floating=floating,
            point_feet=tuple(s for s in sites if is_point_foot(model, s)),
            feet=data.feet,
            hands=data.hands,
            keyframes=tuple(model.key(i).name for i in range(model.nkey)),
            joints=tuple(
                model.joint(i).name for i in range(model.njnt) if int(model.jnt_type[i]) in hinge
            ),
            bodies=tuple(model.body(i).name for i in range(1, model.nbody)),
            sites=tuple(model.site(i).name for i in range(model.nsite)),
        )

    @property
    def soles(self) -> tuple[str, ...]:
        """Of the contacts, the soles (6D feet of a floating base: not point feet)."""
        return tuple(s for s in self.contacts if self.floating and s not in self.point_feet)

    @property
    def ee_sites(self) -> tuple[str, ...]:
        """Sites that may carry an end effector: every site but the contacts."""
        return tuple(s for s in self.sites if s not in self.contacts and s not in self.feet)


@lru_cache(maxsize=16)
def model_info_for(xml_path: Path) -> ModelInfo:
    """Names of any MJCF robot (loaded once per file); its contacts as
    :func:`wbmc.model.load_robot` sets them."""
    from wbmc.model import BASE_SITE, load_mujoco

    model = load_mujoco(xml_path)
    import mujoco

    floating = bool(model.njnt) and int(model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
    info = ModelInfo.from_mujoco(model, None if floating else (BASE_SITE,))
    if not floating:  # the base contact is pinocchio's frame, not a MuJoCo site
        info = dataclasses.replace(info, sites=tuple(s for s in info.sites if s != BASE_SITE))
    return info


@lru_cache(maxsize=1)
def default_model_info() -> ModelInfo:
    """Names of the project's COMAN (``assets/coman/coman.xml``), loaded once."""
    from wbmc.model import load_mujoco

    return ModelInfo.from_mujoco(load_mujoco())


# --------------------------------------------------------------------------------------
# Checking a file's fields
# --------------------------------------------------------------------------------------


class Ctx:
    """The file being parsed and the model it is checked against."""

    def __init__(self, source: str, info: ModelInfo) -> None:
        self.source = source
        self.info = info

    def fail(self, path: Sequence[str | int], problem: str, allowed: str = "") -> SceneError:
        return SceneError(self.source, format_path(path), problem, allowed)

    def check(self, rule: Rule, path: FieldPath, value: Any) -> Any:
        """``rule.check(value)``; its :class:`~wbmc.validation.ValidationError` becomes a
        :class:`SceneError` of this file (same field, problem and allowed text)."""
        try:
            return rule.check(value, path)
        except ValidationError as exc:
            raise SceneError(self.source, exc.field, exc.problem, exc.allowed) from None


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
    return ctx.check(Text(allow_empty), path, value)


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


def scene_rule(p: Param, joints: Sequence[str] | None = None) -> Rule:
    """The rule of one attractor parameter in a scene: :attr:`Param.rule`, a joint table's
    keys restricted to the model's ``joints`` (when given)."""
    rule = p.rule
    if joints is not None and isinstance(rule, JointTable):
        rule = dataclasses.replace(rule, joints=tuple(joints))
    return rule


def attractor_checkers(
    cls: type[Attractor], joints: Sequence[str] | None = None
) -> dict[str, Rule]:
    """The rule of every key of a ``[attractors.<kind>]`` (or ``[end_effectors.<site>]``)
    table."""
    return {p.name: scene_rule(p, joints) for p in cls.params()}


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
    rules = attractor_checkers(cls, ctx.info.joints)
    tbl = table(ctx, path, value, tuple(rules))
    out = {key: ctx.check(rules[key], (*path, key), tbl[key]) for key in rules if key in tbl}
    enabled = out.pop("enabled", True)
    return AttractorConfig(name=name, enabled=enabled, params=out, listed=True, site=site, cls=cls)
