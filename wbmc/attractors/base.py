"""The attractor interface, its registry and its parameter metadata.

An attractor is one dataclass in one file of ``wbmc/attractors/``::

    @dataclass
    class Probe(Attractor):
        \"\"\"Probe: damps every generalized velocity.\"\"\"
        kind: ClassVar[str] = "probe"
        label: ClassVar[str] = "Probe: velocity damping"
        gain: float = field(default=1.0, metadata={"lo": 0.0, "hi": 10.0, "unit": "1/s"})

        def generalized_force(self, state):
            return -self.gain * state.v

Defining the class registers it under ``kind`` (:func:`attractor_classes`); the package
imports every module of ``wbmc/attractors/``, so a new file is all it takes. The scene loader's
schema, the playground's panel, the figure's colours and the Rerun channels are all generated
from the class and its fields' metadata (:class:`Param`), the one place those facts live:

==============  =========================================================================
metadata key    meaning
==============  =========================================================================
``lo``, ``hi``  the allowed range of a number (or of each vector component, of each value
                of a joint table); None = unbounded. Default: ``lo = 0``, ``hi`` unbounded.
``lo_open``     ``lo`` itself is not allowed (``x > lo``); ``hi_open`` likewise for ``hi``
``integer``     only whole numbers (ints)
``unit``        the unit, e.g. ``"N m"`` (shown in errors and GUI labels)
``label``       the GUI label (default: the field name)
``log``         the GUI slider is logarithmic
``slider``      ``(lo, hi)``: the GUI slider's range when it differs from ``(lo, hi)``
                (e.g. an unbounded gain); the GUI refuses values outside it
``step``        the GUI slider's step
``choices``     the allowed strings of a string field (a dropdown)
``gui``         False: the scene may set it, the GUI does not show it
==============  =========================================================================

Field types come from the default: float (a number), bool, str (``choices``), a 3-vector
(``default_factory`` returning a length-3 array) or a ``{joint: number}`` table (a dict).
Each parameter's rule (:attr:`Param.rule`, a :mod:`wbmc.validation` rule) is derived from its
type and metadata here, in one place; the scene loader, :meth:`Attractor.validate` and
:meth:`Attractor.update`, the playground and ``wbmc tune`` all check values with it.
Fields declared with :func:`runtime` are the attractor's memory between ticks (caches, a
touchdown pose): not parameters, cleared by :meth:`Attractor.reset`.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np

from wbmc.validation import (
    Choice,
    Flag,
    JointTable,
    Number,
    Rule,
    Text,
    ValidationError,
    Vector,
    choices,
)

if TYPE_CHECKING:
    from wbmc.compiled import CompiledRobot, CompiledTick
    from wbmc.robot_size import RobotSize
    from wbmc.state import RobotState
    from wbmc.stepping.steps import StepLimits

ParamKind = Literal["number", "bool", "choice", "string", "vector", "joint_map"]

# Matplotlib's default cycle: the colour of an attractor that names none (by registry order).
_FALLBACK_COLORS = (
    "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b",
    "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#d62728",
)  # fmt: skip


def param(
    default: Any = dataclasses.MISSING,
    *,
    default_factory: Callable[[], Any] | Any = dataclasses.MISSING,
    **metadata: Any,
) -> Any:
    """A dataclass field with parameter metadata (keys: see the module docstring)."""
    unknown = set(metadata) - set(Param.KEYS)
    if unknown:
        raise TypeError(f"unknown parameter metadata {sorted(unknown)}; allowed: {Param.KEYS}")
    if default_factory is not dataclasses.MISSING:
        return field(default_factory=default_factory, metadata=metadata)
    return field(default=default, metadata=metadata)


def runtime(factory: Callable[[], Any], *, cache: bool = False) -> Any:
    """A field for the attractor's memory between ticks: not a parameter (no scene key, no GUI
    control), reset to ``factory()`` by :meth:`Attractor.reset`. ``cache``: only a cache of
    values computed from the parameters (the history need not keep it)."""
    return field(
        default_factory=factory, init=False, repr=False, compare=False,
        metadata={"runtime": True, "cache": cache},
    )  # fmt: skip


@dataclass(frozen=True)
class Param:
    """One parameter of an attractor class: its field, type and metadata, resolved."""

    KEYS: ClassVar[tuple[str, ...]] = (
        "lo",
        "hi",
        "lo_open",
        "hi_open",
        "integer",
        "unit",
        "label",
        "log",
        "slider",
        "step",
        "choices",
        "gui",
    )

    name: str
    kind: ParamKind
    default: Any
    lo: float | None = 0.0
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    unit: str = ""
    label: str = ""
    log: bool = False
    slider: tuple[float, float] | None = None
    step: float | None = None
    choices: tuple[str, ...] = ()
    gui: bool = True

    @property
    def gui_label(self) -> str:
        text = self.label or self.name
        return f"{text} [{self.unit}]" if self.unit and "[" not in text else text

    @property
    def gui_range(self) -> tuple[float, float] | None:
        """The slider's range: ``slider`` or the finite ``(lo, hi)``; None when unbounded."""
        if self.slider is not None:
            return (float(self.slider[0]), float(self.slider[1]))
        if self.lo is not None and self.hi is not None:
            return (float(self.lo), float(self.hi))
        return None

    @property
    def number(self) -> Number:
        """The range of a number (of each vector component, of each joint table value)."""
        return Number(self.lo, self.hi, self.lo_open, self.hi_open, self.unit, self.integer)

    @cached_property
    def rule(self) -> Rule:
        """What the parameter may be (:mod:`wbmc.validation`), from its type and metadata: the
        one place every check of an attractor's value comes from."""
        if self.kind == "number":
            return self.number
        if self.kind == "bool":
            return Flag()
        if self.kind == "choice":
            return Choice(self.choices)
        if self.kind == "string":
            return Text()
        if self.kind == "vector":
            return Vector.of(self.number, n=len(self.default))
        return JointTable(self.number)

    def interval(self) -> str:
        """``[0, 10] 1/s`` style text of the allowed range."""
        return self.number.interval()

    def check(self, value: Any) -> str | None:
        """None when ``value`` is allowed, else what is wrong and what is allowed."""
        try:
            self.rule.check(value, (self.name,))
        except ValidationError as exc:
            return exc.detail
        return None

    def kept(self, checked: Any) -> Any:
        """A checked value as the attractor keeps it (a vector: a float array)."""
        return np.array(checked, dtype=float) if self.kind == "vector" else checked


