"""One validation engine: what a number, vector, choice, flag or joint table may be, and the
message when it is not.

Every check of a value in the project goes through a rule of this module: the scene loader
(:mod:`wbmc.scene`), :meth:`wbmc.attractors.Attractor.validate` and
:meth:`~wbmc.attractors.Attractor.update`, the playground's GUI checks and ``wbmc tune``'s spec.
A rule's ``check(value, path)`` returns the value as it is kept (a float, a tuple of floats,
a ``{joint: float}`` dict, ...) or raises :class:`ValidationError` naming the field and saying
what was given and what is allowed, e.g.::

    attractors.mom_j.gain: must be a finite number >= 0, got -1.0; allowed: [0, inf) 1/s

==============  ============================================================================
rule            allows
==============  ============================================================================
``Number``      a finite real (not a bool) in ``[lo, hi]`` (either end open or absent); with
                ``integer``, an int
``Vector``      ``n`` finite numbers (list, tuple or 1-D array), each in the ``Number`` range
``Choice``      one string of ``options``
``Flag``        ``true`` or ``false``
``Text``        a string (``allow_empty=False``: with a non-blank character)
``JointTable``  ``{joint: number}``, the keys among ``joints`` (None: any name), the values
                each checked by ``value``
==============  ============================================================================

This module imports nothing of the project (numpy only).
"""

from __future__ import annotations

import json
import math
import numbers
import re
import reprlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

FieldPath = tuple[str | int, ...]  # a field's path: table keys and list indices

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_short_repr = reprlib.Repr()
_short_repr.maxstring = 40
_short_repr.maxother = 40
_short_repr.maxlist = 4
_short_repr.maxdict = 4
_short_repr.maxlevel = 2


def show(value: Any) -> str:
    """A short, safe repr of a (possibly huge or odd) value for an error message (a numpy
    scalar as the Python number it holds: ``nan``, not ``np.float64(nan)``)."""
    if isinstance(value, np.generic):
        value = value.item()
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


def choices(names: Iterable[str]) -> str:
    """``"a", "b"``: names for an "allowed" text."""
    return ", ".join(json.dumps(n) for n in names)


class ValidationError(ValueError):
    """A value a rule does not allow: ``"<field>: <problem>; allowed: <allowed>"``.

    Attributes:
        path: the field's path (keys and indices), e.g. ``("probe", "gain")``.
        field: the path as text, e.g. ``probe.gain``.
        problem: what is wrong, ending with what was given (``must be ..., got -1.0``).
        allowed: what is allowed (``[0, inf) 1/s``; "" when not applicable).
    """

    def __init__(self, path: FieldPath, problem: str, allowed: str = "") -> None:
        self.path = tuple(path)
        self.field = format_path(self.path)
        self.problem = problem
        self.allowed = allowed
        super().__init__(f"{self.field}: {self.detail}")

    @property
    def detail(self) -> str:
        """The message without the field: ``<problem>; allowed: <allowed>``."""
        return f"{self.problem}; allowed: {self.allowed}" if self.allowed else self.problem


class Rule(Protocol):
    """What a value may be: :meth:`check` returns it as kept, or raises
    :class:`ValidationError`."""

    def check(self, value: Any, path: FieldPath = ()) -> Any: ...


def _g(x: float) -> str:
    return f"{x:g}"


def real(value: Any) -> float | None:
    """``value`` as a float if it is a real number (not a bool), else None; huge ints -> inf."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    try:
        return float(value)
    except (OverflowError, ValueError, TypeError):
        return math.inf


@dataclass(frozen=True)
class Number:
    """A finite real number (TOML ints accepted, booleans refused) in a range.

    Attributes:
        lo, hi: the bounds (None: unbounded on that side).
        lo_open, hi_open: the bound itself is not allowed (``x > lo``, ``x < hi``).
        unit: shown after the interval (``[0, 10] 1/s``).
        integer: only ints (not floats, not bools); the value is kept as an int.
        floor: 0 (off) or at least this (a knob with a physical floor: a quantum of 1e-320
            rad would overflow the model's arithmetic); None: no floor.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    integer: bool = False
    floor: float | None = None

    def contains(self, x: float) -> bool:
        """Whether the number ``x`` is allowed (finite and within the bounds)."""
        if not math.isfinite(x):
            return False
        if self.floor is not None and x != 0 and abs(x) < self.floor:
            return False
        if self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo):
            return False
        return self.hi is None or (x < self.hi if self.hi_open else x <= self.hi)

    def interval(self) -> str:
        """``[0, 10] 1/s`` style text of the allowed range."""
        lo = "-inf" if self.lo is None else _g(self.lo)
        hi = "inf" if self.hi is None else _g(self.hi)
        left = "(" if self.lo is None or self.lo_open else "["
        right = ")" if self.hi is None or self.hi_open else "]"
        if self.floor is not None and (self.lo or 0.0) <= 0.0:
            left, lo = "[", _g(self.floor)
            return f"0 or {left}{lo}, {hi}{right}" + (f" {self.unit}" if self.unit else "")
        return f"{left}{lo}, {hi}{right}" + (f" {self.unit}" if self.unit else "")

    def requirement(self) -> str:
        """``must be a finite number >= 0`` style text (no unit: the interval has it)."""
        lo_op, hi_op = (">" if self.lo_open else ">="), ("<" if self.hi_open else "<=")
        if self.lo is not None and self.hi is not None:
            if self.lo_open or self.hi_open:
                need = f"{lo_op} {_g(self.lo)} and {hi_op} {_g(self.hi)}"
            else:
                need = f"in [{_g(self.lo)}, {_g(self.hi)}]"
        elif self.lo is not None:
            need = f"{lo_op} {_g(self.lo)}"
        elif self.hi is not None:
            need = f"{hi_op} {_g(self.hi)}"
        else:
            need = ""
        what = "an integer" if self.integer else "a finite number"
        if self.floor is not None:
            return f"must be 0 (off) or {what} in {self.interval().removeprefix('0 or ')}"
        return f"must be {what} {need}".rstrip()

    def check(self, value: Any, path: FieldPath = ()) -> float:
        if self.integer:
            ok = isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
            if ok and self._in_bounds(value):
                return int(value)  # type: ignore[return-value]
        else:
            x = real(value)
            if x is not None and self.contains(x):
                return x
        raise ValidationError(path, f"{self.requirement()}, got {show(value)}", self.interval())

    def _in_bounds(self, n: numbers.Integral) -> bool:
        """An int within the bounds (compared exactly, however large)."""
        if self.lo is not None and (n <= self.lo if self.lo_open else n < self.lo):
            return False
        return self.hi is None or (n < self.hi if self.hi_open else n <= self.hi)


