"""Stepping past the feet-in-place limit: the capture point, the region, the step
choice, the release hook, the one-step limit, and the scenes (no needless step; a step taken)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbmc.push import capture_limit, one_step_capture_limit, settle, steps_taken, survives_push
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.stepping.steps import (
    G,
    StepLimits,
    best_swing,
    capture_point,
    choose_step,
    edge_margins,
    halfplanes,
    in_recoverable_region,
    offset_polygon,
    omega_of,
    one_step_limit,
    one_step_limit_by_feet,
    region_distance,
    sole_sides,
    stance_and_reach,
    step_gain,
)
from wbmc.stepping.support import convex_hull


def _lip_final(c0: float, v0: float, omega: float, cop: float, t_end: float = 3.0) -> float:
    """The LIP ``c'' = omega^2 (c - p)`` integrated (RK4, 1 ms) from (c0, v0): c at t_end."""
    dt = 1e-3
    c, v = c0, v0

    def f(c_: float, v_: float) -> tuple[float, float]:
        return v_, omega * omega * (c_ - cop)

    for _ in range(int(t_end / dt)):
        k1 = f(c, v)
        k2 = f(c + 0.5 * dt * k1[0], v + 0.5 * dt * k1[1])
        k3 = f(c + 0.5 * dt * k2[0], v + 0.5 * dt * k2[1])
        k4 = f(c + dt * k3[0], v + dt * k3[1])
        c += dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v += dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return c


def test_capture_point_is_where_the_lip_comes_to_rest() -> None:
    com, vel = np.array([0.02, -0.01, 0.54]), np.array([0.3, -0.2, 0.0])
    xi = capture_point(com, vel)
    omega = math.sqrt(G / 0.54)
    assert omega_of(0.54) == pytest.approx(omega)
    np.testing.assert_allclose(xi, com[:2] + vel[:2] / omega)
    # independently: with the CoP held on xi the pendulum converges onto it, each axis
    for axis in (0, 1):
        final = _lip_final(com[axis], vel[axis], omega, xi[axis])
        assert final == pytest.approx(xi[axis], abs=1e-4)
        # a CoP 5 mm short of it does not catch the CoM: it runs away
        short = xi[axis] - 0.005 * np.sign(vel[axis])
        assert abs(_lip_final(com[axis], vel[axis], omega, short) - xi[axis]) > 0.05
    with pytest.raises(ValueError, match="z_c"):
        omega_of(0.0)


def test_region_is_the_polygon_shrunk_by_the_margin() -> None:
    square = convex_hull(np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.2], [0.0, 0.2]]))
    inner = offset_polygon(square, 0.03)
    np.testing.assert_allclose(np.sort(inner[:, 0]), [0.03, 0.03, 0.17, 0.17], atol=1e-12)
    np.testing.assert_allclose(np.sort(inner[:, 1]), [0.03, 0.03, 0.17, 0.17], atol=1e-12)
    assert offset_polygon(square, 0.11).shape == (0, 2)  # shrunk away
    assert in_recoverable_region([0.1, 0.1], square, 0.03)
    assert in_recoverable_region([0.1, 0.031], square, 0.03)
    assert not in_recoverable_region([0.1, 0.029], square, 0.03)
    assert not in_recoverable_region([0.1, -0.05], square, 0.03)


def test_the_front_margin_moves_the_edges_that_face_the_heading() -> None:
    """Closed form on a 0.2 m square: heading +x, the front edge (x = 0.2) gets the margin
    plus the front margin, the back and side edges the margin alone; heading at 45 deg, the
    front and left edges get cos 45 of it. The region drawn and the distance the idle test
    reads agree on it."""
    square = convex_hull(np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.2], [0.0, 0.2]]))
    normals, _ = halfplanes(square)
    m, fm = 0.03, 0.02
    got = edge_margins(normals, m, np.array([1.0, 0.0]), fm)
    facing_front = normals[:, 0] < -0.5  # inward normal -x: the edge at x = 0.2
    np.testing.assert_allclose(got, np.where(facing_front, m + fm, m), atol=1e-15)
    diagonal = np.array([1.0, 1.0]) / math.sqrt(2.0)
    got = edge_margins(normals, m, diagonal, fm)
    faces = (normals @ diagonal) < -1e-9  # the front and the left edge
    np.testing.assert_allclose(got, np.where(faces, m + fm / math.sqrt(2.0), m), atol=1e-15)
    assert faces.sum() == 2
    inner = offset_polygon(square, edge_margins(normals, m, np.array([1.0, 0.0]), fm))
    np.testing.assert_allclose(np.sort(inner[:, 0]), [m, m, 0.2 - m - fm, 0.2 - m - fm],
                               atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(np.sort(inner[:, 1]), [m, m, 0.2 - m, 0.2 - m], atol=1e-12)
    planes = halfplanes(square)
    ahead = np.array([1.0, 0.0])
    # 4 cm from the toe edge: inside the 3 cm region, outside the 5 cm one in front
    assert region_distance(planes, [0.16, 0.1], m, ahead, 0.0) == pytest.approx(0.01)
    assert region_distance(planes, [0.16, 0.1], m, ahead, fm) == pytest.approx(-0.01)
    # 4 cm from the heel edge: the front margin does not reach it; no heading, no front margin
    assert region_distance(planes, [0.04, 0.1], m, ahead, fm) == pytest.approx(0.01)
    assert region_distance(planes, [0.16, 0.1], m, np.zeros(2), fm) == pytest.approx(0.01)
    # the same test as in_recoverable_region's without a front margin
    for xi in ([0.1, 0.1], [0.1, 0.031], [0.1, 0.029], [0.1, -0.05]):
        assert (region_distance(planes, xi, m, ahead, 0.0) >= 0.0) == in_recoverable_region(
            xi, square, m
        )
    # per-edge margins past the inradius: nothing left
    assert offset_polygon(square, edge_margins(normals, 0.06, ahead, 0.09)).shape == (0, 2)


def test_region_of_a_hexagon_with_a_straight_corner() -> None:
    """Closed form: a regular hexagon of circumradius R shrunk by m is the one of circumradius
    R - m / cos 30 deg; a vertex in the middle of an edge (a straight corner) moves in by m
    along that edge's normal."""
    r, m = 0.1, 0.02
    angles = np.radians(np.arange(0.0, 360.0, 60.0))
    hexagon = np.column_stack([r * np.cos(angles), r * np.sin(angles)])
    mid = (hexagon[0] + hexagon[1]) / 2.0
    inner = offset_polygon(np.insert(hexagon, 1, mid, axis=0), m)
    corners = inner[[0, 2, 3, 4, 5, 6]]
    np.testing.assert_allclose(np.hypot(*corners.T), r - m / np.cos(np.radians(30.0)), atol=1e-12)
    np.testing.assert_allclose(inner[1], mid - m * mid / np.linalg.norm(mid), atol=1e-12)
    assert offset_polygon(hexagon, r).shape == (0, 2)  # past the inradius: nothing left