def _param_of(f: dataclasses.Field) -> Param:
    meta = dict(f.metadata)
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        raise TypeError(f"attractor parameter {f.name!r} needs a default")
    if "choices" in meta:
        kind: ParamKind = "choice"
        meta["choices"] = tuple(meta["choices"])
    elif isinstance(default, (bool, np.bool_)):
        kind = "bool"
    elif isinstance(default, str):
        kind = "string"
    elif isinstance(default, Mapping):
        kind = "joint_map"
    elif isinstance(default, (np.ndarray, list, tuple)):
        kind = "vector"
        meta.setdefault("lo", None)  # a vector component is signed unless the field says
    elif isinstance(default, (int, float)):
        kind = "number"
    else:
        raise TypeError(
            f"attractor parameter {f.name!r}: unsupported default {default!r} (a number, bool, "
            "str, 3-vector or {joint: number} table)"
        )
    known = {k: meta[k] for k in Param.KEYS if k in meta}
    return Param(name=f.name, kind=kind, default=default, **known)


_REGISTRY: dict[str, type[Attractor]] = {}
_EPOCH = [0]  # assignments to any attractor so far (a cheap "did anything change" test)


def assignments() -> int:
    """How many assignments any attractor has had (grows with every one)."""
    return _EPOCH[0]


