"""Push recovery against the capture-point limit, and what makes it work."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import push_recovery as bench  # noqa: E402

from wbmc.contacts import SoleContacts  # noqa: E402
from wbmc.scene import simulation_from_scene  # noqa: E402

SCENE = str(Path(__file__).resolve().parent.parent / "scenes" / "stand.toml")


def test_capture_limit_matches_the_closed_form() -> None:
    """J = m * sqrt(g / z) * d, with d measured independently from the foot boxes."""
    sim = bench.settled(SCENE)
    lim = bench.capture_limit(sim, 180.0)
    com = sim.data.subtree_com[sim.model.body("Waist").id]
    heel = min(
        sim.data.geom(g).xpos[0] - sim.model.geom(g).size[0] for g in ("l_foot", "r_foot")
    )  # flat feet, aligned with x: the heel edge
    assert lim["edge_m"] == pytest.approx(com[0] - heel, abs=1e-3)
    expected = sim.robot.total_mass * math.sqrt(9.81 / com[2]) * (com[0] - heel)
    assert lim["limit_Ns"] == pytest.approx(expected, rel=1e-3)


@pytest.mark.parametrize("direction", [90.0, 45.0])
def test_survives_sixty_percent_of_the_limit(direction) -> None:
    sim = bench.settled(SCENE)
    impulse = 0.6 * bench.capture_limit(sim, direction)["limit_Ns"]
    assert bench.survives(SCENE, direction, impulse, 0.1)


def test_foot_landing_is_what_brings_the_lifted_foot_back(monkeypatch) -> None:
    """Without FootLanding the same lateral push leaves a foot out of place (a step)."""
    impulse = 0.6 * bench.capture_limit(bench.settled(SCENE), 90.0)["limit_Ns"]
    original = simulation_from_scene

    def without_landing(scene):
        sim = original(scene)
        factory = sim.attractor_factory

        def attractors():
            out = factory()
            for a in out:
                if a.name == "foot_land":
                    a.enabled = False
            return out

        sim.attractor_factory = attractors
        sim.reset()
        return sim

    monkeypatch.setattr(bench, "simulation_from_scene", without_landing)
    assert not bench.survives(SCENE, 90.0, impulse, 0.1)


def test_contact_persistence_and_flatness(robot) -> None:
    sim = bench.settled(SCENE)
    contacts = SoleContacts(sim.model, persist_s=0.5, persist_height=0.05)
    data = sim.data
    assert contacts(data) == ("l_sole", "r_sole")
    # lift the whole robot 2 cm: no sole presses, but both stay supports for 0.5 s
    data.qpos[2] += 0.02
    mujoco.mj_forward(sim.model, data)
    assert contacts.touching(data) == ()
    assert contacts(data) == ("l_sole", "r_sole")
    data.time += 0.6
    assert contacts(data) == ()  # too long in the air
    # and a sole risen more than persist_height is dropped at once
    data.time -= 0.6
    contacts2 = SoleContacts(sim.model, persist_s=0.5, persist_height=0.05)
    data.qpos[2] -= 0.02
    mujoco.mj_forward(sim.model, data)
    assert contacts2(data) == ("l_sole", "r_sole")
    data.qpos[2] += 0.08
    mujoco.mj_forward(sim.model, data)
    assert contacts2(data) == ()
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize(
    ("direction", "push_s", "ratio"),
    [
        # the weakest direction per duration of bench/push_recovery.py --directions 16 (0.66,
        # 0.72, 0.82, 0.94 of the limit), at the push-recovery goal: 0.65
        (45.0, 0.05, 0.65),
        (315.0, 0.05, 0.65),
        (112.5, 0.05, 0.65),
        (247.5, 0.05, 0.65),
        (45.0, 0.1, 0.65),
        (112.5, 0.1, 0.65),
        (90.0, 0.2, 0.65),
        (67.5, 0.3, 0.65),
    ],
)
def test_survives_pushes_between_directions_and_of_other_durations(direction, push_s, ratio):
    """Beyond the bench's 8 directions at 0.1 s."""
    sim = bench.settled(SCENE)
    impulse = ratio * bench.capture_limit(sim, direction)["limit_Ns"]
    assert bench.survives(SCENE, direction, impulse, push_s)


def test_the_bench_runs_a_robot_without_a_stepping_attractor(monkeypatch, capsys) -> None:
    """The quadruped (point feet: no stepping attractor) is benchmarked feet in place; with
    --stepping the bench says it has none."""
    import json

    argv = ["push_recovery.py", "--scene", "quadruped", "--iters", "1", "--directions", "1"]
    monkeypatch.setattr(sys, "argv", [*argv, "--workers", "1", "--json"])
    bench.main()
    rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["rows"]
    assert len(rows) == 1 and rows[0]["capture_limit_Ns"] > 0 and "one_step_limit_Ns" not in rows[0]
    monkeypatch.setattr(sys, "argv", [*argv, "--stepping"])
    with pytest.raises(SystemExit, match="no stepping attractor"):
        bench.main()
