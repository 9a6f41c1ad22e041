"""One trial: a setting (varied values) applied to the base scene, scored headless (no Ray:
the runner calls this in its workers, the tests call it directly)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from app.tune.spec import Spec
from wbmc.scene import SCENES_DIR, simulation_from_scene
from wbmc.scores import ScoreContext, evaluate
from wbmc.sim import Simulation


def factory(scene: Path, values: Mapping[str, float]):  # noqa: ANN201 - a Simulation factory
    """A factory of fresh simulations of ``scene`` with ``values`` ({"mom_j.weight": 2.0})
    applied, each attractor's by one :meth:`~wbmc.attractors.Attractor.update` (checked
    against each parameter's declared range: a refused value raises and changes nothing)."""
    by_attractor: dict[str, dict[str, float]] = {}
    for key, value in values.items():
        name, parameter = key.split(".", 1)
        by_attractor.setdefault(name, {})[parameter] = float(value)

    def make() -> Simulation:
        sim = simulation_from_scene(scene)
        for name, fields in by_attractor.items():
            sim.attractor(name).update(**fields)
        return sim

    return make


def run_trial(spec: Spec, values: Mapping[str, float]) -> dict[str, float]:
    """Every score of the spec, and the objective ``sum w_s * score_s``, for one setting."""
    needs_sec3 = "straighten_time" in spec.scores
    ctx = ScoreContext(
        stand=factory(spec.scene, values),
        bent_knees=factory(SCENES_DIR / "bent_knees.toml", values) if needs_sec3 else None,
        settings=spec.episodes,
    )
    scores = evaluate(ctx, spec.scores)
    scores["objective"] = float(sum(w * scores[s] for s, w in spec.objective.items()))
    return scores


__all__ = ["factory", "run_trial"]
