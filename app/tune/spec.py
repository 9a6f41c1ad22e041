"""A tuning spec (TOML), checked before any trial starts; every error names the field.

Example (``tune/quick.toml``)::

    name = "quick"
    scene = "stand"                  # the base scene: a name in scenes/ or a file
    trials = 8                       # [1, 10000] (grid: the product of points, same cap)
    search = "random"                # random | grid | optuna (a model-based searcher)
    seed = 0
    pareto = ["push_survival", "resting_effort"]   # two scores for the Pareto plot

    [[vary]]
    field = "mom_j.weight"           # <attractor>.<number parameter>
    lo = 0.3
    hi = 3.0
    log = true                       # default: true for weights
    points = 3                       # grid only

    [objective]                      # sum of weight * score (wbmc.scores.SCORES)
    push_survival = 1.0
    resting_effort = -0.002

    [episodes]                       # wbmc.scores.EpisodeSettings
    push_directions = [0.0, 180.0]
    bisection_iters = 3

Robust tuning (``tune/robust.toml``): with an ``[episodes.impairments]`` table every trial's
scores are the means over ``samples`` copies of the scene with realism knobs
(:mod:`wbmc.realism`) drawn per sample, the same draws for every trial::

    [episodes.impairments]
    samples = 3                      # [1, 100]
    seed = 0                         # sample i: knobs drawn from (seed, i), realism seed + i
    torque_bandwidth_hz = [30.0, 200.0]   # uniform in [lo, hi] (each in the knob's range)
    mass_error = 0.2                      # or one number: every sample the same
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import numpy as np

from wbmc.attractors import attractor_class
from wbmc.realism import REALISM_RULES, RealismSettings
from wbmc.scene import SceneError, load_scene, resolve_scene
from wbmc.scores import SCORES, EpisodeSettings
from wbmc.validation import (
    Choice,
    FieldPath,
    Flag,
    Number,
    Rule,
    ValidationError,
    choices,
    format_path,
    show,
)

SEARCHES = ("random", "grid", "optuna")
MAX_TRIALS = 10_000
_TOP = ("name", "scene", "trials", "search", "seed", "pareto", "vary", "objective", "episodes")
_VARY_KEYS = ("field", "lo", "hi", "log", "points")
_REAL = Number()  # any finite number
_TRIALS = Number(1, MAX_TRIALS, integer=True)
_SEED = Number(0, integer=True)
_POINTS = Number(2, 100, integer=True)
_BISECTION_ITERS = Number(1, 20, integer=True)
_POSITIVE = Number(0.0, lo_open=True)
_SAMPLES = Number(1, 100, integer=True)
_KNOBS = tuple(k for k in REALISM_RULES if k != "seed")  # what [episodes.impairments] draws


class SpecError(ValueError):
    """A bad spec: ``"<file>: <field>: <problem>; allowed: <what>"``."""


@dataclass(frozen=True)
class Vary:
    field: str  # "<attractor>.<parameter>"
    lo: float
    hi: float
    log: bool
    points: int = 3

    @property
    def attractor(self) -> str:
        return self.field.split(".", 1)[0]

    @property
    def parameter(self) -> str:
        return self.field.split(".", 1)[1]


@dataclass(frozen=True)
class Impairments:
    """``[episodes.impairments]``: the realism knobs a trial is scored under, drawn per sample.

    Sample ``i`` draws each knob uniform in its ``(lo, hi)`` (``lo == hi``: that value) from a
    generator seeded with ``(seed, i)``, and seeds its realism (the noise) with ``seed + i``:
    every trial is scored under the same samples (common random numbers), reproducibly."""

    samples: int
    seed: int
    ranges: tuple[tuple[str, float, float], ...]  # (knob, lo, hi), in the spec's order

    def draw(self, i: int) -> dict[str, float]:
        """Sample ``i``'s knobs ({"torque_bandwidth_hz": 87.3, ...})."""
        rng = np.random.default_rng([self.seed, i])
        return {k: lo if lo == hi else float(rng.uniform(lo, hi)) for k, lo, hi in self.ranges}

    def settings(self, base: RealismSettings) -> tuple[RealismSettings, ...]:
        """Every sample's realism: ``base`` (the scene's own ``[realism]``) with the drawn knobs
        and the sample's seed."""
        seed_hi = int(REALISM_RULES["seed"].hi or 0)
        return tuple(replace(base, **self.draw(i), seed=(self.seed + i) % (seed_hi + 1))
                     for i in range(self.samples))  # fmt: skip


@dataclass(frozen=True)
class Spec:
    name: str
    scene: Path
    trials: int
    search: str
    seed: int
    vary: tuple[Vary, ...]
    objective: dict[str, float]
    episodes: EpisodeSettings
    pareto: tuple[str, str] | None
    source: str
    impairments: Impairments | None = None  # robust tuning: scores averaged over samples

    @property
    def scores(self) -> tuple[str, ...]:
        """Every score a trial measures: the objective's, then the Pareto plot's."""
        extra = [s for s in (self.pareto or ()) if s not in self.objective]
        return (*self.objective, *extra)


