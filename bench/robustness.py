"""The paper's closing claims, measured: how much of the capture-point limit the
controller keeps as the real world is put back, knob by knob (``wbmc/realism.py``).

For each realism knob, a few levels from 0 (ideal) up to where balance fails (for the torque
bandwidth "worse" is lower: 200 Hz down to 10 Hz, 0 meaning ideal tracking), and at each
level, COMAN on ``stand`` with that one knob on (the others off, the seed fixed):

- ``weakest_ratio``: the weakest direction's largest survived 0.1 s torso push, as a fraction
  of its capture-point limit (``wbmc.push.capture_limit``, the plant's mass: a payload counts),
  found by the push benchmark's bisection (``bench/push_recovery.py``, ``wbmc.push``: the
  bracket grown from 0.8 of the limit, then ``--iters`` halvings);
- ``stands``: whether the robot, unpushed, stands 10 s after settling by the same criterion.

Survived, as in ``wbmc.push.survives_push``: no fall or divergence, no foot more than 5 cm
from where it stood at any time nor 2 cm at the end, every foot in contact at the end, and at
rest; but "at rest" is judged on the *balance chain* (the base and the joints between the
root and the feet or the pushed torso: :func:`balance_dofs`; not the arms) by each one's
*mean* velocity over the last 0.5 s (below 0.2 rad/s, m/s) instead of every joint's last-tick
velocity. Why: the zero-mean jitter that sensor and torque noise put on the light joints
averages out, while a robot still swaying or sinking does not (unpushed, 0.5 N m of torque
noise makes a shoulder jitter at 0.6 rad/s: by the last tick's velocity the robot would never
be "at rest" and every push would count as failed); and an arm that drifts after a push (with
a 1 N m torque bias a tiny push frees the left arm, which rises 70 degrees in 2 s) is not a
loss of balance.

The episodes (a bisection per knob, level and direction; a stand per knob and level) are
spread over the cores on a local Ray, as ``wbmc tune`` does (``wbmc.app.tune.runner.ray_session``),
or a process pool without Ray. Every episode is deterministic (the noise's generator is
seeded with ``--seed``): a rerun gives the same figures.

    python bench/robustness.py [--quick] [--json] [--out DIR] [--knobs a,b] [--scene stand]
        [--seed 0] [--workers N]

The scene's own ``[realism]`` is the base every level adds its knob to (``--knobs none``:
only the scene as given, e.g. a tuned scene with a fixed set of impairments). ``--quick``: 2
levels per knob, 4 directions (0, 45, 90, 180 deg: front, the weakest diagonal, side, back), 4
bisection steps (about 10 min on 2 busy cores). The full run: 5-6 levels per knob, 8
directions, 6 steps (about 1 h). Both give the robot 3 s to come to rest. Writes
``robustness.json`` and ``robustness.png`` (a panel per knob) into ``--out`` (default
``bench/out/robustness/``); ``--json`` prints the JSON as the last line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wbmc.push import FOOT_BACK_M, FOOT_STEP_M, REST_QVEL, capture_limit, push_body, settle
from wbmc.realism import REALISM_RULES
from wbmc.scene import load_scene, resolve_scene, simulation_from_scene
from wbmc.sim import Simulation

REPO = Path(__file__).resolve().parents[1]
GOAL_RATIO = 0.65  # the push-recovery goal: >= 0.65 of the capture limit
PUSH_S = 0.1  # [s]
STAND_S = 10.0  # [s] unpushed, after settling
REST_WINDOW_S = 0.5  # [s] "at rest": the mean velocity over this window
MAX_IMPULSE_NS = 200.0  # the bracket stops growing here (as wbmc.push.max_impulse)


@dataclass(frozen=True)
class Knob:
    """A realism knob's levels (worst last), its quick levels, its unit."""

    name: str
    levels: tuple[float, ...]
    quick: tuple[float, ...]
    unit: str
    lower_is_worse: bool = False