_PARAMS: dict[type, tuple[Param, ...]] = {}  # each class's resolved parameters
_TABLE_PARAMS: dict[type, tuple[str, ...]] = {}  # each class's {joint: value} parameters


@dataclass
class Attractor(ABC):
    """An attractor (paper Sec. II): ``tau_k = P f_k(q, v)``, weighted by ``weight`` in Eq. 1.

    Subclasses implement :meth:`generalized_force` (nv, pinocchio coordinates); the default
    :meth:`torque` projects it through the contact-consistent P of the tick. Joint-space
    attractors (JLim) override :meth:`torque` instead.

    Class attributes (not parameters):
        kind: the registry key, the scene table ``[attractors.<kind>]`` and the name in plots.
        label: a line a teacher reads (GUI panel title, figure legend).
        short: a short legend name (default: ``kind``).
        color: the plot colour, one for the GUI, the figure and Rerun.
        order: where it comes in lists (the paper's order for the built-in ones).
        per_site: one instance per model site (an end effector), configured in the scene's
            ``[end_effectors.<site>]`` tables; the class then has a ``site`` field.

    Attributes:
        weight: the attractor's weight in the sum of Eq. 1 (dimensionless, >= 0).
        enabled: an off attractor contributes zero torque and costs nothing.
    """

    kind: ClassVar[str] = ""
    label: ClassVar[str] = ""
    short: ClassVar[str] = ""
    color: ClassVar[str] = ""
    order: ClassVar[float] = 100.0
    # torque() and limit_total() take the compiled tick's light state as it comes (q, v, hg,
    # com_world, contacts, time; ``full()`` for the rest): a Python-only attractor that is
    # idle most ticks then costs the compiled tick no Python state (stepping)
    reads_compiled_state: ClassVar[bool] = False
    per_site: ClassVar[bool] = False
    requires_soles: ClassVar[bool] = False  # only for a robot standing on soles (6D feet)
    requires_feet: ClassVar[bool] = False  # only for a floating base on feet (soles, points)
    requires_points: ClassVar[bool] = False  # only for a floating base on point feet alone
    init_points_only: ClassVar[bool] = False  # in a ``wbmc init`` scene only on point feet
    # ``wbmc init`` sets its ``site`` to a site of the root body (none there: not in the scene)
    init_root_site: ClassVar[bool] = False
    equation: ClassVar[str] = ""  # its law in plain text, for the GUI (e.g. "f = -k M v")
    summary: ClassVar[str] = ""  # one plain sentence of what it does, for the GUI
    # a robot brought in from its model alone (``wbmc init``, :mod:`wbmc.bringup`): whether its
    # scene has this attractor (a per-site one: on each hand), whether ``--tune`` varies its
    # weight, the comment on its table (default: ``label``) and on a field (default: its unit)
    in_init_scene: ClassVar[bool] = False
    init_tuned: ClassVar[bool] = False
    init_comment: ClassVar[str] = ""
    init_notes: ClassVar[Mapping[str, str]] = {}

    weight: float = param(1.0, lo=0.0, log=True, slider=(1e-3, 10.0), label="weight")
    enabled: bool = param(True, label="enabled")

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("kind")
        if not kind:
            return  # an intermediate base class: not registered
        if not kind.replace("_", "").isalnum():
            raise TypeError(f"{cls.__name__}.kind {kind!r} must be [A-Za-z0-9_]+")
        old = _REGISTRY.get(kind)
        if old is not None and old.__qualname__ != cls.__qualname__:
            raise TypeError(f"attractor kind {kind!r} is already {old.__module__}.{old.__name__}")
        _REGISTRY[kind] = cls

    # --- identity -----------------------------------------------------------------------
    @property
    def name(self) -> str:
        """Stable identifier, used in plots and Rerun paths (``/tau/<name>/<joint>``): the
        kind, or ``<kind>_<site>`` for a per-site attractor (:func:`site_attractor_name`)."""
        if self.per_site:
            return site_attractor_name(str(getattr(self, "site", "")), type(self))
        return self.kind

    @classmethod
    def params(cls) -> tuple[Param, ...]:
        """Every parameter (``weight`` and ``enabled`` first), with its metadata (resolved once
        per class)."""
        found = _PARAMS.get(cls)
        if found is None:
            found = tuple(_param_of(f) for f in dataclasses.fields(cls) if _is_param(cls, f))
            _PARAMS[cls] = found
        return found

    @classmethod
    def table_params(cls) -> tuple[str, ...]:
        """The names of the parameters that are ``{joint: value}`` tables (dicts, editable in
        place: what a version does not see), resolved once per class."""
        found = _TABLE_PARAMS.get(cls)
        if found is None:
            found = _TABLE_PARAMS[cls] = tuple(
                p.name for p in cls.params() if p.kind == "joint_map"
            )
        return found

    @classmethod
    def default_value(cls, name: str) -> Any:
        """The default of parameter ``name`` (COMAN's value, for the built-in attractors)."""
        for p in cls.params():
            if p.name == name:
                return p.default
        raise KeyError(f"{cls.kind}: no parameter {name!r}")

    @classmethod
    def own_params(cls) -> tuple[Param, ...]:
        """The parameters a scene table may set besides ``weight`` and ``enabled``."""
        return tuple(p for p in cls.params() if p.name not in ("weight", "enabled"))

    def values(self) -> dict[str, Any]:
        """The current parameter values as plain Python (floats, str, tuples, dicts): a copy
        safe to hand to another thread. A value of the wrong type (set from code) is given
        as its repr, never raised on."""
        out: dict[str, Any] = {}
        for p in self.params():
            value = getattr(self, p.name)
            try:
                if p.kind == "vector":
                    value = tuple(float(x) for x in np.asarray(value, dtype=float))
                elif p.kind == "joint_map":
                    value = {str(k): float(x) for k, x in value.items()}
                elif p.kind == "number":
                    value = float(value)
                elif p.kind == "bool":
                    value = bool(value)
                elif not isinstance(value, str):
                    value = repr(value)
            except (TypeError, ValueError, AttributeError):
                value = repr(value)
            out[p.name] = value
        if self.per_site:
            out["site"] = str(getattr(self, "site", ""))
        return out

    @classmethod
    def scaled(cls, robot: RobotSize) -> dict[str, Any]:
        """The parameters a scene ``wbmc init`` writes gives this attractor on ``robot``
        (:class:`~wbmc.robot_size.RobotSize`), scaled from COMAN's (the defaults, the paper's
        robot) by the rule the class states; a field left out keeps its default. Default:
        nothing scaled, every field keeps its default. :mod:`wbmc.bringup.scaling` sums the
        rules up."""
        return {}

    # --- changes, for the compiled tick -------------------------------------------------
    def __setattr__(self, name: str, value: Any) -> None:
        """Every assignment bumps :attr:`version` (the compiled tick repacks an attractor's
        parameters only when it changed). Vector parameters are stored as read-only copies:
        change them by assignment (``ee.target = x``) or :meth:`update`, never in place."""
        self._keep(name, value)
        self._bump()

    def _keep(self, name: str, value: Any) -> None:
        if isinstance(value, np.ndarray) and not name.startswith("_"):
            value = np.array(value, dtype=float)
            value.setflags(write=False)
        object.__setattr__(self, name, value)

    def _bump(self) -> None:
        object.__setattr__(self, "_version", self.__dict__.get("_version", 0) + 1)
        _EPOCH[0] += 1

    @property
    def version(self) -> int:
        """A counter of changes to this attractor's fields (assignments and updates)."""
        return self.__dict__.get("_version", 0)

    def update(self, **fields: Any) -> None:
        """Set parameters, all or none: every field is checked first (a name that is not a
        parameter, or a value its rule refuses, raises :class:`~wbmc.validation.
        ValidationError` naming ``<name>.<field>`` and what is allowed, and nothing changes),
        then all are assigned and :attr:`version` moves once, e.g.
        ``sim.attractor("probe").update(gain=5.0, weight=2.0)``."""
        params = {p.name: p for p in self.params()}
        kept: dict[str, Any] = {}
        for key, value in fields.items():
            p = params.get(key)
            if p is None:
                raise ValidationError((self.name, key), "unknown field", choices(params))
            kept[key] = p.kept(p.rule.check(value, (self.name, key)))
        for key, value in kept.items():
            self._keep(key, value)
        if kept:
            self._bump()

    def compiled_params(self, robot: CompiledRobot) -> np.ndarray | None:
        """The parameters packed for the C++ twin of this attractor (``cpp/attractors/``), or
        None: no compiled twin, the torque is computed in Python. A class that overrides
        :meth:`torque` or :meth:`generalized_force` without overriding this is Python-only."""
        return None

    # --- lifecycle ----------------------------------------------------------------------
    def validate(self) -> None:
        """Raise :class:`~wbmc.validation.ValidationError` (a ``ValueError``) naming the first
        parameter its rule refuses, e.g. ``mom_j.gain: must be a finite number >= 0, got -1.0;
        allowed: [0, inf) 1/s``."""
        for p in self.params():
            p.rule.check(getattr(self, p.name), (self.name, p.name))

    def reset(self) -> None:
        """Forget the memory between ticks (every :func:`runtime` field back to its default)."""
        for f in dataclasses.fields(self):
            if f.metadata.get("runtime"):
                setattr(self, f.name, f.default_factory())  # type: ignore[misc]

    # --- the torque ---------------------------------------------------------------------
    @abstractmethod
    def generalized_force(self, state: RobotState) -> np.ndarray:
        """The attractor's generalized force f (nv), before weighting."""

    def torque(self, state: RobotState) -> np.ndarray:
        """Joint torques (n) [N m] before weighting: ``P f`` (Eq. 16's form for every attractor)."""
        return state.project(self.generalized_force(state))

    def released_sites(self) -> tuple[str, ...]:
        """Contact sites this attractor takes out of the supports from the next tick (a swing
        foot): the controller drops them from the contact set and reports them as
        touching, so FootLanding remembers their pose instead of pulling them back. Asked
        only while the attractor is on. Default: none."""
        return ()

    def limit_total(self, state: RobotState, tau_total: np.ndarray) -> np.ndarray:
        """The total torque (n) [N m] limited to what the supports can push, after the sum of
        Eq. 1 (a swing foot's stance sole). The controller books the change on this
        attractor's row, so the rows still add up to the total. Asked only while the
        attractor is on. Default: ``tau_total`` itself (no limit)."""
        return tau_total

    # --- what the set, the compiled tick and the tools may ask (defaults: nothing) -------
    def bind(self, members: tuple[Attractor, ...]) -> None:
        """Called each time a set is made of this attractor and ``members`` (itself among
        them, :class:`~wbmc.attractors.attractor_set.AttractorSet`): an attractor that works
        with another finds it here (MinEff its JLim). Default: it needs none."""
        return None

    def joint_thresholds(self, state: RobotState) -> tuple[np.ndarray, np.ndarray] | None:
        """The (lower, upper) joint angles [rad] (n) this attractor keeps the joints within,
        for figures; None: it guards none (the default)."""
        return None

    def step_limits(self) -> StepLimits | None:
        """Where a step of this attractor may land (a stepping attractor); None: it takes no
        steps (the default)."""
        return None

    def overlay(self) -> dict[str, Any] | None:
        """What the page draws on the floor for this attractor (a stepping attractor's capture
        point, region and footstep: copies); None: nothing (the default)."""
        return None

    @property
    def steps_taken(self) -> int:
        """Steps this attractor completed since the last reset (0: it takes none)."""
        return 0

    # the compiled tick's questions (wbmc.compiled): whether its C++ twin reads the tick's
    # time, whether that twin can run on a robot, and the tick and slot that run it
    compiled_reads_time: ClassVar[bool] = False

    def compiles_for(self, robot: CompiledRobot) -> bool:
        """Whether the C++ twin (``compiled_params``) can run on this robot. Default: yes."""
        return True

    def link_compiled(self, tick: CompiledTick, slot: int) -> None:
        """Called by the compiled tick that runs this attractor in ``slot`` (an attractor whose
        memory then lives in C++ reads it from there). Default: nothing to link."""
        return None


