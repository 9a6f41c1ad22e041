"""A tiny tuning run: two settings of MomJ's weight scored as ``wbmc tune`` scores a trial.

The spec (below, as a ``tune/*.toml`` file would hold it) varies ``mom_j.weight`` on a grid of
two points and scores each setting by the push it survives (from behind, found by bisection)
and its resting effort, in short episodes. Each trial is
:func:`wbmc.app.tune.trial.run_trial`, the function Ray Tune runs per trial, called here
directly (no Ray: a few seconds); the script prints every trial's scores and the best.
``--ray`` runs the same spec as a study instead (``wbmc tune`` on a local Ray: its CSV,
plots, report and best scene in ``--out``; Ray's start takes tens of seconds).

    python examples/tune_gains.py [--ray] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from wbmc.app.tune.spec import Spec, parse_spec
from wbmc.app.tune.trial import run_trial

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

SPEC = """\
name = "example"
scene = "stand"
trials = 2
search = "grid"
seed = 0

[[vary]]
field = "mom_j.weight"
lo = 0.3
hi = 3.0
points = 2

[objective]                 # higher is better: each score's weight carries its sense
push_survival = 1.0         # [fraction of the capture-point limit]
resting_effort = -0.002     # [N^2 m^2]
fell = -10.0

[episodes]                  # short: one push direction, a coarse bisection
settle_s = 0.5
push_directions = [0.0]
bisection_iters = 4
horizon_s = 1.0
"""


def grid(spec: Spec) -> list[dict[str, float]]:
    """The grid's settings, as the study's search space makes them (log-spaced weights)."""
    (vary,) = spec.vary
    points = (
        np.geomspace(vary.lo, vary.hi, vary.points)
        if vary.log
        else np.linspace(vary.lo, vary.hi, vary.points)
    )
    return [{vary.field: float(x)} for x in points]


def main() -> None:
    spec = parse_spec(tomllib.loads(SPEC), "example spec")
    rows = []
    for values in grid(spec):
        scores = run_trial(spec, values)
        rows.append((values, scores))
        shown = ", ".join(f"{k} {v:.4g}" for k, v in scores.items())
        print(f"{values}: {shown}")
    best_values, best = max(rows, key=lambda row: row[1]["objective"])
    print(f"best: {best_values} (objective {best['objective']:.4g})")


def main_ray(out: Path) -> int:
    from wbmc.app.cli import main as wbmc

    out.mkdir(parents=True, exist_ok=True)
    spec_file = out / "example.toml"
    spec_file.write_text(SPEC)
    return wbmc(["tune", str(spec_file), "--out", str(out / "study")])


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ray", action="store_true", help="run the spec as a wbmc tune study")
    parser.add_argument("--out", type=Path, help="with --ray: the output folder")
    args = parser.parse_args()
    if not args.ray:
        main()
    elif args.out is not None:
        raise SystemExit(main_ray(args.out))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            raise SystemExit(main_ray(Path(tmp)))
