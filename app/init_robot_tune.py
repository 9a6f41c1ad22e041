"""``wbmc init --tune``: the written scene's attractor weights improved by ``wbmc tune`` (Ray
Tune, :mod:`wbmc.app.tune`), a small study sized for two cores.

The study (:func:`spec_text`): :data:`TRIALS` random trials over the weights of the
attractors that say so (``init_tuned``: MinEff, MomJ, LMomCOM, AMomCOM and FootLanding) in
[0.3, 3] (log scale), scored by ``push_survival`` (the weakest of 8 directions' 0.1 s pushes
survived, as a fraction of the capture limit, :func:`wbmc.scores.push_survival`) with a fall
costing 10. The best scene (``best.toml``) is then measured like the init scene
(:func:`wbmc.app.init_robot.measure`); it replaces the init scene at ``--out`` only if it stands
and its weakest push fraction is higher (the init scene is kept beside it, ``<stem>_init.toml``).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from wbmc.attractors import attractor_classes

TRIALS = 6  # the study's trials (2 cores: about a minute of simulated pushes each)
WEIGHT_RANGE = (0.3, 3.0)


def spec_text(scene: Path, soles: bool, trials: int = TRIALS) -> str:
    """The tuning spec (app/tune/spec.py's format) for a scene written by ``wbmc init``."""
    kinds = [
        c.kind
        for c in attractor_classes()
        if c.init_tuned and not c.per_site and (soles or not c.requires_soles)
    ]
    lines = [
        'name = "init_tune"',
        f'scene = "{scene.as_posix()}"',
        f"trials = {trials}",
        'search = "random"',
        "seed = 0",
        'pareto = ["push_survival", "resting_effort"]',
    ]
    for kind in kinds:
        lines += ["", "[[vary]]", f'field = "{kind}.weight"', f"lo = {WEIGHT_RANGE[0]}",
                  f"hi = {WEIGHT_RANGE[1]}"]  # fmt: skip
    lines += [
        "",
        "[objective]",
        "push_survival = 1.0",
        "resting_effort = 0.0",
        "fell = -10.0",
        "",
        "[episodes]",
        "push_directions = [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0]",
        "push_s = 0.1",
        "bisection_iters = 3",
        "horizon_s = 3.0",
    ]
    return "\n".join(lines) + "\n"


def tune_scene(found: Any, path: Path, before: dict[str, Any]) -> dict[str, Any]:
    """Run the study on the scene at ``path`` (written by ``wbmc init``), measure the best
    scene, and keep it at ``path`` if it is better. Returns the report's ``tuned`` object:
    ``trials``, ``scene`` (where the tuned scene is), ``kept`` (whether it replaced the init
    scene), ``weights`` and ``figures`` (as :func:`wbmc.app.init_robot.measure`), or ``error``."""
    from wbmc.app.init_robot import measure, min_fraction

    soles = any(s.kind == "sole" for s in found.supports)
    with tempfile.TemporaryDirectory(prefix="wbmc-init-tune-") as tmp:
        spec = Path(tmp) / "spec.toml"
        spec.write_text(spec_text(path.resolve(), soles), encoding="utf-8")
        out = Path(tmp) / "out"
        done = subprocess.run(
            [sys.executable, "-m", "wbmc.app.cli", "tune", str(spec), "--out", str(out), "--quiet"],
            capture_output=True,
            text=True,
        )
        best = out / "best.toml"
        if done.returncode != 0 or not best.is_file():
            tail = (done.stderr or done.stdout).strip().splitlines()
            return {"trials": TRIALS, "error": tail[-1] if tail else f"exit {done.returncode}"}
        text = best.read_text(encoding="utf-8")
    from wbmc.scene import parse_scene_text

    scene = parse_scene_text(text, "<tuned>")
    weights = {
        k: float(a.params.get("weight", 1.0)) for k, a in scene.attractors.items() if a.enabled
    }
    figures = measure(text, found.hands)
    better = figures["stands"] and min_fraction(figures) > min_fraction(before)
    target = path
    if better:
        keep = path.with_name(f"{path.stem}_init{path.suffix}")
        keep.write_text(found.text, encoding="utf-8")
        path.write_text(text, encoding="utf-8")
    else:
        target = path.with_name(f"{path.stem}_tuned{path.suffix}")
        target.write_text(text, encoding="utf-8")
    return {"trials": TRIALS, "scene": str(target), "kept": bool(better), "weights": weights,
            "figures": figures}  # fmt: skip