def _is_param(cls: type, f: dataclasses.Field) -> bool:
    return f.init and not f.metadata.get("runtime") and not (cls.per_site and f.name == "site")


# --- the registry ---------------------------------------------------------------------------
def attractor_classes() -> tuple[type[Attractor], ...]:
    """Every registered attractor class, in ``order`` (then kind)."""
    return tuple(sorted(_REGISTRY.values(), key=lambda c: (c.order, c.kind)))


def attractor_class(kind: str) -> type[Attractor]:
    try:
        return _REGISTRY[kind]
    except KeyError:
        raise KeyError(f"no attractor kind {kind!r}; registered: {sorted(_REGISTRY)}") from None


def kinds(per_site: bool = False) -> tuple[str, ...]:
    """The registered kinds configured per scene (``per_site=False``) or per site."""
    return tuple(c.kind for c in attractor_classes() if c.per_site == per_site)


def site_class() -> type[Attractor]:
    """The per-site attractor class (the end effector) the scene's end-effector tables use."""
    found = [c for c in attractor_classes() if c.per_site]
    if len(found) != 1:
        raise TypeError(f"expected one per-site attractor class, have {found}")
    return found[0]


def site_attractor_name(site: str, cls: type[Attractor] | None = None) -> str:
    """The name of the per-site attractor on ``site``: ``<kind>_<site>`` (``ee_r_wrist``),
    the kind being ``cls``'s (default: :func:`site_class`'s). The one place the name is made."""
    return f"{(cls or site_class()).kind}_{site}"