def _fail(source: str, path: FieldPath, problem: str, allowed: str = "") -> SpecError:
    tail = f"; allowed: {allowed}" if allowed else ""
    return SpecError(f"{source}: {format_path(path)}: {problem}{tail}")


def _check(source: str, rule: Rule, path: FieldPath, value: Any) -> Any:
    """``rule.check(value)`` (the validation engine); its error becomes a :class:`SpecError`."""
    try:
        return rule.check(value, path)
    except ValidationError as exc:
        raise SpecError(f"{source}: {exc}") from None


def _vary(source: str, i: int, item: Any, names: dict, scene_name: str) -> Vary:
    """One ``[[vary]]`` table: a number parameter of an attractor of the scene, and a range
    inside that parameter's own (checked by the parameter's rule, :attr:`Param.rule`)."""
    where: FieldPath = ("vary", i)
    if not isinstance(item, dict):
        raise _fail(source, where, f"must be a table, got {show(item)}", choices(_VARY_KEYS))
    extra = sorted(set(item) - set(_VARY_KEYS))
    if extra:
        raise _fail(source, (*where, extra[0]), "unknown key", choices(_VARY_KEYS))
    fld = item.get("field")
    if not isinstance(fld, str) or fld.count(".") != 1:
        raise _fail(source, (*where, "field"), f"must be '<attractor>.<parameter>', got {fld!r}")
    att, par = fld.split(".")
    if att not in names:
        raise _fail(source, (*where, "field"), f"unknown attractor {att!r} in scene "
                    f"{scene_name!r}", ", ".join(names))  # fmt: skip
    params = {p.name: p for p in attractor_class(names[att].kind).params() if p.kind == "number"}
    if par not in params:
        raise _fail(source, (*where, "field"), f"{att!r} has no number parameter {par!r}",
                    ", ".join(params))  # fmt: skip
    lo = _check(source, _REAL, (*where, "lo"), item.get("lo"))
    hi = _check(source, _REAL, (*where, "hi"), item.get("hi"))
    if not lo < hi:
        raise _fail(source, where, f"empty range: lo = {lo:g} must be below hi = {hi:g}")
    rule = params[par].rule
    for key, x in (("lo", lo), ("hi", hi)):
        try:
            rule.check(x, (att, par))
        except ValidationError as exc:
            raise _fail(source, (*where, key), f"outside the range of {fld}: {exc.problem}",
                        exc.allowed) from None  # fmt: skip
    log = _check(source, Flag(), (*where, "log"), item.get("log", par == "weight"))
    if log and lo <= 0:
        raise _fail(source, (*where, "lo"), f"a log range needs lo > 0, got {lo:g}", "(0, inf)")
    points = _check(source, _POINTS, (*where, "points"), item.get("points", 3))
    return Vary(fld, lo, hi, log, points)


def grid_size(vary: tuple[Vary, ...] | list[Vary]) -> int:
    """A grid search's trials: the product of every varied field's ``points``."""
    size = 1
    for v in vary:
        size *= v.points
    return size


def _check_grid_size(source: str, vary: list[Vary]) -> None:
    """The trial cap holds for a grid too: its product of points is its trial count."""
    size = grid_size(vary)
    if size > MAX_TRIALS:
        product = " x ".join(str(v.points) for v in vary)
        big = max(range(len(vary)), key=lambda i: vary[i].points)
        raise _fail(source, ("vary", big, "points"), f"the grid's product of points is "
                    f"{product} = {size} trials, over the trial cap",
                    f"a product of at most {MAX_TRIALS} trials")  # fmt: skip


def _impairments(source: str, table: Any) -> Impairments:
    """``[episodes.impairments]``: ``samples``, ``seed`` and, per realism knob, one value or a
    ``[lo, hi]`` range, each checked by the knob's own rule (``wbmc.realism.REALISM_RULES``)."""
    where: FieldPath = ("episodes", "impairments")
    allowed = ", ".join(("samples", "seed", *_KNOBS))
    if not isinstance(table, dict):
        raise _fail(source, where, f"must be a table, got {show(table)}", allowed)
    ranges: list[tuple[str, float, float]] = []
    for key, value in table.items():
        path: FieldPath = (*where, key)
        if key in ("samples", "seed"):
            continue
        if key not in _KNOBS:
            raise _fail(source, path, "unknown key", allowed)
        rule = REALISM_RULES[key]
        if isinstance(value, list):
            if len(value) != 2:
                raise _fail(source, path, f"a range is [lo, hi], got {show(value)}")
            lo, hi = (float(_check(source, rule, (*path, j), x)) for j, x in enumerate(value))
            if lo > hi:
                raise _fail(source, path, f"empty range: lo = {lo:g} is above hi = {hi:g}")
            if key == "torque_bandwidth_hz" and lo == 0 < hi:
                raise _fail(source, (*path, 0), "a bandwidth range needs lo > 0 (0 means "
                            "ideal tracking, not the slowest motor)", "(0, 10000] Hz")  # fmt: skip
        else:
            lo = hi = float(_check(source, rule, path, value))
        ranges.append((key, lo, hi))
    if not ranges:
        raise _fail(source, where, "no realism knob to draw", ", ".join(_KNOBS))
    samples = _check(source, _SAMPLES, (*where, "samples"), table.get("samples", 4))
    seed = _check(source, REALISM_RULES["seed"], (*where, "seed"), table.get("seed", 0))
    return Impairments(samples=int(samples), seed=int(seed), ranges=tuple(ranges))


