"""Push recovery: the capture-point limit of a push and whether a robot survives one.

The capture-point limit for feet in place is the impulse that puts the instantaneous capture
point on the support polygon's edge, ``J = m * omega * d``, ``omega = sqrt(g / z_com)``, d the
CoM's distance to the edge in the push's direction. A push is survived when the robot does not
fall, no foot steps (a sole or point foot more than ``FOOT_STEP_M`` from where it stood at any
time, or more than ``FOOT_BACK_M`` at the end: a foot may lift and land back) and it is at rest
on every foot ``after_s`` later. ``bench/push_recovery.py`` and the weight tuning use these.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from wbmc.contacts import foot_geom
from wbmc.sim import PUSH_MAX_FORCE_N, Simulation
from wbmc.stepping.steps import omega_of
from wbmc.stepping.support import (
    box_sole_corners,
    contact_corners,
    contact_position,
    convex_hull,
    distance_to_edge_along,
)

SETTLE_S = 1.0  # [s] standing before the push
AFTER_S = 3.0  # [s] after it, to be at rest
FOOT_STEP_M = 0.05  # a foot this far from where it stood has stepped
FOOT_BACK_M = 0.02  # and must end within this of it
REST_QVEL = 0.2  # [rad/s, m/s] at rest: every |qvel| below this


def push_body(sim: Simulation) -> str:
    """Where a robot is pushed: its model's ``wbmc:push_body`` (COMAN's torso), by default a
    floating robot's root body (its trunk), a fixed-base robot's last body (the base itself
    cannot move)."""
    return sim.robot.push_body


def __getattr__(name: str) -> str:
    """Deprecated: ``TORSO_BODY``, the default model's (COMAN's) push body."""
    if name == "TORSO_BODY":
        from wbmc.model import default_model_data

        return default_model_data().push_body
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def settle(sim: Simulation, seconds: float = SETTLE_S) -> Simulation:
    while sim.time < seconds:
        if sim.step() is None:
            break
    return sim


def capture_limit(sim: Simulation, direction_deg: float) -> dict[str, float]:
    """The capture-point limit [N s] of a push in ``direction_deg`` (from +x toward +y) and
    its parts: the CoM's distance to the support polygon's edge [m] and omega [1/s]."""
    m, d = sim.model, sim.data
    hull = convex_hull(support_corners(sim))
    com = d.subtree_com[m.body(sim.robot.root_body).id]
    a = math.radians(direction_deg)
    dist = distance_to_edge_along(com, hull, np.array([math.cos(a), math.sin(a)]))
    omega = omega_of(float(com[2]))
    mass = sim.robot.total_mass
    return {"edge_m": dist, "omega": omega, "limit_Ns": mass * omega * dist}


def support_corners(sim: Simulation) -> np.ndarray:
    """World points (k x 3) [m] of the support polygon: every support's geoms' bottom points
    (a sole's box corners, a point foot's sphere bottom, a body's several geoms' bottoms:
    :func:`wbmc.stepping.support.contact_corners`)."""
    m, d, points = sim.model, sim.data, sim.robot.contact_points
    return np.vstack([contact_corners(m, d, points[s]) for s in sim.robot.contact_sites])


def feet_positions(sim: Simulation) -> dict[str, np.ndarray]:
    """World position (3,) [m] of each support's contact frame (a site, a geom or a body)."""
    m, d, points = sim.model, sim.data, sim.robot.contact_points
    return {s: contact_position(m, d, points[s]).copy() for s in sim.robot.contact_sites}


def one_step_capture_limit(
    sim: Simulation, direction_deg: float, l_max: float, t_s: float
) -> dict[str, float]:
    """:func:`capture_limit` with two one-step limits beside it (Koolen et al.
    2012): ``one_step_limit_Ns`` = ``m omega (d_edge + l_max exp(-omega t_s))`` (a step of
    reach ``l_max`` [m] beyond the polygon's edge after ``t_s`` [s]: what any one step could
    do, :func:`wbmc.stepping.steps.one_step_limit`), and ``feet_step_limit_Ns`` for the steps this
    robot's stepping attractor may take (one foot steps, the other stands, no crossing:
    :func:`wbmc.stepping.steps.one_step_limit_by_feet`, with the attractor's limits, ``max_step =
    l_max`` and ``swing_s = t_s``), and ``cross_step_limit_Ns`` with crossing steps allowed
    too (the soles 2 cm apart: :func:`wbmc.stepping.crossing.one_step_limit_crossing`)."""
    from dataclasses import replace

    from wbmc.stepping.crossing import one_step_limit_crossing
    from wbmc.stepping.steps import StepLimits, one_step_limit, one_step_limit_by_feet, sole_sides

    lim = capture_limit(sim, direction_deg)
    mass = sim.robot.total_mass
    lim["one_step_limit_Ns"] = one_step_limit(mass, lim["omega"], lim["edge_m"], l_max, t_s)
    if len(sim.robot.soles) == 2:
        soles = {}
        for site in sim.robot.soles:
            corners = box_sole_corners(sim.model, sim.data, foot_geom(sim.model, site))[:, :2]
            soles[site] = (corners.mean(axis=0), corners)
        steps = sim.controller.attractor_set.step_limits()  # (None: no stepping attractor)
        limits = replace(steps if steps is not None else StepLimits(), max_step=l_max,
                         swing_s=t_s)  # fmt: skip
        a = math.radians(direction_deg)
        u = np.array([math.cos(a), math.sin(a)])
        com = sim.data.subtree_com[sim.model.body(sim.robot.root_body).id]
        feet = one_step_limit_by_feet(com[:2], u, soles, sole_sides(soles), limits, lim["omega"],
                                      mass)  # fmt: skip
        lim["feet_step_limit_Ns"] = float(feet["limit_Ns"])
        cross = one_step_limit_crossing(com[:2], u, soles, limits, lim["omega"], mass)
        lim["cross_step_limit_Ns"] = float(cross["limit_Ns"])
    return lim


