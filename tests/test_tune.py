"""``wbmc tune`` on Ray Tune: specs checked before any trial, the scores, failed trials
recorded, an end-to-end run on a local Ray (reproducible), and the message without Ray.
Also: the trial cap counts a grid's product; an interrupted study (SIGINT, SIGTERM) writes
the trials that ran and exits 130 / 143 with no Ray process left."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import psutil
import pytest
from helpers import wait_until
from wbmc.app.cli import main as wbmc_main
from wbmc.app.tune.report import pareto_front
from wbmc.app.tune.runner import _trainable
from wbmc.app.tune.spec import SpecError, load_spec, parse_spec
from wbmc.app.tune.trial import factory

from wbmc.push import capture_limit, settle, survives_push
from wbmc.scene import SCENES_DIR, parse_scene_text, simulation_from_scene
from wbmc.scores import SCORES, EpisodeSettings, ScoreContext, evaluate

REPO = Path(__file__).resolve().parents[1]
TINY_EPISODES = {"push_directions": [0.0], "bisection_iters": 2, "horizon_s": 1.0}


def spec_data(**changes) -> dict:
    data = {
        "name": "t",
        "scene": "stand",
        "trials": 2,
        "search": "random",
        "seed": 3,
        "vary": [{"field": "mom_j.weight", "lo": 0.3, "hi": 3.0}],
        "objective": {"resting_effort": -0.01, "peak_torque": -0.01, "fell": -10.0},
        "episodes": TINY_EPISODES,
    }
    data.update(changes)
    return data


@pytest.mark.parametrize(
    ("changes", "field", "problem"),
    [
        (
            {"vary": [{"field": "nope.weight", "lo": 0.3, "hi": 3.0}]},
            "vary[0].field",
            "unknown attractor",
        ),
        (
            {"vary": [{"field": "mom_j.nope", "lo": 0.3, "hi": 3.0}]},
            "vary[0].field",
            "no number parameter",
        ),
        ({"vary": [{"field": "mom_j.weight", "lo": 2.0, "hi": 2.0}]}, "vary[0]", "empty range"),
        ({"vary": [{"field": "mom_j.weight", "lo": -1.0, "hi": 2.0}]}, "vary[0].lo", "outside"),
        ({"vary": []}, "vary", "non-empty"),
        ({"trials": 0}, "trials", "[1, 10000]"),
        ({"search": "magic"}, "search", '"random", "grid", "optuna"'),
        ({"objective": {"happiness": 1.0}}, "objective.happiness", "unknown score"),
        ({"objective": {"fell": 0.0}}, "objective", "nothing to optimise"),
        ({"scene": "no_such_scene"}, "scene", "no such scene"),
        ({"episodes": {"push_s": -1.0}}, "episodes.push_s", "> 0"),
        ({"colour": "red"}, "colour", "unknown key"),
    ],
)
def test_a_bad_spec_names_the_field(changes: dict, field: str, problem: str) -> None:
    with pytest.raises(SpecError) as info:
        parse_spec(spec_data(**changes), "spec.toml")
    assert str(info.value).startswith(f"spec.toml: {field}: "), info.value
    assert problem in str(info.value)


def test_the_shipped_specs_are_valid() -> None:
    quick = load_spec(REPO / "tune" / "quick.toml")
    assert quick.trials == 8 and quick.search == "random" and quick.pareto is not None
    real = load_spec(REPO / "tune" / "push_recovery.toml")
    assert real.search == "optuna" and "push_survival" in real.objective
    assert len(real.episodes.push_directions) == 8


def test_the_cli_refuses_a_bad_spec_before_any_trial(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text((REPO / "tune" / "quick.toml").read_text().replace("trials = 8", "trials = 0"))
    out = tmp_path / "out"
    assert wbmc_main(["tune", str(bad), "--out", str(out)]) == 2
    assert "trials: must be an integer in [1, 10000], got 0" in capsys.readouterr().err
    assert not out.exists()  # nothing ran


def test_without_ray_it_says_how_to_install(tmp_path: Path, capsys, monkeypatch) -> None:
    import wbmc.app.tune.runner as runner

    monkeypatch.setattr(runner, "ray_available", lambda: False)
    assert wbmc_main(["tune", str(REPO / "tune" / "quick.toml"), "--out", str(tmp_path)]) == 2
    assert 'pip install -e ".[tune]"' in capsys.readouterr().err


def test_push_survival_is_the_bisection_bracket() -> None:
    """The score is a survived impulse (checked: survived) below a failed one (checked: falls
    or steps), over the capture-point limit."""
    settings = EpisodeSettings(push_directions=(0.0,), bisection_iters=2)
    make = factory(SCENES_DIR / "stand.toml", {})
    ctx = ScoreContext(stand=make, settings=settings)
    ratio = evaluate(ctx, ["push_survival"])["push_survival"]
    limit = capture_limit(settle(make()), 0.0)["limit_Ns"]
    assert 0.3 < ratio < 1.5
    assert survives_push(settle(make()), 0.0, ratio * limit, settings.push_s, after_s=2.0)
    assert not survives_push(settle(make()), 0.0, 2.0 * limit, settings.push_s, after_s=2.0)


def test_the_scores_of_a_setting_are_measured_in_its_episodes() -> None:
    settings = EpisodeSettings(horizon_s=1.0)
    weak = ScoreContext(stand=factory(SCENES_DIR / "stand.toml", {}), settings=settings)
    scores = evaluate(weak, ["peak_torque", "joint_limit_margin", "settling_time", "fell"])
    sim = simulation_from_scene(SCENES_DIR / "stand.toml")
    assert 0.0 < scores["peak_torque"] <= float(sim.robot.tau_limit.max()) + 1e-9
    assert 0.0 < scores["joint_limit_margin"] < 1.0 and scores["fell"] == 0.0
    assert 0.0 <= scores["settling_time"] <= settings.push_s + settings.horizon_s
    assert set(SCORES) >= {"push_survival", "resting_effort", "straighten_time", "fell"}


def test_a_trial_that_raises_is_recorded_as_failed() -> None:
    """A value the attractor refuses (a NaN from a searcher) raises inside the trial, in its
    ``Attractor.update``: a failed row naming the field, not a crash."""
    spec = parse_spec(
        spec_data(
            vary=[{"field": "min_eff.gain", "lo": 0.1, "hi": 1.0}],
            objective={"resting_effort": -1.0},
        )
    )
    row = _trainable({"min_eff.gain": float("nan")}, spec)
    assert row["failed"] == 1 and row["objective"] < -1e8
    assert row["error"].startswith("ValidationError: min_eff.gain: must be a finite number")


def test_pareto_front_against_brute_force() -> None:
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=40), rng.normal(size=40)
    front = set(pareto_front(x, y, True, False).tolist())
    for i in range(40):
        beaten = any(
            x[j] >= x[i] and y[j] <= y[i] and (x[j] > x[i] or y[j] < y[i]) for j in range(40)
        )
        assert (i in front) == (not beaten)


@pytest.fixture(scope="module")
def one_ray() -> Iterator[None]:
    """One local Ray for the module's in-process studies (``ray_session`` uses a Ray the
    process runs and leaves it running): started once instead of once per study."""
    import ray

    ray.init(num_cpus=os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
             configure_logging=False)  # fmt: skip
    try:
        yield
    finally:
        ray.shutdown()


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, one_ray) -> tuple[Path, Path]:
    spec = tmp_path_factory.mktemp("spec") / "tiny.toml"
    spec.write_text(
        'name = "tiny"\nscene = "stand"\ntrials = 2\nsearch = "random"\nseed = 7\n'
        'pareto = ["resting_effort", "peak_torque"]\n'
        '[[vary]]\nfield = "mom_j.weight"\nlo = 0.3\nhi = 3.0\n'
        "[objective]\nresting_effort = -0.01\npeak_torque = -0.01\nfell = -10.0\n"
        "[episodes]\npush_directions = [0.0]\nbisection_iters = 1\nhorizon_s = 1.0\n"
    )
    runs = []
    for k in range(2):  # twice: the same seed gives the same trials
        out = tmp_path_factory.mktemp(f"run{k}")
        assert wbmc_main(["tune", str(spec), "--out", str(out), "--quiet"]) == 0
        runs.append(out)
    return runs[0], runs[1]


def rows_of(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open() as f:
        return list(csv.DictReader(f))


def test_a_local_ray_run_writes_every_file(tiny_run) -> None:
    out, _ = tiny_run
    rows = rows_of(out)
    assert len(rows) == 2 and all(r["failed"] == "0" for r in rows)
    assert {"mom_j.weight", "resting_effort", "peak_torque", "fell", "objective"} <= set(rows[0])
    for r in rows:
        w = float(r["mom_j.weight"])
        assert 0.3 <= w <= 3.0
        expected = -0.01 * float(r["resting_effort"]) - 0.01 * float(r["peak_torque"])
        assert float(r["objective"]) == pytest.approx(expected - 10.0 * float(r["fell"]))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "ray" and summary["trials"] == 2
    assert summary["best_objective"] == pytest.approx(max(float(r["objective"]) for r in rows))
    assert summary["default_objective"] is not None and summary["wall_time_s"] > 0
    best = parse_scene_text((out / "best.toml").read_text(), "best.toml")
    w_best = summary["best_values"]["mom_j.weight"]
    assert simulation_from_scene(best).attractor("mom_j").weight == pytest.approx(w_best)
    assert (out / "objective_vs_values.png").stat().st_size > 5000
    assert (out / "pareto.png").stat().st_size > 5000
    assert wbmc_main(["run", str(out / "best.toml"), "--out", str(out / "run"), "--quiet",
                      "--duration", "0.05"]) == 0  # fmt: skip


def test_the_run_is_reproducible(tiny_run) -> None:
    a, b = (rows_of(out) for out in tiny_run)
    key = lambda r: float(r["mom_j.weight"])  # noqa: E731
    for ra, rb in zip(sorted(a, key=key), sorted(b, key=key), strict=True):
        for column in ("mom_j.weight", "resting_effort", "peak_torque", "objective"):
            assert float(ra[column]) == float(rb[column]), column


@pytest.mark.parametrize("search", ["grid", "optuna"])
def test_grid_and_the_model_based_searcher_run_on_ray(
    search: str, tmp_path: Path, one_ray: None
) -> None:
    """The grid runs its product of points (here 2: the range's ends); Optuna's TPE (Ray
    Tune's searcher) runs the spec's trials; both write the same files."""
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'name = "s"\nscene = "stand"\ntrials = 2\nsearch = "{search}"\nseed = 1\n'
        '[[vary]]\nfield = "mom_j.weight"\nlo = 0.5\nhi = 2.0\npoints = 2\n'
        "[objective]\nresting_effort = -1.0\n"
        "[episodes]\npush_directions = [0.0]\nbisection_iters = 1\nhorizon_s = 0.5\n"
    )
    out = tmp_path / "out"
    assert wbmc_main(["tune", str(spec), "--out", str(out), "--quiet"]) == 0
    rows = rows_of(out)
    assert len(rows) == 2 and all(r["failed"] == "0" for r in rows)
    weights = sorted(float(r["mom_j.weight"]) for r in rows)
    if search == "grid":
        assert weights == pytest.approx([0.5, 2.0])
    else:
        assert all(0.5 <= w <= 2.0 for w in weights)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["search"] == search and (out / "best.toml").exists()


# -- the trial cap
def test_a_grid_over_the_trial_cap_is_refused_naming_the_field() -> None:
    """100 points on each of 4 weights is 100^4 = 100,000,000 trials: refused (the cap, 10000,
    counts the grid's product); 100 x 100 = 10000 is the largest product allowed."""
    weights = ("mom_j", "lin_mom_com", "ang_mom_com", "min_eff")
    vary = [{"field": f"{w}.weight", "lo": 0.5, "hi": 2.0, "points": 100} for w in weights]
    with pytest.raises(SpecError) as info:
        parse_spec(spec_data(search="grid", vary=vary), "spec.toml")
    message = str(info.value)
    assert message.startswith("spec.toml: vary[0].points: "), message
    assert "100 x 100 x 100 x 100 = 100000000 trials" in message and "10000" in message
    assert parse_spec(spec_data(search="grid", vary=vary[:2])).search == "grid"  # 10000: the cap
    assert parse_spec(spec_data(search="random", vary=vary)).trials == 2  # points: grid only


# -- an interrupted study
SLOW_SPEC = (
    'name = "slow"\nscene = "stand"\ntrials = 20\nsearch = "random"\nseed = 1\n'
    '[[vary]]\nfield = "mom_j.weight"\nlo = 0.5\nhi = 2.0\n'
    "[objective]\nresting_effort = -1.0\n"
    "[episodes]\npush_directions = [0.0]\nbisection_iters = 1\nhorizon_s = 3.0\n"
)


def _a_trial_completed(out: Path) -> bool:
    return any(
        '"objective"' in p.read_text(errors="replace")
        for p in (out / "ray" / "slow").glob("*/result.json")
    )


@pytest.mark.slow  # a Ray study interrupted: 25-50 s
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_an_interrupted_study_writes_the_trials_that_ran(sig: str, tmp_path: Path) -> None:
    """A real ``wbmc tune`` process, signalled once its first trial has a result: SIGINT to
    its process group (as a terminal's Ctrl-C reaches Ray's processes too), SIGTERM to it
    alone (as ``kill`` does). It exits 128 + the signal, lists only the trials that ran (none
    failed, fewer than planned), says ``interrupted`` in the summary, writes no ``best.toml``
    but a ``best_so_far.toml`` saying so, and leaves no Ray process behind."""
    spec = tmp_path / "slow.toml"
    spec.write_text(SLOW_SPEC)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "wbmc.app.cli", "tune", str(spec), "--out", str(out), "--quiet"],
        cwd=REPO, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        start_new_session=True,
    )  # fmt: skip
    children: list = []
    try:
        assert wait_until(lambda: _a_trial_completed(out) or proc.poll() is not None, 300.0)
        assert proc.poll() is None, proc.communicate()
        children = psutil.Process(proc.pid).children(recursive=True)
        assert children, "no Ray process was started"
        signum = getattr(signal, sig)
        if sig == "SIGINT":
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(30)
    left = [p for p in children if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
    for p in left:
        p.kill()
    assert proc.returncode == 128 + signum, stderr.decode()
    assert not left, f"Ray processes left after {sig}: {left}"
    assert b"Traceback" not in stderr and b"Traceback" not in stdout
    assert f"interrupted ({sig}) after".encode() in stderr
    rows = rows_of(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["signal"] == sig
    assert 1 <= len(rows) == summary["trials"] < summary["trials_planned"] == 20
    assert summary["trials_not_run"] == 20 - len(rows)
    assert all(r["failed"] == "0" for r in rows)  # never-run trials are not rows
    assert summary["failed_trials"] == 0
    assert sorted(int(r["trial"]) for r in rows) == sorted({int(r["trial"]) for r in rows})
    assert not (out / "best.toml").exists()
    text = (out / "best_so_far.toml").read_text()
    assert text.startswith(f"# wbmc tune slow was INTERRUPTED ({sig}) after {len(rows)} of 20")
    best = simulation_from_scene(parse_scene_text(text, "best_so_far.toml"))
    best_row = max(rows, key=lambda r: float(r["objective"]))
    assert best.attractor("mom_j").weight == pytest.approx(float(best_row["mom_j.weight"]))


def test_a_study_interrupted_before_any_trial_writes_empty_results(tmp_path: Path) -> None:
    """Ctrl-C while the scene's own setting is scored: a header-only results.csv, a summary
    saying so, no best scene and no plot (nothing ran; the log-scale plot used to raise)."""
    from wbmc.app.tune.report import Interruption, write_report

    spec = parse_spec(spec_data())
    default = {"objective": float("nan"), "error": "interrupted before it was scored"}
    summary = write_report(tmp_path, spec, [], default, 1.0, None, Interruption("SIGINT", 0, 2))
    assert (tmp_path / "results.csv").read_text().splitlines() == [
        "trial,mom_j.weight,resting_effort,peak_torque,fell,objective,failed,error"
    ]
    assert summary["interrupted"] and summary["trials"] == 0 and summary["trials_not_run"] == 2
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv", "summary.json"]


def test_step_survival_is_the_bisection_bracket_with_stepping_on() -> None:
    """Backward, a step carries the robot past the feet-in-place limit: the score is a survived
    impulse (checked, with a step) above that limit, and more than push_survival's."""
    from wbmc.push import steps_taken

    settings = EpisodeSettings(push_directions=(180.0,), bisection_iters=2)
    make = factory(SCENES_DIR / "stand.toml", {})
    ctx = ScoreContext(stand=make, settings=settings)
    scores = evaluate(ctx, ["step_survival", "push_survival"])
    limit = capture_limit(settle(make()), 180.0)["limit_Ns"]
    assert scores["step_survival"] > 1.0 > scores["push_survival"]
    sim = settle(make())
    assert survives_push(sim, 180.0, scores["step_survival"] * limit, 0.1, stepping=True)
    assert steps_taken(sim) >= 1