KNOBS: dict[str, Knob] = {
    k.name: k
    for k in (
        Knob("torque_bandwidth_hz", (200, 100, 50, 30, 20, 10), (50, 20), "Hz", True),
        Knob("torque_delay_ms", (1, 2, 3, 5, 8), (2, 5), "ms"),
        Knob("torque_noise_nm", (0.5, 1, 2, 5, 10), (1, 5), "N m"),
        Knob("torque_bias_nm", (0.5, 1, 2, 5, 10), (1, 5), "N m"),
        Knob("encoder_resolution_rad", (0.001, 0.002, 0.005, 0.01, 0.02), (0.002, 0.01), "rad"),
        Knob("velocity_noise_rad_s", (0.05, 0.1, 0.2, 0.5, 1.0), (0.1, 0.5), "rad/s"),
        Knob("imu_orientation_noise_rad", (0.002, 0.005, 0.01, 0.02, 0.05), (0.005, 0.02), "rad"),
        Knob("imu_velocity_noise", (0.01, 0.02, 0.05, 0.1, 0.2), (0.02, 0.1), "m/s, rad/s"),
        Knob("mass_error", (0.1, 0.2, 0.3, 0.5, 0.7, 0.9), (0.2, 0.5), "relative"),
        Knob("com_offset_m", (0.01, 0.02, 0.05, 0.1, 0.2), (0.02, 0.1), "m"),
        Knob("payload_kg", (2, 5, 10, 20, 40), (5, 20), "kg"),
    )
}  # fmt: skip


@dataclass(frozen=True)
class Settings:
    """How the episodes run (every duration simulated)."""

    scene: str = "stand"
    directions_deg: tuple[float, ...] = (0, 45, 90, 135, 180, 225, 270, 315)
    iters: int = 6  # bisection steps
    after_s: float = 3.0  # [s] after the push, to come to rest
    seed: int = 0  # the realism generator's
    quick: bool = False


FULL = Settings()
QUICK = Settings(directions_deg=(0, 45, 90, 180), iters=4, quick=True)


# --- the episodes ---------------------------------------------------------------------------
def make_factory(scene: str, knob: str | None, level: float, seed: int) -> Callable[[], Simulation]:
    """Fresh simulations of ``scene`` with one knob at ``level`` (None: ideal)."""
    base = load_scene(resolve_scene(scene))
    knobs = {knob: float(level)} if knob is not None and level else {}
    realism = dataclasses.replace(base.realism, **knobs, seed=seed)
    with_realism = dataclasses.replace(base, realism=realism)
    return lambda: simulation_from_scene(with_realism)


def balance_dofs(sim: Simulation) -> np.ndarray:
    """The balance chain's dofs (MuJoCo's qvel indices): every joint of the bodies on the
    paths from the root to each foot (contact site) and to the push body, the free base
    included; the arms and the head are not on it."""
    m = sim.model
    ends = [int(m.site_bodyid[m.site(s).id]) for s in sim.robot.contact_sites]
    ends.append(m.body(push_body(sim)).id)
    bodies: set[int] = set()
    for b in ends:
        while b > 0:
            bodies.add(b)
            b = int(m.body_parentid[b])
    dofs = [
        d
        for b in sorted(bodies)
        for d in range(m.body_dofadr[b], m.body_dofadr[b] + m.body_dofnum[b])
    ]
    return np.array(dofs, dtype=int)


