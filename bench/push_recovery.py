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

With ``--stepping`` the scene's stepping attractor (``swing_foot``) is on, a foot
may step (survived: no fall, at rest 3 s later with both feet flat on the floor), and rows gain
the one-step capture limit (Koolen et al. 2012: ``m omega (d_edge + l_max exp(-omega t_s))``,
l_max the attractor's ``max_step``, t_s its ``swing_s``: what any one step of that reach and
time could do), the one-step limit of the steps this robot may take (``feet_step_limit_Ns``:
one foot steps, the other stands, no crossing; :func:`wbmc.stepping.steps.one_step_limit_by_feet`),
the same with crossing steps allowed (``cross_step_limit_Ns``: the swing sole anywhere in reach,
2 cm clear of the stance sole; :func:`wbmc.stepping.crossing.one_step_limit_crossing`), each as
a multiple of the feet-in-place limit (``feet_step_x``, ``cross_step_x``: what one step could
reach at best), the ratios and ``steps_at_max`` (the steps taken in the run at the largest impulse
survived). Without ``--stepping`` the scene's stepping attractor is off (feet in place).

    python bench/push_recovery.py [--scene stand] [--iters 7] [--directions 16]
        [--push-durations 0.05,0.1,0.2,0.3] [--stepping] [--json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time

from wbmc.push import (  # capture_limit: tests import it from here
    capture_limit,
    max_impulse,
    one_step_capture_limit,
    set_stepping,
    settle,
    steps_taken,
    survives_push,
)
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.sim import Simulation

__all__ = ["capture_limit", "make", "settled", "survives"]

DIRECTIONS_DEG = (0, 45, 90, 135, 180, 225, 270, 315)  # from +x (front) toward +y (left)


def make(scene: str, stepping: bool = False) -> Simulation:
    """The scene's simulation, its stepping attractor on with ``stepping``, else
    off (the feet in place, whatever the scene says)."""
    sim = simulation_from_scene(resolve_scene(scene))
    # the scene's own setting overridden: feet in place, or not
    if not set_stepping(sim, stepping) and stepping:
        raise SystemExit(f"--stepping: scene {scene!r} has no stepping attractor (swing_foot)")
    return sim


def settled(scene: str, stepping: bool = False) -> Simulation:
    return settle(make(scene, stepping))


def survives(
    scene: str, direction_deg: float, impulse: float, push_s: float, stepping: bool = False
) -> bool:
    return survives_push(
        settled(scene, stepping), direction_deg, impulse, push_s, stepping=stepping
    )


def bisect(args: tuple[str, float, float, int, float, bool]) -> dict[str, float]:
    scene, direction, hi, iters, push_s, stepping = args
    lo, hi = max_impulse(
        lambda: make(scene, stepping), direction, hi, iters, push_s, stepping=stepping
    )
    out = {"direction_deg": direction, "max_impulse_Ns": lo, "bracket_hi_Ns": hi}
    if stepping:  # the run at the largest impulse survived, again (deterministic): its steps
        sim = settled(scene, True)
        if lo > 0:
            survives_push(sim, direction, lo, push_s, stepping=True)
        out["steps_at_max"] = steps_taken(sim)
    return out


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
    parser.add_argument("--stepping", action="store_true", help="stepping on: a foot may step")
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
    if args.stepping:  # the one-step limits with the stepping attractor's reach and time
        step = make(args.scene, True).attractor("swing_foot")
        l_max, t_s = float(step.max_step), float(step.swing_s)  # type: ignore[attr-defined]
        limits = {d: one_step_capture_limit(sim, d, l_max, t_s) for d in directions}
    else:  # (a robot without soles has no stepping attractor: the quadruped)
        limits = {d: capture_limit(sim, d) for d in directions}
    guess = 1.0 if args.stepping else 0.8  # x the feet-in-place limit
    jobs = [
        (args.scene, d, max(0.5, guess * limits[d]["limit_Ns"]), args.iters, push_s, args.stepping)
        for push_s in durations
        for d in directions
    ]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        results = pool.map(bisect, jobs)
    wall = time.perf_counter() - t0

    rows = []
    for (_, d, _, _, push_s, _), res in zip(jobs, results, strict=True):
        lim = limits[d]
        row = {
            "push_duration_s": push_s,
            "direction_deg": d,
            "edge_m": round(lim["edge_m"], 4),
            "capture_limit_Ns": round(lim["limit_Ns"], 3),
            "max_impulse_Ns": round(res["max_impulse_Ns"], 3),
            "ratio": round(res["max_impulse_Ns"] / lim["limit_Ns"], 3),
        }
        if args.stepping:
            row["one_step_limit_Ns"] = round(lim["one_step_limit_Ns"], 3)
            row["ratio_one_step"] = round(res["max_impulse_Ns"] / lim["one_step_limit_Ns"], 3)
            if "feet_step_limit_Ns" in lim:  # the steps this robot may take (no crossing)
                row["feet_step_limit_Ns"] = round(lim["feet_step_limit_Ns"], 3)
                row["ratio_feet_step"] = round(res["max_impulse_Ns"] / lim["feet_step_limit_Ns"], 3)
                row["feet_step_x"] = round(lim["feet_step_limit_Ns"] / lim["limit_Ns"], 3)
                row["cross_step_limit_Ns"] = round(lim["cross_step_limit_Ns"], 3)
                row["cross_step_x"] = round(lim["cross_step_limit_Ns"] / lim["limit_Ns"], 3)
            row["steps_at_max"] = int(res["steps_at_max"])
        rows.append(row)
    mode = "stepping on" if args.stepping else "feet in place"
    print(f"push recovery, scene {args.scene}, pushes on the torso, {mode}")
    extra = (
        f" {'1-step [N s]':>13} {'ratio1':>6} {'feet-step':>10} {'ratioF':>6} {'stepX':>6}"
        f" {'crossX':>6} {'steps':>5}"
        if args.stepping
        else ""
    )
    print(
        f"{'push [s]':>8} {'dir [deg]':>9} {'edge [m]':>9} {'limit [N s]':>12} "
        f"{'survived [N s]':>15} {'ratio':>6}" + extra
    )
    for r in rows:
        tail = (
            f" {r['one_step_limit_Ns']:>13.2f} {r['ratio_one_step']:>6.2f}"
            f" {r.get('feet_step_limit_Ns', float('nan')):>10.2f}"
            f" {r.get('ratio_feet_step', float('nan')):>6.2f}"
            f" {r.get('feet_step_x', float('nan')):>6.2f}"
            f" {r.get('cross_step_x', float('nan')):>6.2f}"
            f" {r['steps_at_max']:>5d}"
            if args.stepping
            else ""
        )
        print(
            f"{r['push_duration_s']:>8.2f} {r['direction_deg']:>9.1f} {r['edge_m']:>9.3f} "
            f"{r['capture_limit_Ns']:>12.2f} {r['max_impulse_Ns']:>15.2f} {r['ratio']:>6.2f}" + tail
        )
    for push_s in durations:
        worst = min((r for r in rows if r["push_duration_s"] == push_s), key=lambda r: r["ratio"])
        print(
            f"{push_s:.2f} s pushes: min ratio {worst['ratio']:.2f} at "
            f"{worst['direction_deg']:.1f} deg"
        )
    goal = 1.25 if args.stepping else 0.65
    print(f"min ratio {min(r['ratio'] for r in rows):.2f} (goal >= {goal}), wall {wall:.0f} s")
    if args.json:
        print(
            json.dumps(
                {"rows": rows, "omega": round(limits[0.0]["omega"], 4), "wall_s": round(wall, 1)}
            )
        )


if __name__ == "__main__":
    main()