def set_stepping(sim: Simulation, on: bool) -> bool:
    """Switch the simulation's stepping attractors (those that release supports) on
    or off; whether it has one."""
    return sim.controller.attractor_set.set_stepping(on)


def steps_taken(sim: Simulation) -> int:
    """Steps the stepping attractors took since the last reset (0 without stepping)."""
    return sim.controller.attractor_set.steps_taken()


def survives_push(
    sim: Simulation,
    direction_deg: float,
    impulse: float,
    push_s: float,
    after_s: float = AFTER_S,
    stepping: bool = False,
) -> bool:
    """Push a settled ``sim`` (impulse [N s] over ``push_s`` [s]) and tell whether it
    survives (see the module docstring). Consumes the simulation. Without ``stepping`` a
    stepping attractor of the scene is switched off first; with it feet may step,
    and survived is no fall, at rest ``after_s`` later with every foot flat on the floor (a
    support, its sole within ``FOOT_BACK_M`` of the floor)."""
    if not stepping:  # the feet in place: a scene's stepping attractor off for the push
        set_stepping(sim, False)
    feet = feet_positions(sim)
    a = math.radians(direction_deg)
    force = impulse / push_s * np.array([math.cos(a), math.sin(a), 0.0])
    sim.add_push(push_body(sim), force, push_s)
    t_end = sim.time + push_s + after_s
    while sim.time < t_end:
        if sim.step() is None:
            return False  # fell or diverged
        if stepping:
            continue
        for s, p in feet_positions(sim).items():
            if np.linalg.norm(p[:2] - feet[s][:2]) > FOOT_STEP_M:
                return False  # a foot stepped (or slid far)
    state = sim.read_state()
    at_rest = float(np.abs(sim.data.qvel).max()) < REST_QVEL
    now = feet_positions(sim)
    if stepping:
        flat = all(abs(float(now[s][2] - p0[2])) < FOOT_BACK_M for s, p0 in feet.items())
        return at_rest and flat and len(state.contacts) == len(feet)
    back = all(np.linalg.norm(now[s] - p0) < FOOT_BACK_M for s, p0 in feet.items())
    return at_rest and back and len(state.contacts) == len(feet)


def max_impulse(
    make_sim: Callable[[], Simulation],
    direction_deg: float,
    guess: float,
    iters: int,
    push_s: float,
    after_s: float = AFTER_S,
    stepping: bool = False,
) -> tuple[float, float]:
    """The largest impulse [N s] survived in a direction, by bisection (``iters`` steps from a
    bracket grown from ``guess``): (survived, first failed). The bracket grows up to the largest
    push a simulation takes (``PUSH_MAX_FORCE_N`` for ``push_s``); survived there: (that, inf).
    ``stepping``: see :func:`survives_push`."""

    def ok(impulse: float) -> bool:
        sim = settle(make_sim())
        return survives_push(sim, direction_deg, impulse, push_s, after_s, stepping)

    cap = PUSH_MAX_FORCE_N * push_s  # [N s]
    lo, hi = 0.0, min(guess, cap)
    if ok(hi):  # grow the bracket if the guess was too low
        lo, hi = hi, min(hi * 2.0, cap)
        while lo < cap and ok(hi):
            lo, hi = hi, min(hi * 2.0, cap)
        if lo >= cap:
            return lo, math.inf  # the largest push allowed is survived
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


__all__ = [
    "AFTER_S",
    "FOOT_BACK_M",
    "FOOT_STEP_M",
    "SETTLE_S",
    "capture_limit",
    "feet_positions",
    "max_impulse",
    "one_step_capture_limit",
    "push_body",
    "set_stepping",
    "settle",
    "steps_taken",
    "support_corners",
    "survives_push",
]