def _soles(y_left: float = 0.073, y_right: float = -0.073) -> dict:
    """Two flat soles 0.2 x 0.1 m facing +x, centred at (0.03, y)."""

    def sole(y: float) -> tuple[np.ndarray, np.ndarray]:
        c = np.array([0.03, y])
        corners = c + np.array([[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]])
        return c, corners

    return {"l_sole": sole(y_left), "r_sole": sole(y_right)}


def test_step_choice_which_foot() -> None:
    """The foot whose step catches the most (the one-step limit's own rule)."""
    soles, omega, limits = _soles(), omega_of(0.54), StepLimits()
    sides = sole_sides(soles)
    assert sides == {"l_sole": 1.0, "r_sole": -1.0}
    # diagonally the unloaded foot steps, past the loaded one (which keeps the CoP's reach)
    assert best_swing(np.array([-0.1, 0.1]), soles, sides, limits, omega, 0.3) == "r_sole"
    assert best_swing(np.array([-0.1, -0.1]), soles, sides, limits, omega, 0.3) == "l_sole"
    assert best_swing(np.array([0.2, 0.1]), soles, sides, limits, omega, 0.3) == "r_sole"
    # straight ahead the feet tie: the first by name
    assert best_swing(np.array([0.3, 0.0]), soles, sides, limits, omega, 0.3) == "l_sole"