def episode(
    sim: Simulation, direction_deg: float, impulse: float, push_s: float, after_s: float
) -> dict[str, Any]:
    """Push a settled ``sim`` (``impulse`` [N s] over ``push_s``; 0: no push), run ``after_s``
    after it and judge the survival (the module docstring). Consumes the simulation."""
    out: dict[str, Any] = {"survived": False, "jitter_qvel": math.nan}
    if not sim.status.ok:
        return out
    feet = {s: sim.data.site(s).xpos.copy() for s in sim.robot.contact_sites}
    if impulse > 0:
        a = math.radians(direction_deg)
        force = impulse / push_s * np.array([math.cos(a), math.sin(a), 0.0])  # [N]
        sim.add_push(push_body(sim), force, push_s)
    t_end = sim.time + push_s + after_s
    chain = balance_dofs(sim)
    qvel_sum = np.zeros(len(chain))
    jitter, count = 0.0, 0
    while sim.time < t_end - 1e-9:
        if sim.step() is None:
            return out  # fell or diverged
        for s, p0 in feet.items():
            if np.linalg.norm(sim.data.site(s).xpos[:2] - p0[:2]) > FOOT_STEP_M:
                return out  # a foot stepped (or slid far)
        if sim.time > t_end - REST_WINDOW_S:
            qvel = sim.data.qvel[chain]
            qvel_sum += qvel
            jitter = max(jitter, float(np.abs(qvel).max()))
            count += 1
    mean_qvel = np.abs(qvel_sum / max(count, 1)).max()  # [rad/s, m/s]
    back = all(np.linalg.norm(sim.data.site(s).xpos - p0) < FOOT_BACK_M for s, p0 in feet.items())
    contacts = len(sim.read_state().contacts) == len(feet)
    out.update(survived=bool(mean_qvel < REST_QVEL and back and contacts), jitter_qvel=jitter)
    return out


def plant_limit(sim: Simulation, direction_deg: float) -> float:
    """The capture-point limit [N s] with the plant's mass (a payload counts; the controller's
    model error does not change the plant)."""
    limit = capture_limit(sim, direction_deg)["limit_Ns"]
    return limit * float(sim.model.body_mass.sum()) / sim.robot.total_mass


def bisect(job: dict[str, Any]) -> dict[str, Any]:
    """One knob level and direction: the largest impulse survived, as ``wbmc.push.max_impulse``
    finds it (the bracket grown from 0.8 of the limit, then ``iters`` halvings)."""
    s: Settings = job["settings"]
    make = make_factory(s.scene, job["knob"], job["level"], s.seed)
    first = settle(make())
    if not first.status.ok:  # fell while settling: nothing survived
        return {**_key(job), "ratio": 0.0, "limit_Ns": math.nan, "survived_Ns": 0.0}
    direction = job["direction_deg"]
    limit = plant_limit(first, direction)

    def ok(impulse: float) -> bool:
        return episode(settle(make()), direction, impulse, PUSH_S, s.after_s)["survived"]

    lo, hi = 0.0, 0.8 * limit
    if ok(hi):
        lo, hi = hi, 2.0 * hi
        while ok(hi) and hi < MAX_IMPULSE_NS:
            lo, hi = hi, 2.0 * hi
    for _ in range(s.iters):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return {**_key(job), "ratio": lo / limit, "limit_Ns": limit, "survived_Ns": lo}


def stand(job: dict[str, Any]) -> dict[str, Any]:
    """One knob level, unpushed: settled, then ``STAND_S`` more, judged as a push episode."""
    s: Settings = job["settings"]
    sim = settle(make_factory(s.scene, job["knob"], job["level"], s.seed)())
    result = episode(sim, 0.0, 0.0, 0.0, STAND_S)
    return {**_key(job), "stands": result["survived"], "jitter_qvel": result["jitter_qvel"]}


def _key(job: dict[str, Any]) -> dict[str, Any]:
    return {k: job[k] for k in ("kind", "knob", "level", "direction_deg")}


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    return bisect(job) if job["kind"] == "push" else stand(job)


def jobs_for(knobs: Sequence[str], s: Settings) -> list[dict[str, Any]]:
    """The nominal point (knob None) and every knob's levels: a bisection per direction and
    a stand each."""
    points: list[tuple[str | None, float]] = [(None, 0.0)]
    for name in knobs:
        k = KNOBS[name]
        points += [(name, float(x)) for x in (k.quick if s.quick else k.levels)]
    jobs = []
    for knob, level in points:
        base = {"knob": knob, "level": level, "settings": s}
        jobs += [{**base, "kind": "push", "direction_deg": float(d)} for d in s.directions_deg]
        jobs.append({**base, "kind": "stand", "direction_deg": None})
    return jobs