def color_of(name: str) -> str:
    """The plot colour of an attractor name (``kind`` or ``<kind>_<site>``), hex ``#rrggbb``.

    Per-site instances get shades of their class's colour; a class without a colour gets one
    from a fixed cycle by registry position."""
    classes = attractor_classes()
    for i, cls in enumerate(classes):
        if name == cls.kind or (cls.per_site and name.startswith(cls.kind + "_")):
            base = cls.color or _FALLBACK_COLORS[i % len(_FALLBACK_COLORS)]
            if cls.per_site and name != cls.kind:
                return _shade(base, name)
            return base
    return "#7f7f7f"


def label_of(name: str) -> str:
    """The short legend name of an attractor name (``MinEff``, ``EEff r_wrist``)."""
    for cls in attractor_classes():
        if name == cls.kind:
            return cls.short or cls.kind
        if cls.per_site and name.startswith(cls.kind + "_"):
            return f"{cls.short or cls.kind} {name[len(cls.kind) + 1 :]}"
    return name


def _shade(hex_color: str, key: str) -> str:
    """A lighter or darker variant of a colour, fixed per ``key`` (a site's instance)."""
    r, g, b = (int(hex_color[i : i + 2], 16) for i in (1, 3, 5))
    f = (0.65, 1.0, 1.35, 0.85, 1.2)[sum(map(ord, key)) % 5]
    return "#" + "".join(f"{min(255, int(c * f)):02x}" for c in (r, g, b))


@contextmanager
def registered(*classes: type[Attractor]) -> Iterator[None]:
    """Keep attractor classes registered only inside the block (for tests and notebooks): the
    registry is restored on exit."""
    saved = dict(_REGISTRY)
    try:
        for cls in classes:
            _REGISTRY[cls.kind] = cls
        yield
    finally:
        _REGISTRY.clear()
        _REGISTRY.update(saved)