def test_one_step_limit_by_feet() -> None:
    """Straight ahead a full step of reach: Koolen's closed form; sideways no non-crossing
    step beats the feet in place; diagonally in between."""
    soles, omega, mass = _soles(), omega_of(0.54), 30.0
    sides = sole_sides(soles)
    limits = StepLimits(max_step=0.25, min_width=0.12, max_width=0.35, swing_s=0.3)
    com = np.array([0.03, 0.0])
    ahead = one_step_limit_by_feet(com, np.array([1.0, 0.0]), soles, sides, limits, omega, mass)
    assert ahead["d_stance_m"] == pytest.approx(0.1)  # the toe line, 10 cm ahead of the CoM
    assert ahead["reach_m"] == pytest.approx(0.25, abs=1e-6)  # a full step, toes past toes
    assert ahead["limit_Ns"] == pytest.approx(one_step_limit(mass, omega, 0.1, 0.25, 0.3), rel=1e-6)
    left = one_step_limit_by_feet(com, np.array([0.0, 1.0]), soles, sides, limits, omega, mass)
    # the unloaded right foot cannot cross: the left sole's outer edge is all there is
    assert left["limit_Ns"] == pytest.approx(mass * omega * 0.123, rel=1e-6)
    # by hand, the loaded left foot stepping out instead: the CoM already 2.3 cm past the
    # right sole's inner edge, the left sole at most max_width beside the right one
    d_s, reach = stance_and_reach("l_sole", com, np.array([0.0, 1.0]), soles, sides, limits)
    assert d_s == pytest.approx(-0.023)
    assert reach == pytest.approx(-0.073 + 0.35 + 0.05 + 0.023, abs=1e-6)
    assert mass * omega * (d_s + reach * math.exp(-omega * 0.3)) < left["limit_Ns"]
    u = np.array([1.0, 1.0]) / math.sqrt(2.0)
    diag = one_step_limit_by_feet(com, u, soles, sides, limits, omega, mass)
    assert diag["swing"] == "r_sole"
    assert (
        mass * omega * diag["d_stance_m"]
        < diag["limit_Ns"]
        < (one_step_limit(mass, omega, diag["d_stance_m"], 0.25, 0.3))
    )


def test_step_gain_by_hand() -> None:
    """Ahead (and behind) a step gains its reach's share, ``L exp(-omega T)`` (the toe line is
    both the stance sole's and the polygon's); sideways nothing (the loaded foot stepping out
    catches less than its sole, the other cannot cross); diagonally in between."""
    soles, omega = _soles(), omega_of(0.54)
    sides = sole_sides(soles)
    limits = StepLimits(max_step=0.25, min_width=0.12, max_width=0.35, swing_s=0.3)
    hull = convex_hull(np.vstack([c for _, c in soles.values()]))
    share = math.exp(-omega * 0.3)
    for xi in ((0.4, 0.0), (-0.3, 0.0)):
        gain = step_gain(np.array(xi), soles, sides, limits, omega, hull)
        assert gain == pytest.approx(0.25 * share, abs=1e-9)
    for xi in ((0.03, 0.3), (0.03, -0.3)):
        assert step_gain(np.array(xi), soles, sides, limits, omega, hull) == pytest.approx(
            0.0, abs=1e-12
        )
    # by hand, sideways: the loaded left foot's step catches 0.35 - 0.023 m past the midpoint
    # at most, its share of it less than the 12.3 cm the left sole's edge holds
    assert -0.023 + (0.35 + 0.023) * share < 0.123
    diag = step_gain(np.array([0.3, 0.3]), soles, sides, limits, omega, hull)
    assert 0.0 < diag < 0.25 * share
    nothing = np.zeros((0, 2))
    assert step_gain(np.array([0.4, 0.0]), soles, sides, limits, omega, nothing) == math.inf


