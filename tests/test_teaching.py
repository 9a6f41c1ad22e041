"""The teaching views, below the page: the projection view, the torque shares, slow motion."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from helpers import wait_until

from wbmc.attractors import EndEffector
from wbmc.attractors.base import assignments
from wbmc.loop import SPEED_RANGE, SimLoop
from wbmc.sim import Simulation, default_attractors
from wbmc.teaching import projection_view, torque_shares


@pytest.fixture
def moving(robot) -> tuple[Simulation, object]:
    """COMAN 0.2 s into `stand` with a hand target on and a push acting: every attractor acts."""
    sim = Simulation(robot, default_attractors(), keyframe="stand")
    for a in sim.attractors:
        if isinstance(a, EndEffector) and a.site == "r_wrist":
            a.enabled = True
            a.target = sim.data.site(a.site).xpos + np.array([0.1, 0.0, 0.1])
    sim.add_push("DWYTorso", np.array([60.0, 20.0, 0.0]), 0.5)
    res = None
    for _ in range(200):
        res = sim.step()
    assert res is not None
    return sim, res


def test_the_projection_view_is_the_request_and_what_the_tick_applied(moving) -> None:
    """w S f from the attractor's own generalized force on the Python state; tau is what the
    tick applied; for the attractors that apply P f (Eq. 16's form) it equals w P f computed
    here from the Python reference's projection."""
    sim, res = moving
    full = res.state.full() if hasattr(res.state, "full") else res.state
    n = sim.robot.n
    for a in sim.attractors:
        tau = res.out.tau_attractors[a.name]
        view = projection_view(res.state, a, tau, res.state.time)
        f = copy.deepcopy(a).generalized_force(full)
        w = a.weight if a.enabled else 0.0
        np.testing.assert_allclose(view.f_joints, w * f[6:], atol=1e-12, err_msg=a.name)
        np.testing.assert_allclose(view.f_base, w * f[:6], atol=1e-12, err_msg=a.name)
        np.testing.assert_array_equal(view.tau, tau)
        assert view.f_joints.shape == view.tau.shape == (n,)
        np.testing.assert_allclose(view.removed, view.f_joints - view.tau)
        if a.kind in ("mom_j", "lin_mom_com", "ang_mom_com", "ee"):
            np.testing.assert_allclose(
                tau, w * full.p_attractors @ f, atol=1e-9, err_msg=a.name
            )  # the compiled tick's torque against the Python projection
    acting = [a for a in sim.attractors if np.abs(res.out.tau_attractors[a.name]).max() > 1e-3]
    assert len(acting) >= 5  # the view is about something: most attractors act here


def test_the_projection_view_leaves_the_attractors_as_they_were(moving) -> None:
    """Computed on copies: no attractor's memory, version or the assignment counter moves."""
    sim, res = moving
    before = [(a.version, copy.deepcopy(vars(a))) for a in sim.attractors]
    epoch = assignments()
    for a in sim.attractors:
        projection_view(res.state, a, res.out.tau_attractors[a.name])
    assert assignments() == epoch
    for a, (version, state) in zip(sim.attractors, before, strict=True):
        assert a.version == version
        for key, value in state.items():
            np.testing.assert_equal(vars(a)[key], value, err_msg=f"{a.name}.{key}")


def test_torque_shares_are_the_norms_normalised() -> None:
    rng = np.random.default_rng(3)
    tau = {k: rng.normal(size=23) * s for k, s in zip("abc", (1.0, 3.0, 0.0), strict=True)}
    shares = torque_shares(tau, ["a", "b", "c"])
    norms = np.array([math.sqrt(float(tau[k] @ tau[k])) for k in "abc"])
    np.testing.assert_allclose(shares, norms / norms.sum())
    assert shares[2] == 0.0 and shares.sum() == pytest.approx(1.0)
    assert np.all(torque_shares({"a": np.zeros(3)}, ["a"]) == 0.0)


def test_slow_motion_paces_sim_time_at_speed_times_wall_time(robot) -> None:
    """The pacing rule itself, on a clock the test sets: at speed s, a wall second is s
    seconds of sim time in 1 ms control steps."""
    loop = SimLoop(Simulation(robot, default_attractors()), pacing="realtime")
    dt = loop.sim.model.opt.timestep
    pacer = loop.pacer

    def due(wall: float) -> int:
        return pacer.steps_due(wall, loop.sim.time, dt)

    for speed in (1.0, 0.25, 0.05):
        pacer.speed = speed
        pacer.restart(loop.sim.time)
        wall0 = pacer.wall0
        assert due(wall0 + 0.1) == round(0.1 * speed / dt)
        for _ in range(due(wall0 + 0.1)):
            loop.sim.step()
        assert due(wall0 + 0.1) == 0  # caught up: nothing more to do
        assert due(wall0 + 0.2) == round(0.1 * speed / dt)
    pacer.speed = 1.0
    pacer.restart(loop.sim.time)
    assert due(pacer.wall0 + 5.0) == round(pacer.max_lag_s / dt)  # debt dropped


def test_set_speed_is_validated_and_published(robot) -> None:
    loop = SimLoop(Simulation(robot, default_attractors()), pacing="fast")
    lo, hi = SPEED_RANGE
    for bad in (lo / 2, hi * 2, float("nan"), "fast", None):
        with pytest.raises(ValueError, match="speed must be in"):
            loop.set_speed(bad)  # type: ignore[arg-type]
    loop.start()
    try:
        loop.set_speed(0.25)
        assert wait_until(lambda: loop.snapshot().speed == 0.25)
    finally:
        loop.stop()


def test_the_loop_publishes_the_asked_for_projection(robot) -> None:
    """The projection view's producer runs in the loop thread; its output is in the snapshot
    under its name, a producer that raises is dropped (the loop goes on), None stops it."""
    from wbmc.app.playground.views.projection import ProjectionProducer

    loop = SimLoop(Simulation(robot, default_attractors()), pacing="fast")
    loop.start()

    def produced():
        return loop.snapshot().extra.get("projection")

    try:
        assert wait_until(lambda: loop.snapshot().last is not None)
        assert "projection" not in loop.snapshot().extra  # none asked for
        loop.set_producer("projection", ProjectionProducer("mom_j"))
        assert wait_until(lambda: (p := produced()) is not None and p.name == "mom_j")
        view = produced()
        assert view is not None and view.f_joints.shape == (robot.n,)
        loop.set_producer("projection", ProjectionProducer("no_such_attractor"))
        assert wait_until(lambda: "projection" in loop.snapshot().extra and produced() is None)

        class Broken:
            period_s = 0.0

            def __call__(self, sim, last):
                raise RuntimeError("boom")

        steps = loop.steps
        loop.set_producer("broken", Broken())
        assert wait_until(lambda: "broken failed: RuntimeError: boom" in loop.snapshot().error)
        assert wait_until(lambda: loop.steps > steps + 100)  # the loop went on
        assert wait_until(lambda: "broken" not in loop.snapshot().extra)  # and dropped it
        loop.set_producer("projection", None)
        assert wait_until(lambda: "projection" not in loop.snapshot().extra)
    finally:
        loop.stop()