# --- spreading them over the cores ----------------------------------------------------------
def run_all(jobs: list[dict[str, Any]], workers: int) -> tuple[list[dict[str, Any]], str]:
    """Every job's result (in order) and the backend: a local Ray as ``wbmc tune`` starts it,
    or a process pool when Ray is not installed."""
    from wbmc.app.tune.runner import ray_available

    if not ray_available():
        with mp.get_context("spawn").Pool(workers) as pool:
            return pool.map(run_job, jobs, chunksize=1), "multiprocessing"
    import ray
    from wbmc.app.tune.interrupt import Interrupts
    from wbmc.app.tune.runner import ray_session

    interrupts = Interrupts()
    try:
        with ray_session(None, interrupts):
            remote = ray.remote(num_cpus=1)(run_job)
            refs = [remote.remote(j) for j in jobs]
            pending, done = list(refs), 0
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                done += len(ready)
                print(f"\r{done}/{len(refs)} episodes' jobs done", end="", file=sys.stderr)
            print(file=sys.stderr)
            return ray.get(refs), "ray"
    finally:
        interrupts.restore()


def curves(
    results: list[dict[str, Any]], knobs: Sequence[str]
) -> tuple[dict[str, list[dict[str, Any]]], dict[str, Any]]:
    """The JSON's curves (each knob's points, level 0 the nominal one first) and the
    nominal point."""

    def point(knob: str | None, level: float) -> dict[str, Any]:
        mine = [r for r in results if r["knob"] == knob and r["level"] == level]
        pushes = sorted((r for r in mine if r["kind"] == "push"), key=lambda r: r["direction_deg"])
        weakest = min(pushes, key=lambda r: r["ratio"])
        standing = next(r for r in mine if r["kind"] == "stand")
        return {
            "level": level,
            "weakest_ratio": round(weakest["ratio"], 4),
            "stands": bool(standing["stands"]),
            "weakest_direction_deg": weakest["direction_deg"],
            "ratios": {f"{r['direction_deg']:g}": round(r["ratio"], 4) for r in pushes},
            "rest_jitter_qvel": round(float(standing["jitter_qvel"]), 4),
        }

    nominal = point(None, 0.0)
    out: dict[str, list[dict[str, Any]]] = {}
    for name in knobs:
        levels = sorted({r["level"] for r in results if r["knob"] == name})
        out[name] = [{**nominal, "level": 0.0}] + [point(name, x) for x in levels]
    return out, nominal