def test_step_choice_where() -> None:
    soles, omega = _soles(), omega_of(0.54)
    sides = sole_sides(soles)
    limits = StepLimits(step_margin=0.03, max_step=0.25, min_width=0.12, swing_s=0.3)
    # a small forward excursion: beyond the capture point predicted about the stance sole
    xi = np.array([0.14, 0.02])  # a little to the left: the left foot loaded, the right steps
    step = choose_step(xi, omega, soles, sides, limits)
    assert (step.swing, step.stance) == ("r_sole", "l_sole")
    cop = np.array([0.13, 0.023])  # the stance sole's point nearest to xi
    np.testing.assert_allclose(step.xi_at_touchdown, cop + (xi - cop) * math.exp(omega * 0.3))
    assert step.target_xy[0] > step.xi_at_touchdown[0]  # past it, along the excursion
    # no crossing: at least min_width beside the stance sole, on the swing foot's side
    assert soles["l_sole"][0][1] - step.target_xy[1] >= 0.12 - 1e-12
    # reach: a far capture point is clamped to max_step from where the foot stands
    far = choose_step(np.array([0.6, -0.07]), omega, soles, sides, limits,
                      swing="r_sole")  # fmt: skip
    assert np.linalg.norm(far.target_xy - soles["r_sole"][0]) == pytest.approx(0.25, abs=1e-9)
    # a capture point that would put the sole on the other foot: kept min_width beside it
    inward = choose_step(np.array([0.14, 0.015]), omega, soles, sides, limits)
    assert inward.swing == "r_sole"
    assert inward.xi_at_touchdown[1] > 0.073 - 0.12  # where xi goes: too close to l_sole
    assert inward.target_xy[1] == pytest.approx(0.073 - 0.12)
    # a shorter time to touchdown predicts less divergence
    later = choose_step(xi, omega, soles, sides, limits, remaining_s=0.1)
    assert np.linalg.norm(later.xi_at_touchdown - cop) < np.linalg.norm(step.xi_at_touchdown - cop)


def test_one_step_limit_against_the_lip() -> None:
    """The closed form against a bisection on the LIP: a point CoP on the edge, after t_s the
    CoP moved l_max further (the step)."""
    mass, z_c, edge, l_max, t_s = 28.9, 0.54, 0.1, 0.2, 0.3
    omega = omega_of(z_c)

    def caught(impulse: float) -> bool:
        v0 = impulse / mass
        # phase 1: CoP on the edge for t_s (closed form of the LIP), then the step
        a = 0.5 * (0.0 - edge + v0 / omega)
        b = 0.5 * (0.0 - edge - v0 / omega)
        e1, e2 = math.exp(omega * t_s), math.exp(-omega * t_s)
        c1 = edge + a * e1 + b * e2
        v1 = omega * (a * e1 - b * e2)
        return _lip_final(c1, v1, omega, edge + l_max, t_end=2.0) <= edge + l_max + 1e-3

    lo, hi = 0.0, 100.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if caught(mid) else (lo, mid)
    closed = one_step_limit(mass, omega, edge, l_max, t_s)
    assert closed == pytest.approx(lo, rel=2e-3)
    assert closed == pytest.approx(mass * omega * (edge + l_max * math.exp(-omega * t_s)))
    assert one_step_limit(mass, omega, edge, 0.0, t_s) == pytest.approx(mass * omega * edge)
    with pytest.raises(ValueError, match="t_s"):
        one_step_limit(mass, omega, edge, l_max, -1.0)


def _push_scene(name: str, stepping: bool = True):  # noqa: ANN202
    sim = simulation_from_scene(resolve_scene(name))
    if stepping:
        sim.attractor("swing_foot").enabled = True
    return sim


def test_release_hook_takes_the_swing_sole_out_of_the_supports() -> None:
    sim = settle(_push_scene("push_recovery"), 0.2)
    step = sim.attractor("swing_foot")
    out = sim.step()
    assert out is not None and set(out.state.contacts) == {"l_sole", "r_sole"}
    step.update_memory(phase="swing", swing="r_sole", t0=sim.time, x0=np.zeros(3), yaw=0.0,
                       target=np.array([0.0, -0.073, 0.0]))  # fmt: skip
    assert sim.controller.released_sites() == ("r_sole",)
    out = sim.step()
    assert out is not None
    assert tuple(out.state.contacts) == ("l_sole",)
    assert "r_sole" in out.state.touching  # FootLanding leaves it to the swing
    step.enabled = False  # an attractor that is off releases nothing
    assert sim.controller.released_sites() == ()


