"""A tuning spec (TOML), checked before any trial starts; every error names the field.

Example (``tune/quick.toml``)::

    name = "quick"
    scene = "stand"                  # the base scene: a name in scenes/ or a file
    trials = 8                       # >= 1 (grid: the grid's size instead)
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from wbmc.attractors import attractor_class
from wbmc.scene import SceneError, load_scene, resolve_scene
from wbmc.scores import SCORES, EpisodeSettings

SEARCHES = ("random", "grid", "optuna")
MAX_TRIALS = 10_000
_TOP = ("name", "scene", "trials", "search", "seed", "pareto", "vary", "objective", "episodes")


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

    @property
    def scores(self) -> tuple[str, ...]:
        """Every score a trial measures: the objective's, then the Pareto plot's."""
        extra = [s for s in (self.pareto or ()) if s not in self.objective]
        return (*self.objective, *extra)


def _fail(source: str, field: str, problem: str, allowed: str = "") -> SpecError:
    tail = f"; allowed: {allowed}" if allowed else ""
    return SpecError(f"{source}: {field}: {problem}{tail}")


def _number(source: str, field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(source, field, f"must be a finite number, got {value!r}")
    return float(value)


def parse_spec(data: dict, source: str = "<spec>") -> Spec:
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise _fail(source, unknown[0], "unknown key", ", ".join(_TOP))
    for key in ("name", "scene", "vary", "objective"):
        if key not in data:
            raise _fail(source, key, "missing required key")
    name = data["name"]
    if not isinstance(name, str) or not name or not all(c.isalnum() or c in "_-" for c in name):
        raise _fail(source, "name", f"must be a name of [A-Za-z0-9_-], got {name!r}")
    try:
        scene_path = resolve_scene(str(data["scene"]))
        scene = load_scene(scene_path)
    except SceneError as exc:
        raise _fail(source, "scene", str(exc)) from None
    search = data.get("search", "random")
    if search not in SEARCHES:
        raise _fail(source, "search", f"got {search!r}", " | ".join(SEARCHES))
    trials = data.get("trials", 8)
    if isinstance(trials, bool) or not isinstance(trials, int) or not 1 <= trials <= MAX_TRIALS:
        raise _fail(source, "trials", f"must be an integer in [1, {MAX_TRIALS}], got {trials!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _fail(source, "seed", f"must be an integer >= 0, got {seed!r}")

    names = {a.name: a for a in scene.build_attractors()}
    raw = data["vary"]
    if not isinstance(raw, list) or not raw:
        raise _fail(source, "vary", "must be a non-empty list of tables ([[vary]])")
    vary, seen = [], set()
    for i, item in enumerate(raw):
        where = f"vary[{i}]"
        if not isinstance(item, dict):
            raise _fail(source, where, "must be a table")
        extra = sorted(set(item) - {"field", "lo", "hi", "log", "points"})
        if extra:
            raise _fail(source, f"{where}.{extra[0]}", "unknown key", "field, lo, hi, log, points")
        fld = item.get("field")
        if not isinstance(fld, str) or fld.count(".") != 1:
            raise _fail(source, f"{where}.field", f"must be '<attractor>.<parameter>', got {fld!r}")
        att, par = fld.split(".")
        if att not in names:
            raise _fail(source, f"{where}.field", f"unknown attractor {att!r} in scene "
                        f"{scene.name!r}", ", ".join(names))  # fmt: skip
        params = {
            p.name: p for p in attractor_class(names[att].kind).params() if p.kind == "number"
        }
        if par not in params:
            raise _fail(source, f"{where}.field", f"{att!r} has no number parameter {par!r}",
                        ", ".join(params))  # fmt: skip
        if fld in seen:
            raise _fail(source, f"{where}.field", f"{fld!r} is varied twice")
        seen.add(fld)
        p = params[par]
        lo = _number(source, f"{where}.lo", item.get("lo"))
        hi = _number(source, f"{where}.hi", item.get("hi"))
        if not lo < hi:
            raise _fail(source, f"{where}", f"empty range: lo = {lo:g} must be below hi = {hi:g}")
        for key, x in (("lo", lo), ("hi", hi)):
            if not p.in_range(x):
                lo_s = "-inf" if p.lo is None else f"{p.lo:g}"
                hi_s = "inf" if p.hi is None else f"{p.hi:g}"
                raise _fail(
                    source, f"{where}.{key}", f"{x:g} is outside {fld}'s range", f"[{lo_s}, {hi_s}]"
                )
        log = item.get("log", par == "weight")
        if not isinstance(log, bool):
            raise _fail(source, f"{where}.log", f"must be true or false, got {log!r}")
        if log and lo <= 0:
            raise _fail(source, f"{where}.lo", f"a log range needs lo > 0, got {lo:g}")
        points = item.get("points", 3)
        if isinstance(points, bool) or not isinstance(points, int) or not 2 <= points <= 100:
            raise _fail(
                source, f"{where}.points", f"must be an integer in [2, 100], got {points!r}"
            )
        vary.append(Vary(fld, lo, hi, log, points))

    obj = data["objective"]
    if not isinstance(obj, dict) or not obj:
        raise _fail(source, "objective", "must be a non-empty table of score weights",
                    ", ".join(SCORES))  # fmt: skip
    objective = {}
    for score, weight in obj.items():
        if score not in SCORES:
            raise _fail(source, f"objective.{score}", "unknown score", ", ".join(SCORES))
        objective[score] = _number(source, f"objective.{score}", weight)
    if all(w == 0 for w in objective.values()):
        raise _fail(source, "objective", "every weight is 0: nothing to optimise")

    pareto = data.get("pareto")
    if pareto is not None:
        if not (isinstance(pareto, list) and len(pareto) == 2 and all(s in SCORES for s in pareto)):
            raise _fail(source, "pareto", f"must be two score names, got {pareto!r}",
                        ", ".join(SCORES))  # fmt: skip
        pareto = (pareto[0], pareto[1])

    ep = data.get("episodes", {})
    if not isinstance(ep, dict):
        raise _fail(source, "episodes", "must be a table")
    known = {f.name: f for f in fields(EpisodeSettings)}
    kw: dict[str, Any] = {}
    for key, value in ep.items():
        if key not in known:
            raise _fail(source, f"episodes.{key}", "unknown key", ", ".join(known))
        if key == "push_directions":
            if not isinstance(value, list) or not value:
                raise _fail(source, "episodes.push_directions", "must be a non-empty list [deg]")
            kw[key] = tuple(_number(source, f"episodes.push_directions[{i}]", v)
                            for i, v in enumerate(value))  # fmt: skip
        elif key == "bisection_iters":
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 20:
                raise _fail(
                    source, "episodes.bisection_iters", f"must be in [1, 20], got {value!r}"
                )
            kw[key] = value
        else:
            x = _number(source, f"episodes.{key}", value)
            if x <= 0:
                raise _fail(source, f"episodes.{key}", f"must be > 0, got {x:g}")
            kw[key] = x
    return Spec(
        name=name, scene=scene_path, trials=trials, search=search, seed=seed, vary=tuple(vary),
        objective=objective, episodes=EpisodeSettings(**kw), pareto=pareto, source=source,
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


__all__ = ["SEARCHES", "Spec", "SpecError", "Vary", "load_spec", "parse_spec"]