# --- the figure -----------------------------------------------------------------------------
def plot(path: Path, data: dict[str, list[dict[str, Any]]], nominal: float, title: str) -> None:
    """A panel per knob: the weakest ratio at each level (evenly spaced, worse to the right;
    a red cross where the robot does not stand 10 s), the goal and the nominal figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(data)
    cols = min(4, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.9 * rows), squeeze=False)
    for ax, (name, points) in zip(axes.flat, data.items(), strict=False):
        k = KNOBS[name]
        order = sorted(points, key=lambda p: p["level"])
        if k.lower_is_worse:  # 0 (ideal) first, then from high to low
            order = order[:1] + sorted(order[1:], key=lambda p: -p["level"])
        x = np.arange(len(order))
        y = [p["weakest_ratio"] for p in order]
        ax.plot(x, y, "-", color="tab:blue", lw=1.5)
        for xi, p in zip(x, order, strict=True):
            if p["stands"]:
                ax.plot(xi, p["weakest_ratio"], "o", color="tab:blue", ms=5)
            else:
                ax.plot(xi, p["weakest_ratio"], "x", color="tab:red", ms=8, mew=2)
        ax.axhline(GOAL_RATIO, color="tab:green", ls="--", lw=1)
        ax.axhline(nominal, color="0.5", ls=":", lw=1)
        labels = [("ideal" if p["level"] == 0 else f"{p['level']:g}") for p in order]
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_ylim(-0.03, max(1.0, max(y) + 0.05))
        ax.set_title(f"{name} [{k.unit}]", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("weakest push / capture limit", fontsize=8)
    handles = [
        plt.Line2D([], [], color="tab:blue", marker="o", label="stands 10 s"),
        plt.Line2D([], [], color="tab:red", marker="x", ls="", mew=2, label="does not stand"),
        plt.Line2D([], [], color="tab:green", ls="--", label=f"goal {GOAL_RATIO}"),
        plt.Line2D([], [], color="0.5", ls=":", label=f"ideal {nominal:.2f}"),
    ]
    fig.legend(handles=handles, loc="lower right", fontsize=8, ncol=2)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- the command ----------------------------------------------------------------------------
def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 levels, 4 directions, 4 steps")
    parser.add_argument("--json", action="store_true", help="the JSON as the last line")
    parser.add_argument("--out", default=str(REPO / "bench" / "out" / "robustness"))
    parser.add_argument(
        "--knobs", default=",".join(KNOBS), help="comma-separated knobs; none: the scene only"
    )
    parser.add_argument("--scene", default="stand", help="a scene name or file")
    parser.add_argument("--seed", type=int, default=0, help="the realism generator's seed")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    args.knob_list = [k.strip() for k in args.knobs.split(",") if k.strip() not in ("", "none")]
    unknown = [k for k in args.knob_list if k not in KNOBS]
    if unknown or not (args.knob_list or args.knobs == "none"):
        parser.error(f"--knobs: unknown knob {unknown[:1] or args.knobs!r}; allowed: "
                     + ", ".join(KNOBS))  # fmt: skip
    seed_rule = REALISM_RULES["seed"]
    if not seed_rule.contains(args.seed):
        parser.error(f"--seed: must be an integer in [0, {seed_rule.hi:.0f}], got {args.seed}")
    if args.workers < 1:
        parser.error(f"--workers: must be at least 1, got {args.workers}")
    try:
        resolve_scene(args.scene)
    except ValueError as exc:
        parser.error(f"--scene: {exc}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    s = dataclasses.replace(QUICK if args.quick else FULL, scene=args.scene, seed=args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs_for(args.knob_list, s)
    t0 = time.perf_counter()
    results, backend = run_all(jobs, args.workers)
    wall = time.perf_counter() - t0
    data, nominal = curves(results, args.knob_list)
    mode = "quick" if s.quick else "full"
    report = {
        "curves": data,
        "nominal_weakest_ratio": nominal["weakest_ratio"],
        "settings": {**dataclasses.asdict(s), "push_s": PUSH_S, "stand_s": STAND_S,
                     "mode": mode, "backend": backend, "workers": args.workers},
        "wall_s": round(wall, 1),
    }  # fmt: skip
    (out / "robustness.json").write_text(json.dumps(report, indent=1) + "\n")
    title = (
        f"{args.scene}: weakest 0.1 s push / capture limit, one knob at a time ({mode}: "
        f"{len(s.directions_deg)} directions, {s.iters} bisection steps, seed {s.seed})"
    )
    if data:
        plot(out / "robustness.png", data, nominal["weakest_ratio"], title)

    print(f"robustness, scene {args.scene} ({mode}), {len(jobs)} jobs on {backend}, "
          f"wall {wall:.0f} s; ideal: weakest {nominal['weakest_ratio']:.3f}")  # fmt: skip
    print(f"{'knob':>26} {'level':>8} {'weakest':>8} {'at [deg]':>8} {'stands':>6} {'jitter':>7}")
    for name, points in data.items():
        for p in points[1:]:
            print(f"{name:>26} {p['level']:>8g} {p['weakest_ratio']:>8.3f} "
                  f"{p['weakest_direction_deg']:>8g} {'yes' if p['stands'] else 'NO':>6} "
                  f"{p['rest_jitter_qvel']:>7.3f}")  # fmt: skip
    print(f"ratios by direction (the scene as given): {nominal['ratios']}; stands: "
          f"{nominal['stands']}")  # fmt: skip
    print(f"wrote {out / 'robustness.json'}" + (f", {out / 'robustness.png'}" if data else ""))
    if args.json:
        print(json.dumps({"curves": {k: [{kk: p[kk] for kk in ("level", "weakest_ratio", "stands")}
                                         for p in v] for k, v in data.items()},
                          "nominal_weakest_ratio": nominal["weakest_ratio"]}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
