"""One trial: a setting (varied values) applied to the base scene, scored headless (no Ray:
the runner calls this in its workers, the tests call it directly).

With the spec's ``[episodes.impairments]`` (robust tuning) the trial is scored once
per impairment sample (:meth:`wbmc.app.tune.spec.Impairments.settings`: the scene with those realism
knobs) and every score is the mean over the samples; the objective, linear in the scores, is
then the mean of the samples' objectives."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

from wbmc.app.tune.spec import Spec

from wbmc.realism import RealismSettings
from wbmc.scene import SCENES_DIR, load_scene, simulation_from_scene
from wbmc.scores import ScoreContext, evaluate
from wbmc.sim import Simulation


def factory(  # noqa: ANN201 - a Simulation factory
    scene: Path, values: Mapping[str, float], realism: RealismSettings | None = None
):
    """A factory of fresh simulations of ``scene`` with ``values`` ({"mom_j.weight": 2.0})
    applied, each attractor's by one :meth:`~wbmc.attractors.Attractor.update` (checked
    against each parameter's declared range: a refused value raises and changes nothing);
    with ``realism``, the scene's ``[realism]`` replaced by it."""
    by_attractor: dict[str, dict[str, float]] = {}
    for key, value in values.items():
        name, parameter = key.split(".", 1)
        by_attractor.setdefault(name, {})[parameter] = float(value)
    source = scene if realism is None else dataclasses.replace(load_scene(scene), realism=realism)

    def make() -> Simulation:
        sim = simulation_from_scene(source)
        for name, fields in by_attractor.items():
            sim.attractor(name).update(**fields)
        return sim

    return make


def impaired(spec: Spec, scene: Path) -> tuple[RealismSettings | None, ...]:
    """The realism of each sample the trial is scored under, ``scene``'s own ``[realism]``
    with the drawn knobs; without impairments one ``None`` (the scene as it is)."""
    if spec.impairments is None:
        return (None,)
    return spec.impairments.settings(load_scene(scene).realism)


def run_trial(spec: Spec, values: Mapping[str, float]) -> dict[str, float]:
    """Every score of the spec (the mean over the impairment samples, if any), and the
    objective ``sum w_s * score_s``, for one setting."""
    needs_sec3 = "straighten_time" in spec.scores
    bent_knees = SCENES_DIR / "bent_knees.toml"
    stand_samples = impaired(spec, spec.scene)
    bent_samples = impaired(spec, bent_knees) if needs_sec3 else (None,) * len(stand_samples)
    per_sample = []
    for stand_realism, bent_realism in zip(stand_samples, bent_samples, strict=True):
        ctx = ScoreContext(
            stand=factory(spec.scene, values, stand_realism),
            bent_knees=factory(bent_knees, values, bent_realism) if needs_sec3 else None,
            settings=spec.episodes,
        )
        per_sample.append(evaluate(ctx, spec.scores))
    scores = {s: float(sum(p[s] for p in per_sample) / len(per_sample)) for s in spec.scores}
    scores["objective"] = float(sum(w * scores[s] for s, w in spec.objective.items()))
    return scores


__all__ = ["factory", "impaired", "run_trial"]