def test_one_step_capture_limit_of_stand() -> None:
    sim = settle(_push_scene("stand", stepping=False), 0.5)
    lim = one_step_capture_limit(sim, 180.0, 0.25, 0.3)
    expected = (
        sim.robot.total_mass * lim["omega"] * (lim["edge_m"] + 0.25 * math.exp(-lim["omega"] * 0.3))
    )
    assert lim["one_step_limit_Ns"] == pytest.approx(expected)
    assert lim["one_step_limit_Ns"] > 1.25 * lim["limit_Ns"]  # what one step can do, backward


def test_no_step_for_the_push_recovery_pushes() -> None:
    """push_recovery's first two pushes (4 N s, front and back) with stepping on: no step."""
    sim = _push_scene("push_recovery")
    step = sim.attractor("swing_foot")
    entered = False
    while sim.time < 4.5:
        assert sim.step() is not None, sim.status.message
        entered |= step.stepping
    assert not entered
    assert steps_taken(sim) == 0


def test_pushes_in_front_are_met_sooner_with_the_front_margin() -> None:
    """`stand`, 0.1 s pushes in front of 1.2-1.5x the feet-in-place limit: with the scene's
    front margin the step comes sooner and the robot stands again, on both feet and at rest,
    after three of the four; without it the step comes once the push has rolled the feet onto
    their toes, and it falls after every one (measured: 1.3-1.5x survived, and none)."""
    limit = capture_limit(settle(_push_scene("stand")), 0.0)["limit_Ns"]
    survived = {}
    for front_margin in (0.02, 0.0):
        count = 0
        for fraction in (1.2, 1.3, 1.4, 1.5):
            sim = settle(_push_scene("stand"))
            assert sim.attractor("swing_foot").front_margin == 0.02  # the scene's
            sim.attractor("swing_foot").update(front_margin=front_margin)
            count += survives_push(sim, 0.0, fraction * limit, 0.1, stepping=True)
            assert steps_taken(sim) >= 1
        survived[front_margin] = count
    assert survived[0.02] >= 3 and survived[0.0] <= 1, survived


def _run_push_step():  # noqa: ANN202
    sim = _push_scene("push_step", stepping=False)  # the scene turns it on
    assert sim.attractor("swing_foot").enabled
    feet = {s: sim.data.site(s).xpos.copy() for s in ("l_sole", "r_sole")}
    moved = 0.0
    while sim.time < 6.0 and sim.step() is not None:
        moved = max(moved, *(np.linalg.norm(sim.data.site(s).xpos[:2] - p[:2])
                             for s, p in feet.items()))  # fmt: skip
    return sim, moved


def test_push_step_is_survived_with_a_step() -> None:
    """The scene's push (1.05x the feet-in-place limit, backward): one step or more, no fall,
    at rest at the end (t = 6 s) with both feet flat on the floor, supports again."""
    sim, moved = _run_push_step()
    assert sim.status.ok, sim.status.message
    assert steps_taken(sim) >= 1
    assert moved > 0.1  # a foot went more than 10 cm from where it stood
    for site in ("l_sole", "r_sole"):
        assert abs(float(sim.data.site(site).xpos[2])) < 0.005
        assert float(sim.data.site(site).xmat[8]) > math.cos(math.radians(2.0))  # flat
    assert float(np.abs(sim.data.qvel).max()) < 0.2  # at rest
    out = sim.step()
    assert out is not None and set(out.state.contacts) == {"l_sole", "r_sole"}


def test_no_step_that_gains_less_than_min_gain() -> None:
    """The push_step push with ``min_gain`` above what its step catches more than the feet in
    place (6 cm): no step is taken, and the robot falls as with stepping off."""
    sim = _push_scene("push_step", stepping=False)
    step = sim.attractor("swing_foot")
    step.update(min_gain=0.1)
    stepped = False
    while sim.time < 6.0 and sim.step() is not None:
        stepped |= step.stepping
    assert not stepped and steps_taken(sim) == 0
    assert not sim.status.ok


