"""``wbmc init MODEL.xml [--out FILE] [--json] [--tune]``: bring a robot in with one command.

From the model alone (:func:`wbmc.bringup.init_scene`: supports, posture, hands, push body,
scaled parameters) it writes a scene, then checks it and prints a report:

- **stands**: 10 s under the WBMC without falling, no support moving more than
  :data:`MAX_SLIP_M` (``max_foot_slip_m``: the largest displacement of any support's contact
  point from where it stood, sampled every 10 ms);
- **capture limit** (feet in place, :func:`wbmc.push.capture_limit`): ``J = m omega d`` per
  direction after 1 s of standing (``capture_limit_Ns``, direction [deg] -> N s);
- **push fraction**: the largest 0.1 s torso push survived (:func:`wbmc.push.survives_push`:
  no fall, no foot stepping, at rest 3 s later), by a coarse bisection
  (:data:`PUSH_ITERS` steps) in 8 directions, as a fraction of that direction's capture limit
  (``push_fraction``);
- **reach**: for a robot with hands, the first hand's end effector (EEff, Eq. 16) given a
  target 20 cm in front of where the hand is after 2 s of standing (along the root body's
  heading), the distance [m] from it after :data:`REACH_S` s, the feet still in place
  (``reach_error_m``; null without hands).

On a robot standing on full soles it also measures the scene with FootLanding's ``press``
(a lifted sole pressed back onto the floor, :mod:`wbmc.app.init_robot_press`) and keeps it if
the weakest push is stronger (``press`` in the report).

``--tune`` then improves the weights with ``wbmc tune`` (Ray, a small study on the written
scene) and reports the figures before and after. Exit codes: 0 the robot stands; 1 it falls
(the report says when); 2 bad input (naming what); 3 a bug (one line, the traceback in
``wbmc-error.log``).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from wbmc.app.init_robot_press import choose_press

DIRECTIONS_DEG = (0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0)  # from +x toward +y
STAND_S = 10.0  # [s]
MAX_SLIP_M = 0.01  # [m] a support moving more than this has not stood still
PUSH_S = 0.1  # [s] the push's duration
PUSH_ITERS = 4  # bisection steps per direction (a coarse figure: 1/16 of the bracket)
PUSH_GUESS = 0.5  # the first impulse tried, x the capture limit
REACH_M = 0.20  # [m] the hand target's distance in front of the hand
REACH_S = 5.0  # [s] settling time of the reach
REACH_SETTLE_S = 2.0  # [s] standing before the target is set (H1 rises 5 cm in its first 2 s)
SAMPLE_S = 0.01  # [s] how often the slip is sampled


@dataclass
class StandResult:
    stands: bool
    fell_at_s: float | None
    max_foot_slip_m: float


def _sim(scene_text: str):  # noqa: ANN202 - a wbmc.sim.Simulation
    from wbmc.scene import parse_scene_text, simulation_from_scene

    return simulation_from_scene(parse_scene_text(scene_text, "<wbmc init>"))


def _run_for(sim, seconds: float) -> tuple[float | None, float]:  # noqa: ANN001
    """Step ``sim`` ``seconds``; (fell at [s] or None, max support displacement [m])."""
    from wbmc.push import feet_positions

    start = feet_positions(sim)
    slip = 0.0
    every = max(1, round(SAMPLE_S / sim.model.opt.timestep))
    k = 0
    t_end = sim.time + seconds
    while sim.time < t_end - 1e-9:
        if sim.step() is None:
            return sim.time, slip
        k += 1
        if k % every == 0:
            now = feet_positions(sim)
            slip = max(slip, max(float(np.linalg.norm(now[s] - start[s])) for s in start))
    return None, slip


def stand_check(scene_text: str, seconds: float = STAND_S) -> StandResult:
    """Stand ``seconds`` under the scene: no fall and no support moving > :data:`MAX_SLIP_M`."""
    fell, slip = _run_for(_sim(scene_text), seconds)
    return StandResult(stands=fell is None and slip <= MAX_SLIP_M, fell_at_s=fell,
                       max_foot_slip_m=slip)  # fmt: skip


def capture_limits(scene_text: str) -> dict[float, float]:
    """The feet-in-place capture limit [N s] per direction after 1 s of standing."""
    from wbmc.push import capture_limit, settle

    sim = settle(_sim(scene_text))
    return {d: float(capture_limit(sim, d)["limit_Ns"]) for d in DIRECTIONS_DEG}


def push_fraction(scene_text: str, direction_deg: float, limit_ns: float) -> float:
    """The largest 0.1 s push survived in a direction, as a fraction of ``limit_ns``
    (a bisection of :data:`PUSH_ITERS` steps from :data:`PUSH_GUESS` of it)."""
    from wbmc.push import max_impulse

    if not limit_ns > 0:
        return 0.0
    lo, _ = max_impulse(lambda: _sim(scene_text), direction_deg, PUSH_GUESS * limit_ns,
                        PUSH_ITERS, PUSH_S)  # fmt: skip
    return lo / limit_ns


def push_fractions(scene_text: str, limits: dict[float, float]) -> dict[float, float]:
    """:func:`push_fraction` in every direction (two processes: the machine's cores)."""
    import multiprocessing as mp

    jobs = [(scene_text, d, limits[d]) for d in DIRECTIONS_DEG]
    with mp.get_context("spawn").Pool(2) as pool:
        fractions = pool.starmap(push_fraction, jobs)
    return dict(zip(DIRECTIONS_DEG, fractions, strict=True))


def reach_error(scene_text: str, hand: str | None) -> tuple[float | None, bool]:
    """(the hand's distance [m] to a target :data:`REACH_M` in front of it after
    :data:`REACH_S` s, whether the robot stood through it); (None, True) without a hand."""
    from wbmc.attractors import site_attractor_name

    if hand is None:
        return None, True
    sim = _sim(scene_text)
    fell, _ = _run_for(sim, REACH_SETTLE_S)  # standing first, as a user drags the target then
    if fell is not None:
        return None, False
    root = sim.model.body(sim.robot.root_body).id
    heading = sim.data.xmat[root].reshape(3, 3)[:, 0].copy()
    heading[2] = 0.0
    heading /= max(float(np.linalg.norm(heading)), 1e-12)
    target = sim.data.site(hand).xpos + REACH_M * heading
    ee = sim.attractor(site_attractor_name(hand))
    ee.target = target.copy()
    ee.enabled = True
    fell, slip = _run_for(sim, REACH_S)
    if fell is not None:
        return None, False
    return float(np.linalg.norm(sim.data.site(hand).xpos - target)), slip <= MAX_SLIP_M


def measure(scene_text: str, hands: tuple[str, ...], pushes: bool = True) -> dict[str, Any]:
    """Every figure of the report for a scene."""
    stand = stand_check(scene_text)
    out: dict[str, Any] = {
        "stands": stand.stands,
        "fell_at_s": stand.fell_at_s,
        "max_foot_slip_m": stand.max_foot_slip_m,
    }
    if stand.fell_at_s is not None:
        out.update(capture_limit_Ns=None, push_fraction=None, reach_error_m=None)
        return out
    limits = capture_limits(scene_text)
    out["capture_limit_Ns"] = {_deg(d): v for d, v in limits.items()}
    out["push_fraction"] = (
        {_deg(d): v for d, v in push_fractions(scene_text, limits).items()} if pushes else None
    )
    reach, stood = reach_error(scene_text, hands[0] if hands else None)
    out["reach_error_m"] = reach
    out["reach_hand"] = hands[0] if hands else None
    out["stands_while_reaching"] = stood
    return out


def min_fraction(figures: dict[str, Any]) -> float:
    """The weakest direction's push fraction (0 without the figures)."""
    fractions = figures.get("push_fraction") or {}
    return min(fractions.values()) if fractions else 0.0


def _deg(d: float) -> str:
    return f"{d:g}"


def _report_lines(found: Any, figures: dict[str, Any], label: str = "") -> list[str]:
    lines = []
    head = f" ({label})" if label else ""
    if figures["fell_at_s"] is not None:
        lines.append(f"stands{head}: NO, fell at {figures['fell_at_s']:.2f} s")
        return lines
    lines.append(
        f"stands{head}: {'yes' if figures['stands'] else 'NO'} ({STAND_S:g} s, max foot slip "
        f"{figures['max_foot_slip_m'] * 1000:.1f} mm, limit {MAX_SLIP_M * 1000:.0f} mm)"
    )
    limits = figures["capture_limit_Ns"]
    fractions = figures["push_fraction"] or {}
    lines.append(f"  {'dir [deg]':>9} {'capture limit [N s]':>20} {'push survived':>14}")
    for d, lim in limits.items():
        frac = fractions.get(d)
        shown = "-" if frac is None else f"{frac:.2f}"
        lines.append(f"  {d:>9} {lim:>20.2f} {shown:>14}")
    if fractions:
        lines.append(f"  min push fraction {min(fractions.values()):.2f} (0.1 s pushes on the "
                     f"torso, feet in place)")  # fmt: skip
    reach = figures["reach_error_m"]
    if reach is None:
        lines.append("  reach: no hands")
    else:
        lines.append(f"  reach: {figures['reach_hand']} to {REACH_M * 100:.0f} cm in front, error "
                     f"{reach * 100:.1f} cm after {REACH_S:g} s")  # fmt: skip
    return lines


def _found_lines(found: Any, where: Path) -> list[str]:
    sup = ", ".join(f"{s.name} ({s.kind}, {len(s.geoms)} geom{'s' * (len(s.geoms) > 1)})"
                    for s in found.supports)  # fmt: skip
    size = found.size
    moved = ", ".join(f"{j} {a:+.3f} -> {b:+.3f}" for j, (a, b) in found.posture.moved.items())
    start = f"keyframe {found.posture.keyframe!r}" if found.posture.keyframe else "qpos0"
    return [
        f"wrote {where}",
        f"  supports: {sup}",
        f"  posture: {start}"
        f", root set down at {found.posture.base_height:.3f} m"
        + (f"; out of JLim's zone: {moved}" if moved else ""),
        f"  hands: {', '.join(found.hands) or 'none'}; push body: {found.push_body}",
        f"  scaled by mass {size.mass_kg:.2f} kg, CoM height {size.com_height_m:.3f} m, leg "
        f"length {size.leg_length_m:.3f} m, leg torque {size.leg_torque_nm:.1f} N m",
    ]


def main_init(
    model: str, out: str | None, as_json: bool, tune: bool, servos_as_motors: bool = False
) -> int:
    """``wbmc init``; returns the exit code."""
    from wbmc.bringup import init_scene
    from wbmc.scene import SceneError

    try:
        found = init_scene(Path(model), servos_as_motors=servos_as_motors)
        path = Path(out) if out is not None else Path.cwd() / f"{Path(model).parent.name}_" \
            f"{Path(model).stem}_wbmc.toml"  # fmt: skip
        if path.is_dir():
            raise ValueError(f"--out {path}: is a folder; give a file name")
        if not path.parent.is_dir():
            raise ValueError(f"--out {path}: no folder {path.parent}")
        _sim(found.text)  # the scene loads (a bug of ours if not)
    except (ValueError, OSError, SceneError) as exc:
        print(f"wbmc init: error: {exc}", file=sys.stderr)
        return 2
    found.write(path)
    figures = measure(found.text, found.hands)
    press = choose_press(found, path, figures)
    if press is not None and press["kept"]:
        figures = press["figures"]
    report: dict[str, Any] = {"scene": str(path), "model": str(found.model_path)}
    report["supports"] = [
        {"name": s.name, "body": s.body, "kind": s.kind, "geoms": list(s.geoms),
         "point_m": [float(x) for x in s.point_m]}
        for s in found.supports
    ]  # fmt: skip
    report["hands"] = list(found.hands)
    report["push_body"] = found.push_body
    report.update(figures)
    if press is not None:
        report["press"] = {k: v for k, v in press.items() if k != "figures"}
    if tune and figures["stands"]:
        from wbmc.app.init_robot_tune import tune_scene

        tuned = tune_scene(found, path, figures)
        report["tuned"] = tuned
    if as_json:
        print(json.dumps(report, allow_nan=False, default=_jsonable))
    else:
        for line in _found_lines(found, path) + _report_lines(found, figures, "init"):
            print(line)
        if press is not None:
            was, now = press["push_fraction_min"]
            verdict = "kept" if press["kept"] else "not kept"
            print(f"  FootLanding's press {press['press_m']:.3f} m {verdict}: weakest push "
                  f"{was:.2f} without it, {now:.2f} with it")  # fmt: skip
        tuned = report.get("tuned")
        if tuned is not None and "error" in tuned:
            print(f"tune: failed ({tuned['error']})")
        elif tuned is not None:
            kept = "kept" if tuned["kept"] else "not better: the init scene kept"
            print(f"tuned ({tuned['trials']} trials of wbmc tune, {kept}): wrote {tuned['scene']}")
            print("  weights: " + ", ".join(f"{k} {w:.2f}" for k, w in tuned["weights"].items()))
            for line in _report_lines(found, tuned["figures"], "tuned"):
                print(line)
    return 0 if figures["stands"] else 1


def _jsonable(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON: {type(x).__name__}")


__all__ = ["main_init", "measure", "stand_check"]
