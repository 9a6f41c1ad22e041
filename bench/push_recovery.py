"""The largest trunk push a robot survives (COMAN in `stand`; `--scene quadruped`), per direction,
against the physical limit.

For each horizontal direction (``--directions``: 8 by default, every 45 degrees) and push
duration (``--push-durations``, default 0.1 s), bisection finds the largest impulse [N s] of
a push on the torso (COMAN's DWYTorso, another robot's root body) that the controller
survives: no fall, no stepping foot (a sole or point foot more than 5 cm from where it stood at
any time, or more than 2 cm at the end: a foot may lift and land back), at rest on every foot
3 s later.
Beside it: the capture-point limit for feet in place, the impulse that puts the
instantaneous capture point on the support polygon's edge, ``J = m * omega * d``,
``omega = sqrt(g / z_com)``, d the CoM's distance to the edge in that direction.

    python bench/push_recovery.py [--scene stand] [--iters 7] [--directions 16]
        [--push-durations 0.05,0.1,0.2,0.3] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import time

import numpy as np

from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.sim import Simulation
from wbmc.support import FOOT_GEOMS, box_sole_corners, convex_hull, distance_to_edge_along

DIRECTIONS_DEG = (0, 45, 90, 135, 180, 225, 270, 315)  # from +x (front) toward +y (left)
G = 9.81
SETTLE_S = 1.0
AFTER_S = 3.0
FOOT_STEP_M = 0.05  # a sole this far from where it stood has stepped
FOOT_BACK_M = 0.02  # and must end within this of it


def settled(scene: str) -> Simulation:
    sim = simulation_from_scene(resolve_scene(scene))
    while sim.time < SETTLE_S:
        sim.step()
    return sim


def has_body(sim: Simulation, name: str) -> bool:
    import mujoco

    return mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0


def push_body(sim: Simulation) -> str:
    """COMAN's torso, or another robot's root body (its trunk)."""
    return "DWYTorso" if has_body(sim, "DWYTorso") else sim.coman.root_body


def capture_limit(sim: Simulation, direction_deg: float) -> dict[str, float]:
    m, d = sim.model, sim.data
    if sim.coman.point_contacts:  # point feet: the polygon of the feet
        corners = np.array([d.site(s).xpos for s in sim.coman.contact_sites])
    else:
        corners = np.vstack([box_sole_corners(m, d, g) for g in FOOT_GEOMS])
    hull = convex_hull(corners)
    com = d.subtree_com[m.body(sim.coman.root_body).id]
    a = math.radians(direction_deg)
    dist = distance_to_edge_along(com, hull, np.array([math.cos(a), math.sin(a)]))
    omega = math.sqrt(G / com[2])
    mass = sim.coman.total_mass
    return {"edge_m": dist, "omega": omega, "limit_Ns": mass * omega * dist}


def survives(scene: str, direction_deg: float, impulse: float, push_s: float) -> bool:
    sim = settled(scene)
    soles = {s: sim.data.site(s).xpos.copy() for s in sim.coman.contact_sites}
    a = math.radians(direction_deg)
    force = impulse / push_s * np.array([math.cos(a), math.sin(a), 0.0])
    sim.add_push(push_body(sim), force, push_s)
    t_end = sim.time + push_s + AFTER_S
    while sim.time < t_end:
        if sim.step() is None:
            return False  # fell or diverged
        for s, p0 in soles.items():
            if np.linalg.norm(sim.data.site(s).xpos[:2] - p0[:2]) > FOOT_STEP_M:
                return False  # a foot stepped (or slid far)
    state = sim.read_state()
    at_rest = float(np.abs(sim.data.qvel).max()) < 0.2
    back = all(np.linalg.norm(sim.data.site(s).xpos - p0) < FOOT_BACK_M for s, p0 in soles.items())
    return at_rest and back and len(state.contacts) == len(soles)


def bisect(args: tuple[str, float, float, int, float]) -> dict[str, float]:
    scene, direction, hi, iters, push_s = args
    lo = 0.0
    if survives(scene, direction, hi, push_s):  # grow the bracket if the guess was too low
        lo = hi
        hi *= 2.0
        while survives(scene, direction, hi, push_s) and hi < 200:
            lo, hi = hi, hi * 2.0
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if survives(scene, direction, mid, push_s):
            lo = mid
        else:
            hi = mid
    return {"direction_deg": direction, "max_impulse_Ns": lo, "bracket_hi_Ns": hi}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="scenes/stand.toml")
    parser.add_argument("--iters", type=int, default=7, help="bisection steps per direction")
    parser.add_argument(
        "--push-durations", default="0.1", help="comma-separated push durations [s]"
    )
    parser.add_argument(
        "--push-duration", type=float, default=None, help="one push duration [s] (old flag)"
    )
    parser.add_argument(
        "--directions", type=int, default=len(DIRECTIONS_DEG), help="evenly spaced, from front"
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    durations = (
        [args.push_duration]
        if args.push_duration is not None
        else [float(x) for x in args.push_durations.split(",")]
    )
    directions = [round(360.0 * k / args.directions, 3) for k in range(args.directions)]

    t0 = time.perf_counter()
    sim = settled(args.scene)
    limits = {d: capture_limit(sim, d) for d in directions}
    jobs = [
        (args.scene, d, max(0.5, 0.8 * limits[d]["limit_Ns"]), args.iters, push_s)
        for push_s in durations
        for d in directions
    ]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        results = pool.map(bisect, jobs)
    wall = time.perf_counter() - t0

    rows = []
    for (_, d, _, _, push_s), res in zip(jobs, results, strict=True):
        lim = limits[d]
        rows.append(
            {
                "push_duration_s": push_s,
                "direction_deg": d,
                "edge_m": round(lim["edge_m"], 4),
                "capture_limit_Ns": round(lim["limit_Ns"], 3),
                "max_impulse_Ns": round(res["max_impulse_Ns"], 3),
                "ratio": round(res["max_impulse_Ns"] / lim["limit_Ns"], 3),
            }
        )
    print(f"push recovery, scene {args.scene}, pushes on the torso")
    print(
        f"{'push [s]':>8} {'dir [deg]':>9} {'edge [m]':>9} {'limit [N s]':>12} "
        f"{'survived [N s]':>15} {'ratio':>6}"
    )
    for r in rows:
        print(
            f"{r['push_duration_s']:>8.2f} {r['direction_deg']:>9.1f} {r['edge_m']:>9.3f} "
            f"{r['capture_limit_Ns']:>12.2f} {r['max_impulse_Ns']:>15.2f} {r['ratio']:>6.2f}"
        )
    for push_s in durations:
        worst = min((r for r in rows if r["push_duration_s"] == push_s), key=lambda r: r["ratio"])
        print(
            f"{push_s:.2f} s pushes: min ratio {worst['ratio']:.2f} at "
            f"{worst['direction_deg']:.1f} deg"
        )
    print(f"min ratio {min(r['ratio'] for r in rows):.2f} (goal >= 0.65), wall {wall:.0f} s")
    if args.json:
        print(
            json.dumps(
                {"rows": rows, "omega": round(limits[0.0]["omega"], 4), "wall_s": round(wall, 1)}
            )
        )


if __name__ == "__main__":
    main()