@dataclass(frozen=True)
class Vector:
    """Exactly ``n`` finite numbers (a list, tuple or 1-D numpy array), each in the range of
    :attr:`component`; kept as a tuple of floats.

    Attributes:
        n: the length.
        lo, hi, lo_open, hi_open: each component's range (None: unbounded).
        unit: each component's unit.
        frame: the frame the components are in (shown in the allowed text; "" for none).
    """

    n: int = 3
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    frame: str = "world"

    @classmethod
    def of(cls, component: Number, n: int = 3, frame: str = "world") -> Vector:
        """The vector whose components are each allowed by ``component``."""
        c = component
        return cls(n, c.lo, c.hi, c.lo_open, c.hi_open, c.unit, frame)

    @property
    def component(self) -> Number:
        return Number(self.lo, self.hi, self.lo_open, self.hi_open, self.unit)

    @property
    def bounded(self) -> bool:
        return self.lo is not None or self.hi is not None

    def allowed(self) -> str:
        names = "[x, y, z]" if self.n == 3 else f"{self.n} components"
        text = f"{names} of finite numbers"
        if self.bounded:
            text += f", each in {Number(self.lo, self.hi, self.lo_open, self.hi_open).interval()}"
        if self.unit:
            text += f", {self.frame} frame [{self.unit}]" if self.frame else f" [{self.unit}]"
        return text

    def check(self, value: Any, path: FieldPath = ()) -> tuple[float, ...]:
        items = list(value) if isinstance(value, np.ndarray) and value.ndim == 1 else value
        if not isinstance(items, (list, tuple)) or len(items) != self.n:
            problem = f"must be a list of {self.n} finite numbers, got {show(value)}"
            raise ValidationError(path, problem, self.allowed())
        out = []
        for i, item in enumerate(items):
            x = real(item)
            if x is None or not math.isfinite(x):
                problem = f"must be a finite number, got {show(item)}"
                raise ValidationError((*path, i), problem, self.allowed())
            if self.bounded:
                x = self.component.check(item, (*path, i))
            out.append(x)
        return tuple(out)


@dataclass(frozen=True)
class Choice:
    """One string of ``options``."""

    options: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", tuple(self.options))

    def check(self, value: Any, path: FieldPath = ()) -> str:
        if not isinstance(value, str) or value not in self.options:
            problem = f"must be one of the choices, got {show(value)}"
            raise ValidationError(path, problem, choices(self.options))
        return value


@dataclass(frozen=True)
class Flag:
    """``true`` or ``false`` (a bool; 0 and 1 are refused)."""

    def check(self, value: Any, path: FieldPath = ()) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ValidationError(path, f"must be a boolean, got {show(value)}", "true, false")
        return bool(value)


@dataclass(frozen=True)
class Text:
    """Any string (``allow_empty=False``: one with a non-blank character)."""

    allow_empty: bool = True

    def check(self, value: Any, path: FieldPath = ()) -> str:
        if not isinstance(value, str) or (not self.allow_empty and not value.strip()):
            need = "a string" if self.allow_empty else "a non-empty string"
            raise ValidationError(path, f"must be {need}, got {show(value)}", need)
        return value


@dataclass(frozen=True)
class JointTable:
    """A table ``{<joint name>: <number>}``; kept as a dict of floats.

    Attributes:
        value: the rule of each value.
        joints: the allowed joint names (None: any string; the scene loader gives the model's).
    """

    value: Number = field(default_factory=Number)
    joints: tuple[str, ...] | None = None

    def check(self, value: Any, path: FieldPath = ()) -> dict[str, float]:
        names = choices(self.joints) if self.joints is not None else "joint names"
        if not isinstance(value, Mapping):
            allowed = f"a table of joints, each a number in {self.value.interval()}"
            raise ValidationError(path, f"must be a table, got {show(value)}", allowed)
        for key in value:
            if not isinstance(key, str):
                raise ValidationError(path, f"joints must be strings, got {show(key)}", names)
            if self.joints is not None and key not in self.joints:
                raise ValidationError((*path, key), "unknown joint", names)
        return {key: self.value.check(x, (*path, key)) for key, x in value.items()}


__all__ = [
    "Choice",
    "FieldPath",
    "Flag",
    "JointTable",
    "Number",
    "Rule",
    "Text",
    "ValidationError",
    "Vector",
    "choices",
    "format_path",
    "real",
    "show",
]
