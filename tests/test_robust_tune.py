"""Robust tuning: ``[episodes.impairments]`` in a tuning spec, checked like the other
spec keys (the field named, exit 2), drawn reproducibly per sample, and applied by the trial
(the sampled realism reaches the simulations, the scores are the samples' means)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import wbmc.app.tune.trial as trial
from wbmc.app.cli import main as wbmc_main
from wbmc.app.tune.spec import SpecError, load_spec, parse_spec

from wbmc.measures import measures
from wbmc.push import settle
from wbmc.realism import RealismSettings
from wbmc.scene import SCENES_DIR, load_scene

REPO = Path(__file__).resolve().parents[1]
IMPAIRMENTS = {
    "samples": 3,
    "seed": 5,
    "torque_bandwidth_hz": [40.0, 200.0],
    "torque_delay_ms": [0.0, 3.0],
    "mass_error": 0.1,
}


def spec_data(impairments: object = None, **episodes: object) -> dict:
    ep: dict = {"push_directions": [0.0], "bisection_iters": 1, "horizon_s": 0.5,
                "settle_s": 0.3, **episodes}  # fmt: skip
    if impairments is not None:
        ep["impairments"] = impairments
    return {
        "name": "robust",
        "scene": "stand",
        "trials": 1,
        "vary": [{"field": "mom_j.weight", "lo": 0.5, "hi": 2.0}],
        "objective": {"resting_effort": -1.0},
        "episodes": ep,
    }


def test_the_impairments_are_parsed_and_drawn_reproducibly() -> None:
    spec = parse_spec(spec_data(IMPAIRMENTS))
    imp = spec.impairments
    assert imp is not None and imp.samples == 3 and imp.seed == 5
    assert [k for k, _, _ in imp.ranges] == ["torque_bandwidth_hz", "torque_delay_ms", "mass_error"]
    assert spec.episodes.settle_s == 0.3  # the other episode keys still apply
    draws = [imp.draw(i) for i in range(imp.samples)]
    assert draws == [imp.draw(i) for i in range(imp.samples)]  # the same every time
    for d in draws:
        assert 40.0 <= d["torque_bandwidth_hz"] <= 200.0 and 0.0 <= d["torque_delay_ms"] <= 3.0
        assert d["mass_error"] == 0.1  # one number: every sample the same
    assert len({d["torque_bandwidth_hz"] for d in draws}) == 3  # the samples differ
    # sample i draws from the generator seeded (seed, i), in the spec's order of the knobs
    rng = np.random.default_rng([5, 1])
    assert draws[1]["torque_bandwidth_hz"] == rng.uniform(40.0, 200.0)
    assert draws[1]["torque_delay_ms"] == rng.uniform(0.0, 3.0)
    settings = imp.settings(RealismSettings(torque_noise_nm=0.2))
    assert [s.seed for s in settings] == [5, 6, 7]  # the noise seed: seed + i
    assert all(s.torque_noise_nm == 0.2 for s in settings)  # the scene's own knobs are kept
    assert settings[2].torque_bandwidth_hz == draws[2]["torque_bandwidth_hz"]
    assert parse_spec(spec_data()).impairments is None


@pytest.mark.parametrize(
    ("impairments", "field", "problem"),
    [
        ({"torque_lag": 3.0}, "episodes.impairments.torque_lag", "unknown key"),
        ({"mass_error": [0.3, 0.1]}, "episodes.impairments.mass_error", "empty range"),
        ({"mass_error": [0.1, 1.5]}, "episodes.impairments.mass_error[1]", "0 or [1e-09, 0.9]"),
        ({"mass_error": [0.1, 0.2, 0.3]}, "episodes.impairments.mass_error", "[lo, hi]"),
        ({"torque_delay_ms": -1.0}, "episodes.impairments.torque_delay_ms", "0 or [1e-09, 100] ms"),
        ({"torque_bandwidth_hz": [0.0, 50.0]}, "episodes.impairments.torque_bandwidth_hz[0]",
         "lo > 0"),
        ({"samples": 0, "mass_error": 0.1}, "episodes.impairments.samples", "[1, 100]"),
        ({"samples": 2.5, "mass_error": 0.1}, "episodes.impairments.samples", "integer"),
        ({"seed": -1, "mass_error": 0.1}, "episodes.impairments.seed", "integer"),
        ({"samples": 2}, "episodes.impairments", "no realism knob"),
        ("strong", "episodes.impairments", "must be a table"),
    ],
)  # fmt: skip
def test_bad_impairments_name_the_field(impairments: object, field: str, problem: str) -> None:
    with pytest.raises(SpecError) as info:
        parse_spec(spec_data(impairments), "spec.toml")
    assert str(info.value).startswith(f"spec.toml: {field}: "), info.value
    assert problem in str(info.value), info.value


def test_the_cli_refuses_bad_impairments_before_any_trial(tmp_path: Path, capsys) -> None:
    text = (REPO / "tune" / "robust.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[episodes.impairments]", "[episodes.impairments]\nwobble = 1"))
    out = tmp_path / "out"
    assert wbmc_main(["tune", str(bad), "--out", str(out)]) == 2
    assert "episodes.impairments.wobble: unknown key" in capsys.readouterr().err
    assert not out.exists()


def test_the_shipped_robust_spec_is_valid() -> None:
    spec = load_spec(REPO / "tune" / "robust.toml")
    assert spec.impairments is not None and spec.impairments.samples >= 2
    assert "push_survival" in spec.objective
    # every sample differs from the ideal scene: the study is scored under impairments
    assert all(s.active for s in spec.impairments.settings(RealismSettings()))


def test_the_trial_scores_the_mean_over_the_sampled_impairments(monkeypatch) -> None:
    """The simulations a trial builds carry each sample's realism (recorded as they are
    built), and its score is the mean of the scores measured independently, sample by sample
    (a settled simulation of the scene with that realism and the setting)."""
    spec = parse_spec(spec_data(IMPAIRMENTS))
    built: list[RealismSettings] = []
    real_build = trial.simulation_from_scene

    def recording(scene):  # noqa: ANN001, ANN202
        sim = real_build(scene)
        built.append(sim.realism.settings)
        return sim

    monkeypatch.setattr(trial, "simulation_from_scene", recording)
    scores = trial.run_trial(spec, {"mom_j.weight": 1.5})
    expected = spec.impairments.settings(load_scene(SCENES_DIR / "stand.toml").realism)
    assert built == list(expected)  # resting_effort: one simulation per sample, in order
    assert built[0].torque_delay_ms != built[1].torque_delay_ms

    efforts = []
    for realism in expected:
        scene = dataclasses.replace(load_scene(SCENES_DIR / "stand.toml"), realism=realism)
        sim = real_build(scene)
        sim.attractor("mom_j").update(weight=1.5)
        assert sim.realism.delay_ticks == round(realism.torque_delay_ms)  # 1 ms ticks
        efforts.append(float(measures(settle(sim, 0.3).read_state()).effort))
    assert scores["resting_effort"] == pytest.approx(np.mean(efforts), rel=1e-12)
    assert scores["objective"] == pytest.approx(-np.mean(efforts), rel=1e-12)
    assert np.ptp(efforts) > 0  # the samples really differ

    nominal = trial.run_trial(parse_spec(spec_data()), {"mom_j.weight": 1.5})
    ideal = real_build(SCENES_DIR / "stand.toml")
    ideal.attractor("mom_j").update(weight=1.5)
    assert built[-1] == RealismSettings()  # without impairments: the scene as it is
    effort = float(measures(settle(ideal, 0.3).read_state()).effort)
    assert nominal["resting_effort"] == pytest.approx(effort, rel=1e-12)


def test_the_runner_passes_the_impairments_to_the_trial() -> None:
    """Ray's trainable scores a setting with the spec it was given: the same figures as the
    trial called directly (the impairments travel with the spec)."""
    from wbmc.app.tune.runner import _trainable

    spec = parse_spec(spec_data({"samples": 2, "torque_delay_ms": [1.0, 3.0]}))
    row = _trainable({"mom_j.weight": 0.8}, spec)
    assert row["failed"] == 0, row["error"]
    assert row["resting_effort"] == trial.run_trial(spec, {"mom_j.weight": 0.8})["resting_effort"]