def test_without_stepping_the_push_step_push_is_a_fall() -> None:
    """The same push with the scene's stepping switched off: the feet in place do not hold it
    (it is past their limit), the robot falls."""
    sim = _push_scene("push_step", stepping=False)
    sim.attractor("swing_foot").enabled = False
    while sim.time < 6.0 and sim.step() is not None:
        pass
    assert not sim.status.ok


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0])
def test_step_choice_is_clamped_to_max_width(yaw_deg: float) -> None:
    """A sideways capture point far out: the reach alone would land the left sole wider than
    max_width beside the stance (right) sole; the footstep is max_width beside it, along the
    stance sole's lateral axis, whatever the feet's yaw."""
    yaw = math.radians(yaw_deg)
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    soles = {s: (rot @ c, corners @ rot.T) for s, (c, corners) in _soles().items()}
    sides = sole_sides(soles)
    omega = omega_of(0.54)
    limits = StepLimits(step_margin=0.03, max_step=0.25, min_width=0.12, max_width=0.2)
    xi = rot @ np.array([0.03, 0.2])  # to the left, beyond the left sole
    step = choose_step(xi, omega, soles, sides, limits, swing="l_sole")
    assert (step.swing, step.stance) == ("l_sole", "r_sole")
    c_st, c_sw = soles["r_sole"][0], soles["l_sole"][0]
    fwd, lat = rot @ np.array([1.0, 0.0]), rot @ np.array([0.0, 1.0])
    # unclamped: the capture point at touchdown is past the reach, which alone lands the
    # sole max_step further out, 0.146 + 0.25 m beside the stance sole
    assert (step.xi_at_touchdown - c_st) @ lat > 0.146 + 0.25
    assert (c_sw + 0.25 * lat - c_st) @ lat == pytest.approx(0.396)
    assert 0.396 > limits.max_width
    # clamped: max_width beside the stance sole, its forward offset kept (0: straight out)
    np.testing.assert_allclose(step.target_xy, c_st + limits.max_width * lat, atol=1e-9)
    assert (step.target_xy - c_st) @ lat == pytest.approx(limits.max_width, abs=1e-12)
    assert (step.target_xy - c_st) @ fwd == pytest.approx(0.0, abs=1e-9)


def test_no_second_step_before_the_cooldown() -> None:
    """Just after a touchdown, with the capture point outside the region (a margin larger than
    the feet), the next step waits ``cooldown`` after the touchdown, counted in ticks, and
    starts on the first tick after it."""
    sim = settle(_push_scene("push_recovery"), 0.2)
    step = sim.attractor("swing_foot")
    assert not step.stepping
    assert step.cooldown == pytest.approx(0.05)
    step.region_margin = 0.5  # every capture point is past what the feet in place recover
    t_land = sim.time
    step.update_memory(phase="idle", t_land=t_land, steps=1)  # as a touchdown leaves it
    dt = float(sim.model.opt.timestep)
    idle_ticks = 0
    while True:
        t = sim.time  # the tick's time, as the attractor reads it
        assert sim.step() is not None, sim.status.message
        if t - t_land < step.cooldown:
            assert not step.stepping, (idle_ticks, t - t_land)
            idle_ticks += 1
        else:
            assert step.stepping, (idle_ticks, t - t_land)
            break
    assert idle_ticks >= round(step.cooldown / dt) > 1


def test_the_drawn_region_is_the_region_of_the_polygon_to_a_tenth_of_a_millimetre() -> None:
    """The page's region (reused while the polygon moves by microns) is the region of the
    polygon rounded to 0.1 mm: within 0.1 mm of the exact one, and a new one when the
    polygon moves by more."""
    from wbmc.attractors.swing_foot import drawn_region

    square = convex_hull(np.array([[0.0, 0.0], [0.2, 0.0], [0.2, 0.2], [0.0, 0.2]]))
    exact = offset_polygon(square, 0.03)
    drawn = drawn_region(square + 1e-6, 0.03)
    np.testing.assert_allclose(drawn, exact, atol=1e-4)
    assert drawn_region(square + 2e-6, 0.03) is drawn  # (reused)
    moved = drawn_region(square + 0.01, 0.03)
    np.testing.assert_allclose(moved, exact + 0.01, atol=1e-4)
    assert drawn_region(square, 0.05).shape == offset_polygon(square, 0.05).shape
    ahead = np.array([1.0, 0.0])  # the front margin: the toe edge moved 2 cm more
    fronted = drawn_region(square, 0.03, ahead, 0.02)
    np.testing.assert_allclose(fronted.max(axis=0), [0.15, 0.17], atol=1e-12)
    np.testing.assert_allclose(fronted.min(axis=0), [0.03, 0.03], atol=1e-12)