def _episodes(source: str, ep: Any) -> EpisodeSettings:
    if not isinstance(ep, dict):
        raise _fail(source, ("episodes",), f"must be a table, got {show(ep)}")
    known = {f.name: f for f in fields(EpisodeSettings)}
    kw: dict[str, Any] = {}
    for key, value in ep.items():
        path: FieldPath = ("episodes", key)
        if key == "impairments":
            continue  # parsed by _impairments
        if key not in known:
            raise _fail(source, path, "unknown key", ", ".join((*known, "impairments")))
        if key == "push_directions":
            if not isinstance(value, list) or not value:
                raise _fail(source, path, f"must be a non-empty list [deg], got {show(value)}")
            kw[key] = tuple(_check(source, Number(unit="deg"), (*path, i), v)
                            for i, v in enumerate(value))  # fmt: skip
        elif key == "bisection_iters":
            kw[key] = _check(source, _BISECTION_ITERS, path, value)
        else:
            kw[key] = _check(source, _POSITIVE, path, value)
    return EpisodeSettings(**kw)


def parse_spec(data: dict, source: str = "<spec>") -> Spec:
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise _fail(source, (unknown[0],), "unknown key", ", ".join(_TOP))
    for key in ("name", "scene", "vary", "objective"):
        if key not in data:
            raise _fail(source, (key,), "missing required key")
    name = data["name"]
    if not isinstance(name, str) or not name or not all(c.isalnum() or c in "_-" for c in name):
        raise _fail(source, ("name",), f"must be a name of [A-Za-z0-9_-], got {name!r}")
    try:
        scene_path = resolve_scene(str(data["scene"]))
        scene = load_scene(scene_path)
    except SceneError as exc:
        raise _fail(source, ("scene",), str(exc)) from None
    search = _check(source, Choice(SEARCHES), ("search",), data.get("search", "random"))
    trials = _check(source, _TRIALS, ("trials",), data.get("trials", 8))
    seed = _check(source, _SEED, ("seed",), data.get("seed", 0))

    names = {a.name: a for a in scene.build_attractors()}
    raw = data["vary"]
    if not isinstance(raw, list) or not raw:
        raise _fail(source, ("vary",), "must be a non-empty list of tables ([[vary]])")
    vary: list[Vary] = []
    for i, item in enumerate(raw):
        v = _vary(source, i, item, names, scene.name)
        if any(v.field == seen.field for seen in vary):
            raise _fail(source, ("vary", i, "field"), f"{v.field!r} is varied twice")
        vary.append(v)
    if search == "grid":
        _check_grid_size(source, vary)

    obj = data["objective"]
    if not isinstance(obj, dict) or not obj:
        raise _fail(source, ("objective",), "must be a non-empty table of score weights",
                    ", ".join(SCORES))  # fmt: skip
    objective = {}
    for score, weight in obj.items():
        if score not in SCORES:
            raise _fail(source, ("objective", score), "unknown score", ", ".join(SCORES))
        objective[score] = _check(source, _REAL, ("objective", score), weight)
    if all(w == 0 for w in objective.values()):
        raise _fail(source, ("objective",), "every weight is 0: nothing to optimise")

    pareto = data.get("pareto")
    if pareto is not None:
        if not (isinstance(pareto, list) and len(pareto) == 2 and all(s in SCORES for s in pareto)):
            raise _fail(source, ("pareto",), f"must be two score names, got {pareto!r}",
                        ", ".join(SCORES))  # fmt: skip
        pareto = (pareto[0], pareto[1])

    episodes = _episodes(source, data.get("episodes", {}))
    raw_impairments = data.get("episodes", {}).get("impairments")
    impairments = None if raw_impairments is None else _impairments(source, raw_impairments)
    return Spec(
        name=name, scene=scene_path, trials=trials, search=search, seed=seed, vary=tuple(vary),
        objective=objective, episodes=episodes, pareto=pareto, source=source,
        impairments=impairments,
    )  # fmt: skip


def load_spec(path: Path | str) -> Spec:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise SpecError(f"{path}: cannot read the file: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: TOML syntax error: {exc}") from None
    return parse_spec(data, str(path))


__all__ = [
    "MAX_TRIALS", "SEARCHES", "Impairments", "Spec", "SpecError", "Vary", "grid_size", "load_spec",
    "parse_spec",
]  # fmt: skip
