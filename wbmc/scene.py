"""Scene files: one TOML file per experiment, loaded and validated into a :class:`Scene`.

A scene names the start keyframe, how long it runs, when the WBMC takes over from the joint
PD and which joints it drives, the attractors' parameters, the end effectors, and timed
events (pushes, target moves, weight changes, switches, holds). Example::

    name = "bent_knees"
    description = "Paper Sec. III: from bent knees to the minimum-effort stance"
    keyframe = "bent_knees"       # one of the model's keyframes
    duration = 6.0                # [s] > 0
    wbmc_start = 2.0              # [s]; before it the joint PD (+ gravity comp.) holds all joints
    wbmc_joints = "all"           # or a list of joint names; the others stay held by the PD
    effort_limit = 50.0           # [N m] > 0
    gc_method = "eq3"             # "eq2" | "eq3" | "kkt"

    [hold]                        # joint PD of the held joints
    kp = 400.0                    # [N m/rad]
    kd = 4.0                      # [N m s/rad]

    [attractors.min_eff]          # enabled, weight, then the dataclass's own parameters
    gain = 0.1

    [end_effectors.r_wrist]       # an EndEffector on a site
    enabled = true
    target = [0.40, -0.16, 0.80]  # world [m]

    [[events]]
    type = "push"                 # push | move_target | set_weight | switch | start_wbmc | hold
    t = 3.0
    body = "DWYTorso"
    force = [40.0, 0.0, 0.0]      # world [N]
    duration = 0.1                # [s]

Every error is a :class:`SceneError` naming the file and the dotted field, e.g.
``scenes/x.toml: attractors.min_eff.gain: must be a finite number >= 0, got nan; allowed:
[0, inf)``. This module imports neither viser nor rerun.
"""

from __future__ import annotations

import json
import math
import numbers
import re
import reprlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import numpy as np

from wbmc.attractors import (
    AngularMomentum,
    Attractor,
    EndEffector,
    FootLanding,
    JointLimits,
    JointMomentum,
    LinearMomentum,
    MinEffort,
)
from wbmc.attractors.centroidal_momentum import MOMENTUM_FORMS
from wbmc.attractors.end_effector import EE_MODES
from wbmc.attractors.min_effort import MIN_EFF_READINGS
from wbmc.gravity import GC_METHODS
from wbmc.model import DEFAULT_EFFORT_LIMIT, HAND_SITES, REPO_ROOT, SOLE_SITES
from wbmc.sim import HoldGains

SCENES_DIR = REPO_ROOT / "scenes"
DEFAULT_SCENE = "stand"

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


def _show(value: Any) -> str:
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

    @classmethod
    def from_mujoco(cls, model: Any) -> ModelInfo:
        """Names from a ``mujoco.MjModel``."""
        import mujoco

        hinge = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        return cls(
            keyframes=tuple(model.key(i).name for i in range(model.nkey)),
            joints=tuple(
                model.joint(i).name for i in range(model.njnt) if int(model.jnt_type[i]) in hinge
            ),
            bodies=tuple(model.body(i).name for i in range(1, model.nbody)),
            sites=tuple(model.site(i).name for i in range(model.nsite)),
        )

    @property
    def ee_sites(self) -> tuple[str, ...]:
        """Sites that may carry an end effector: every site but the soles (the contacts)."""
        return tuple(s for s in self.sites if s not in SOLE_SITES)


@lru_cache(maxsize=1)
def default_model_info() -> ModelInfo:
    """Names of the project's COMAN (``assets/coman/coman.xml``), loaded once."""
    from wbmc.model import load_mujoco

    return ModelInfo.from_mujoco(load_mujoco())


# --------------------------------------------------------------------------------------
# Field checkers
# --------------------------------------------------------------------------------------


class _Ctx:
    """The file being parsed and the model it is checked against."""

    def __init__(self, source: str, info: ModelInfo) -> None:
        self.source = source
        self.info = info

    def fail(self, path: Sequence[str | int], problem: str, allowed: str = "") -> SceneError:
        return SceneError(self.source, format_path(path), problem, allowed)


def _choices(names: Iterable[str]) -> str:
    return ", ".join(json.dumps(n) for n in names)


def _fmt_num(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class _Num:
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
            need = f"in {left}{lo}, {hi}{right}"
        elif self.lo is not None:
            need = f"{'>' if self.lo_open else '>='} {lo}"
        elif self.hi is not None:
            need = f"<= {hi}"
        else:
            need = ""
        return need, interval

    def check(self, ctx: _Ctx, path: FieldPath, value: Any) -> float:
        x = _as_float(value)
        ok = x is not None and math.isfinite(x)
        if ok and self.lo is not None:
            ok = x > self.lo if self.lo_open else x >= self.lo
        if ok and self.hi is not None:
            ok = x <= self.hi
        if not ok:
            need, interval = self.describe()
            what = f"must be a finite number {need}".rstrip()
            raise ctx.fail(path, f"{what}, got {_show(value)}", interval)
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
class _Vec3:
    """Exactly three finite numbers (a list, tuple or numpy array)."""

    unit: str = ""

    def check(self, ctx: _Ctx, path: FieldPath, value: Any) -> tuple[float, float, float]:
        allowed = "[x, y, z] of finite numbers" + (
            f", world frame [{self.unit}]" if self.unit else ""
        )
        items = list(value) if isinstance(value, np.ndarray) and value.ndim == 1 else value
        if not isinstance(items, (list, tuple)) or len(items) != 3:
            raise ctx.fail(path, f"must be a list of 3 finite numbers, got {_show(value)}", allowed)
        out = []
        for i, item in enumerate(items):
            x = _as_float(item)
            if x is None or not math.isfinite(x):
                raise ctx.fail((*path, i), f"must be a finite number, got {_show(item)}", allowed)
            out.append(x)
        return (out[0], out[1], out[2])


@dataclass(frozen=True)
class _Enum:
    """One string of ``choices``."""

    choices: tuple[str, ...]

    def check(self, ctx: _Ctx, path: FieldPath, value: Any) -> str:
        if not isinstance(value, str) or value not in self.choices:
            raise ctx.fail(
                path, f"must be one of the choices, got {_show(value)}", _choices(self.choices)
            )
        return value


@dataclass(frozen=True)
class _Bool:
    """``true`` or ``false``."""

    def check(self, ctx: _Ctx, path: FieldPath, value: Any) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ctx.fail(path, f"must be a boolean, got {_show(value)}", "true, false")
        return bool(value)


@dataclass(frozen=True)
class _JointMap:
    """A table ``{ <joint name> = <number> }``."""

    num: _Num

    def check(self, ctx: _Ctx, path: FieldPath, value: Any) -> dict[str, float]:
        joints = ctx.info.joints
        table = _table(ctx, path, value, joints, what="joint")
        return {name: self.num.check(ctx, (*path, name), x) for name, x in table.items()}


_Checker = _Num | _Vec3 | _Enum | _Bool | _JointMap


def _table(
    ctx: _Ctx,
    path: FieldPath,
    value: Any,
    allowed: Sequence[str],
    required: Sequence[str] = (),
    what: str = "key",
) -> dict[str, Any]:
    """``value`` as a table whose keys are all in ``allowed`` and include ``required``."""
    if not isinstance(value, Mapping):
        raise ctx.fail(path, f"must be a table, got {_show(value)}", f"a table of {what}s")
    for key in value:
        if not isinstance(key, str):
            raise ctx.fail(path, f"{what}s must be strings, got {_show(key)}", _choices(allowed))
        if key not in allowed:
            raise ctx.fail((*path, key), f"unknown {what}", _choices(allowed))
    for key in required:
        if key not in value:
            raise ctx.fail((*path, key), f"missing required {what}", _choices(allowed))
    return dict(value)


def _string(ctx: _Ctx, path: FieldPath, value: Any, allow_empty: bool = True) -> str:
    if not isinstance(value, str) or (not allow_empty and not value.strip()):
        need = "a string" if allow_empty else "a non-empty string"
        raise ctx.fail(path, f"must be {need}, got {_show(value)}", need)
    return value


def _name(ctx: _Ctx, path: FieldPath, value: Any, names: Sequence[str], what: str) -> str:
    if not isinstance(value, str) or value not in names:
        raise ctx.fail(path, f"unknown {what}, got {_show(value)}", _choices(names))
    return value


def _joint_list(ctx: _Ctx, path: FieldPath, value: Any) -> tuple[str, ...]:
    """A non-empty list of distinct joint names."""
    joints = ctx.info.joints
    if not isinstance(value, (list, tuple)) or not value:
        raise ctx.fail(
            path, f"must be a non-empty list of joint names, got {_show(value)}", _choices(joints)
        )
    seen: list[str] = []
    for i, item in enumerate(value):
        name = _name(ctx, (*path, i), item, joints, "joint")
        if name in seen:
            raise ctx.fail((*path, i), f"duplicate joint {json.dumps(name)}", "each joint once")
        seen.append(name)
    return tuple(seen)


# --------------------------------------------------------------------------------------
# Attractors
# --------------------------------------------------------------------------------------

_GAIN = _Num(0.0)
_WEIGHT = _Num(0.0)
_MARGIN = _Num(0.0, 0.5)

ATTRACTOR_KINDS: tuple[str, ...] = (
    "min_eff",
    "mom_j",
    "lin_mom_com",
    "ang_mom_com",
    "jlim",
    "foot_land",
)

ATTRACTOR_CLASSES: dict[str, type[Attractor]] = {
    "min_eff": MinEffort,
    "mom_j": JointMomentum,
    "lin_mom_com": LinearMomentum,
    "ang_mom_com": AngularMomentum,
    "jlim": JointLimits,
    "foot_land": FootLanding,
}

_COMMON_PARAMS: dict[str, _Checker] = {"enabled": _Bool(), "weight": _WEIGHT}

# Each attractor's own parameters (its dataclass fields but weight, enabled, site).
ATTRACTOR_PARAMS: dict[str, dict[str, _Checker]] = {
    "min_eff": {
        "gain": _GAIN,
        "reading": _Enum(MIN_EFF_READINGS),
        "joint_weights": _JointMap(_Num(0.0)),
        "tau_max": _Num(0.0, unit="N m"),
    },
    "mom_j": {"gain": _Num(0.0, unit="1/s")},
    "lin_mom_com": {
        "gain": _GAIN,
        "v_ref": _Vec3("m/s"),
        "form": _Enum(MOMENTUM_FORMS),
        "eps": _Num(0.0, lo_open=True, unit="kg m/s"),
    },
    "ang_mom_com": {
        "gain": _GAIN,
        "l_ref": _Vec3("kg m^2/s"),
        "form": _Enum(MOMENTUM_FORMS),
        "eps": _Num(0.0, lo_open=True, unit="kg m^2/s"),
    },
    "jlim": {
        "margin": _MARGIN,
        "margins": _JointMap(_MARGIN),
        "k_spring": _Num(0.0, unit="N m"),
        "k_damper": _Num(0.0, unit="N m s/rad"),
    },
    "foot_land": {
        "k_spring": _Num(0.0, unit="N/m"),
        "k_damper": _Num(0.0, unit="N s/m"),
        "k_rot": _Num(0.0, unit="N m/rad"),
        "k_rot_damper": _Num(0.0, unit="N m s/rad"),
        "max_force": _Num(0.0, unit="N"),
    },
}

END_EFFECTOR_PARAMS: dict[str, _Checker] = {
    "mode": _Enum(EE_MODES),
    "target": _Vec3("m"),
    "target_velocity": _Vec3("m/s"),
    "k_spring": _Num(0.0, unit="N/m"),
    "k_damper": _Num(0.0, unit="N s/m"),
    "force": _Vec3("N"),
    "max_force": _Num(0.0, unit="N"),
}


@dataclass
class AttractorConfig:
    """One attractor's settings from the file.

    Attributes:
        name: the attractor's name (``min_eff`` ... ``jlim``, or ``ee_<site>``).
        enabled: on at the start. A table present in the file enables it unless it says
            ``enabled = false``; an attractor absent from the file is off.
        params: validated overrides of the dataclass defaults (``weight`` included when
            given): floats, 3-tuples of floats, strings, ``{joint: float}`` dicts.
        listed: whether the file has a table for it.
        site: the end effector's site (end effectors only).
    """

    name: str
    enabled: bool
    params: dict[str, Any] = field(default_factory=dict)
    listed: bool = False
    site: str | None = None

    def build(self, default_target: Any = None) -> Attractor:
        """A fresh attractor object; ``default_target`` fills an end effector's missing target."""
        kwargs: dict[str, Any] = {}
        for key, value in self.params.items():
            if isinstance(value, tuple):
                kwargs[key] = np.array(value, dtype=float)
            elif isinstance(value, dict):
                kwargs[key] = dict(value)
            else:
                kwargs[key] = value
        if self.site is not None:
            if "target" not in kwargs and default_target is not None:
                kwargs["target"] = np.array(default_target, dtype=float).reshape(3)
            return EndEffector(site=self.site, enabled=self.enabled, **kwargs)
        return ATTRACTOR_CLASSES[self.name](enabled=self.enabled, **kwargs)


def _attractor_config(
    ctx: _Ctx,
    path: FieldPath,
    value: Any,
    name: str,
    params: Mapping[str, _Checker],
    site: str | None,
) -> AttractorConfig:
    checkers = {**_COMMON_PARAMS, **params}
    table = _table(ctx, path, value, tuple(checkers))
    out = {
        key: checkers[key].check(ctx, (*path, key), table[key]) for key in checkers if key in table
    }
    enabled = out.pop("enabled", True)
    return AttractorConfig(name=name, enabled=enabled, params=out, listed=True, site=site)


# --------------------------------------------------------------------------------------
# Events
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PushEvent:
    """An external force on a body's CoM, world frame, from ``t`` for ``duration``."""

    type: ClassVar[str] = "push"
    t: float  # [s]
    body: str
    force: tuple[float, float, float]  # [N], world
    duration: float  # [s]

    @property
    def end(self) -> float:
        return self.t + self.duration


@dataclass(frozen=True)
class MoveTargetEvent:
    """Sets the end effector on ``site`` to a new position target (world, [m])."""

    type: ClassVar[str] = "move_target"
    t: float
    site: str
    target: tuple[float, float, float]


@dataclass(frozen=True)
class SetWeightEvent:
    """Sets an attractor's weight (``min_eff`` ... ``jlim``, ``ee_<site>``)."""

    type: ClassVar[str] = "set_weight"
    t: float
    attractor: str
    weight: float


@dataclass(frozen=True)
class SwitchEvent:
    """Turns an attractor on or off."""

    type: ClassVar[str] = "switch"
    t: float
    attractor: str
    enabled: bool


@dataclass(frozen=True)
class StartWbmcEvent:
    """The WBMC takes over ``wbmc_joints``; already folded into :attr:`Scene.wbmc_start`."""

    type: ClassVar[str] = "start_wbmc"
    t: float


@dataclass(frozen=True)
class HoldEvent:
    """Holds ``joints`` at their angle at ``t`` with the joint PD for ``duration``, then
    releases them to whatever drove them before (the WBMC if they are WBMC joints)."""

    type: ClassVar[str] = "hold"
    t: float
    joints: tuple[str, ...]
    duration: float

    @property
    def end(self) -> float:
        return self.t + self.duration


Event = PushEvent | MoveTargetEvent | SetWeightEvent | SwitchEvent | StartWbmcEvent | HoldEvent

EVENT_TYPES: dict[str, type] = {
    cls.type: cls
    for cls in (PushEvent, MoveTargetEvent, SetWeightEvent, SwitchEvent, StartWbmcEvent, HoldEvent)
}

_EVENT_FIELDS: dict[str, tuple[str, ...]] = {
    "push": ("body", "force", "duration"),
    "move_target": ("site", "target"),
    "set_weight": ("attractor", "weight"),
    "switch": ("attractor", "enabled"),
    "start_wbmc": (),
    "hold": ("joints", "duration"),
}


def _event(
    ctx: _Ctx,
    path: FieldPath,
    value: Any,
    duration: float,
    ee_sites: Sequence[str],
    names: Sequence[str],
) -> Event:
    if not isinstance(value, Mapping):
        raise ctx.fail(path, f"must be a table, got {_show(value)}", "a table with type and t")
    if "type" not in value:
        raise ctx.fail((*path, "type"), "missing required key", _choices(EVENT_TYPES))
    etype = _Enum(tuple(EVENT_TYPES)).check(ctx, (*path, "type"), value["type"])
    fields = _EVENT_FIELDS[etype]
    table = _table(ctx, path, value, ("type", "t", *fields), required=("type", "t", *fields))
    t = _Num(0.0, unit="s").check(ctx, (*path, "t"), table["t"])
    if t >= duration:
        raise ctx.fail(
            (*path, "t"),
            f"must be before the end of the scene (duration = {duration:g} s), got {t:g}",
            f"[0, {duration:g}) s",
        )
    p = path
    if etype == "push":
        return PushEvent(
            t=t,
            body=_name(ctx, (*p, "body"), table["body"], ctx.info.bodies, "body"),
            force=_Vec3("N").check(ctx, (*p, "force"), table["force"]),
            duration=_Num(0.0, lo_open=True, unit="s").check(
                ctx, (*p, "duration"), table["duration"]
            ),
        )
    if etype == "move_target":
        return MoveTargetEvent(
            t=t,
            site=_name(ctx, (*p, "site"), table["site"], ee_sites, "end-effector site"),
            target=_Vec3("m").check(ctx, (*p, "target"), table["target"]),
        )
    if etype == "set_weight":
        return SetWeightEvent(
            t=t,
            attractor=_name(ctx, (*p, "attractor"), table["attractor"], names, "attractor"),
            weight=_WEIGHT.check(ctx, (*p, "weight"), table["weight"]),
        )
    if etype == "switch":
        return SwitchEvent(
            t=t,
            attractor=_name(ctx, (*p, "attractor"), table["attractor"], names, "attractor"),
            enabled=_Bool().check(ctx, (*p, "enabled"), table["enabled"]),
        )
    if etype == "start_wbmc":
        return StartWbmcEvent(t=t)
    return HoldEvent(
        t=t,
        joints=_joint_list(ctx, (*p, "joints"), table["joints"]),
        duration=_Num(0.0, lo_open=True, unit="s").check(ctx, (*p, "duration"), table["duration"]),
    )


# --------------------------------------------------------------------------------------
# The scene
# --------------------------------------------------------------------------------------


@dataclass
class Scene:
    """A validated scene.

    Attributes:
        name, description: as in the file.
        keyframe: the start keyframe.
        duration: [s].
        wbmc_start: [s] when the WBMC takes over ``wbmc_joints``: the file's ``wbmc_start``,
            or an earlier ``start_wbmc`` event's t (0 when neither is given). Before it every
            joint is held by the joint PD plus gravity compensation.
        wbmc_joints: the joints the WBMC drives, in the model's order (``"all"`` resolved).
        effort_limit: [N m], every motor.
        gc_method: the projection of Eqs. 2-3 (``"eq2"``, ``"eq3"``, ``"kkt"``).
        hold: the joint PD's gains.
        attractors: the five attractors' configs, always all five, in the fixed order.
        end_effectors: by site; both hands always, then any other configured site.
        events: sorted by t (file order among equal t).
        path: the file it came from (None for in-memory data); source: the name in errors.
        model_joints: every actuated joint of the model it was checked against.
    """

    name: str
    keyframe: str
    duration: float
    description: str = ""
    wbmc_start: float = 0.0
    wbmc_joints: tuple[str, ...] = ()
    effort_limit: float = DEFAULT_EFFORT_LIMIT
    gc_method: str = "eq3"
    hold: HoldGains = field(default_factory=HoldGains)
    attractors: dict[str, AttractorConfig] = field(default_factory=dict)
    end_effectors: dict[str, AttractorConfig] = field(default_factory=dict)
    events: tuple[Event, ...] = ()
    path: Path | None = None
    source: str = "<scene>"
    model_joints: tuple[str, ...] = ()

    @property
    def attractor_names(self) -> tuple[str, ...]:
        """Names of :meth:`build_attractors`'s attractors, in order."""
        return (*self.attractors, *(f"ee_{site}" for site in self.end_effectors))

    @property
    def pd_joints(self) -> tuple[str, ...]:
        """Joints the WBMC never drives: held by the joint PD for the whole scene."""
        chosen = set(self.wbmc_joints)
        return tuple(j for j in self.model_joints if j not in chosen)

    def build_attractors(self, default_targets: Mapping[str, Any] | None = None) -> list[Attractor]:
        """Fresh attractors: min_eff, mom_j, lin_mom_com, ang_mom_com, jlim, ee_l_wrist,
        ee_r_wrist (then other configured sites).

        An attractor absent from the file keeps its dataclass defaults and is disabled. An end
        effector without a ``target`` gets ``default_targets[site]`` if given (the caller passes
        the hands' positions at the start), else zeros.
        """
        targets = default_targets or {}
        out = [cfg.build() for cfg in self.attractors.values()]
        out += [cfg.build(targets.get(site)) for site, cfg in self.end_effectors.items()]
        return out

    def events_of(self, cls: type) -> list[Any]:
        """The events of one type, in time order, e.g. ``scene.events_of(PushEvent)``."""
        return [e for e in self.events if isinstance(e, cls)]


_TOP_KEYS = (
    "name",
    "description",
    "keyframe",
    "duration",
    "wbmc_start",
    "wbmc_joints",
    "effort_limit",
    "gc_method",
    "hold",
    "attractors",
    "end_effectors",
    "events",
)
_REQUIRED = ("name", "keyframe", "duration")


def parse_scene(
    data: Any,
    source: str = "<scene>",
    model_info: ModelInfo | None = None,
    path: Path | None = None,
) -> Scene:
    """Validate a scene's data (a TOML document as a dict) into a :class:`Scene`.

    Raises:
        SceneError: on anything invalid, naming ``source`` and the dotted field.
    """
    ctx = _Ctx(source, model_info or default_model_info())
    info = ctx.info
    top = _table(ctx, (), data, _TOP_KEYS, required=_REQUIRED)

    name = _string(ctx, ("name",), top["name"], allow_empty=False)
    description = _string(ctx, ("description",), top.get("description", ""))
    keyframe = _name(ctx, ("keyframe",), top["keyframe"], info.keyframes, "keyframe")
    duration = _Num(0.0, lo_open=True, unit="s").check(ctx, ("duration",), top["duration"])
    wbmc_start_given = "wbmc_start" in top
    wbmc_start = 0.0
    if wbmc_start_given:
        wbmc_start = _Num(0.0, duration, unit="s").check(ctx, ("wbmc_start",), top["wbmc_start"])

    joints_value = top.get("wbmc_joints", "all")
    if isinstance(joints_value, str):
        if joints_value != "all":
            raise ctx.fail(
                ("wbmc_joints",),
                f'must be "all" or a list of joint names, got {_show(joints_value)}',
                '"all" or a list of ' + _choices(info.joints),
            )
        wbmc_joints = info.joints
    else:
        chosen = set(_joint_list(ctx, ("wbmc_joints",), joints_value))
        wbmc_joints = tuple(j for j in info.joints if j in chosen)

    effort_limit = _Num(0.0, lo_open=True, unit="N m").check(
        ctx, ("effort_limit",), top.get("effort_limit", DEFAULT_EFFORT_LIMIT)
    )
    gc_method = _Enum(GC_METHODS).check(ctx, ("gc_method",), top.get("gc_method", "eq3"))

    hold_table = _table(ctx, ("hold",), top.get("hold", {}), ("kp", "kd"))
    defaults = HoldGains()
    hold = HoldGains(
        kp=_Num(0.0, unit="N m/rad").check(ctx, ("hold", "kp"), hold_table.get("kp", defaults.kp)),
        kd=_Num(0.0, unit="N m s/rad").check(
            ctx, ("hold", "kd"), hold_table.get("kd", defaults.kd)
        ),
    )

    att_table = _table(
        ctx, ("attractors",), top.get("attractors", {}), ATTRACTOR_KINDS, what="attractor"
    )
    attractors: dict[str, AttractorConfig] = {}
    for kind in ATTRACTOR_KINDS:
        if kind in att_table:
            attractors[kind] = _attractor_config(
                ctx, ("attractors", kind), att_table[kind], kind, ATTRACTOR_PARAMS[kind], None
            )
        else:
            attractors[kind] = AttractorConfig(name=kind, enabled=False)

    ee_table = _table(
        ctx, ("end_effectors",), top.get("end_effectors", {}), info.ee_sites, what="site"
    )
    sites = [s for s in HAND_SITES if s in info.sites]
    sites += [s for s in info.ee_sites if s in ee_table and s not in sites]
    end_effectors: dict[str, AttractorConfig] = {}
    for site in sites:
        if site in ee_table:
            end_effectors[site] = _attractor_config(
                ctx,
                ("end_effectors", site),
                ee_table[site],
                f"ee_{site}",
                END_EFFECTOR_PARAMS,
                site,
            )
        else:
            end_effectors[site] = AttractorConfig(name=f"ee_{site}", enabled=False, site=site)

    names = (*attractors, *(f"ee_{s}" for s in end_effectors))
    raw_events = top.get("events", [])
    if not isinstance(raw_events, (list, tuple)):
        raise ctx.fail(
            ("events",), f"must be a list of tables, got {_show(raw_events)}", "[[events]] tables"
        )
    events = [
        _event(ctx, ("events", i), item, duration, tuple(end_effectors), names)
        for i, item in enumerate(raw_events)
    ]
    events.sort(key=lambda e: e.t)
    starts = [e.t for e in events if isinstance(e, StartWbmcEvent)]
    if starts:
        wbmc_start = min(starts) if not wbmc_start_given else min(wbmc_start, *starts)

    return Scene(
        name=name,
        keyframe=keyframe,
        duration=duration,
        description=description,
        wbmc_start=wbmc_start,
        wbmc_joints=wbmc_joints,
        effort_limit=effort_limit,
        gc_method=gc_method,
        hold=hold,
        attractors=attractors,
        end_effectors=end_effectors,
        events=tuple(events),
        path=path,
        source=source,
        model_joints=info.joints,
    )


def parse_scene_text(
    text: str,
    source: str = "<scene>",
    model_info: ModelInfo | None = None,
    path: Path | None = None,
) -> Scene:
    """Parse TOML text into a :class:`Scene` (syntax errors: "<file>: TOML syntax error: ...")."""
    try:
        data = tomllib.loads(text)
    except (ValueError, RecursionError) as exc:  # TOMLDecodeError is a ValueError
        raise SceneError(source, None, f"TOML syntax error: {exc}") from exc
    return parse_scene(data, source, model_info, path)


def load_scene(path: Path | str, model_info: ModelInfo | None = None) -> Scene:
    """Load and validate a scene file."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise SceneError(source, None, f"cannot read the file: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise SceneError(source, None, f"TOML syntax error: not UTF-8 ({exc.reason})") from exc
    return parse_scene_text(text, source, model_info, path)


def list_scenes(directory: Path | str = SCENES_DIR) -> list[Path]:
    """The ``*.toml`` scene files of ``directory``, sorted by name."""
    return sorted(Path(directory).glob("*.toml"))


def resolve_scene(name_or_path: str | Path, directory: Path | str = SCENES_DIR) -> Path:
    """A scene file from a path, or from a name in ``directory`` (``"reach"`` -> reach.toml)."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        return candidate
    found = Path(directory) / f"{name_or_path}.toml"
    if not found.exists():
        known = ", ".join(p.stem for p in list_scenes(directory))
        raise SceneError(str(name_or_path), None, "no such scene", known)
    return found


__all__ = [
    "ATTRACTOR_KINDS",
    "DEFAULT_SCENE",
    "EVENT_TYPES",
    "SCENES_DIR",
    "AttractorConfig",
    "Event",
    "HoldEvent",
    "HoldGains",
    "ModelInfo",
    "MoveTargetEvent",
    "PushEvent",
    "Scene",
    "SceneError",
    "SetWeightEvent",
    "StartWbmcEvent",
    "SwitchEvent",
    "default_model_info",
    "format_path",
    "list_scenes",
    "load_scene",
    "parse_scene",
    "parse_scene_text",
    "resolve_scene",
]
