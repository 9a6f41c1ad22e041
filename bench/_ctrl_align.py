"""Time the WBMC control tick and its parts next to one ``mj_step`` of the same model.

COMAN in double support at `stand`, slightly moving, every attractor on (stepping too, idle:
the capture point inside the feet-in-place region, as in scenes/stand.toml), both hand targets
active. ``tick`` is the controller's one call (:class:`wbmc.controller.WbmcController`:
state, every attractor, Eq. 1, limits, the finiteness check). ``swing_tick`` and
``swing_step`` are the controller's call and the full loop step while a foot swings
(`push_step`'s first step, 20 ms after lift-off; the loop step rewound to that moment by the
history when the swing ends). Prints a table of medians; ``--json`` prints one JSON object as
the last line.
Figures are ratios to ``mj_step`` measured in the same run, interleaved with what they are
compared with in blocks of 100 calls (the machine is shared and has slow spells).

    python bench/controller.py [--repeat 2000] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from timing import BLOCK, interleaved_us, median_us, mj_stepper  # bench/timing.py
from wbmc.app.recording import Recorder

from wbmc import history
from wbmc.attractors import Attractor, EndEffector, Upright
from wbmc.controller import WbmcController, compute_torques
from wbmc.effort import effort_gradient
from wbmc.gravity import ContactKKT, projector_eq2, projector_eq3, projector_eq3_basis
from wbmc.loop import SimLoop
from wbmc.measures import measures
from wbmc.model import Robot, load_robot
from wbmc.scene import resolve_scene, simulation_from_scene
from wbmc.sim import Simulation, StepResult, default_attractors

FLUSH_EVERY = float(os.environ.get("WBMC_BENCH_FLUSH", "0.25"))  # the recorder's batch [s]


def print_figures(title: str, fig: dict[str, float], as_json: bool) -> None:
    """One line per figure, times also as a ratio to ``fig["mj_step_us"]`` (keys with "over"
    are ratios already); with ``as_json`` a JSON object as the last line."""
    width = max(len(k) for k in fig)
    print(title)
    for k, v in fig.items():
        unit = "" if "over" in k else " us"
        ratio = "" if "over" in k else f"   ({v / fig['mj_step_us']:.2f} x mj_step)"
        print(f"  {k:<{width}}  {v:9.2f}{unit}{ratio}")
    if as_json:
        print(json.dumps({k: round(v, 3) for k, v in fig.items()}))


HAND_OFFSET = np.array([0.1, 0.0, 0.05])  # [m] each hand's target from its wrist
TRIM = 0.97  # the amortized figures: the mean of the samples below this quantile
QUIET = 0.25  # the quiet spells: the rounds with mj_step's block in its fastest quarter


def interleaved_amortized_us(
    fns: dict[str, Callable[[], object]], repeat: int
) -> tuple[dict[str, float], dict[str, float], dict[str, float]]:
    """(medians, amortized means) [us] of each function and the quiet spells' ratios
    (:func:`quiet_ratios`), timed in interleaved blocks as
    :func:`timing.interleaved_us` does. The median of a loop step misses what runs every Nth
    step (the snapshot at 60 Hz, a history moment every 10 ticks, the recorder's rows); the
    amortized figure is the mean of the samples below the ``TRIM`` quantile: those costs spread
    over the steps, the rare slow spells of the shared machine left out."""
    for fn in fns.values():
        for _ in range(min(50, repeat)):
            fn()
    samples = {name: np.empty(repeat) for name in fns}
    for start in range(0, repeat, BLOCK):
        for name, fn in fns.items():
            for i in range(start, min(start + BLOCK, repeat)):
                t0 = time.perf_counter_ns()
                fn()
                samples[name][i] = time.perf_counter_ns() - t0
    medians = {name: float(np.median(x) / 1e3) for name, x in samples.items()}
    means = {name: float(x[x <= np.quantile(x, TRIM)].mean() / 1e3) for name, x in samples.items()}
    return medians, means, quiet_ratios(samples)


def quiet_ratios(samples: dict[str, np.ndarray]) -> dict[str, float]:
    """Each function's time over the first one's in the machine's quiet spells: per round of
    interleaved blocks the ratio of the two block medians, the median of those ratios over
    the rounds in which the first function's block was in its fastest quarter (another
    tenant's load slows memory-bound Python more than ``mj_step``: the plain medians move
    with the spells, up to 1.4x here)."""
    base, *others = samples
    rounds = {name: np.array([np.median(x[i : i + BLOCK]) for i in range(0, len(x), BLOCK)])
              for name, x in samples.items()}  # fmt: skip
    quiet = rounds[base] <= np.quantile(rounds[base], QUIET)
    return {name: float(np.median(rounds[name][quiet] / rounds[base][quiet])) for name in others}


def loop_batches_over_mj_step(
    loop: SimLoop, mj_step: Callable[[], object], publish_every: int, repeat: int
) -> float:
    """The loop's time per tick as its thread steps (``SimLoop._steps(10)``: several ticks in
    one C++ call when the loop step applies; the history's moments, the recorder's rows and the
    60 Hz snapshot included) over ``mj_step``'s, both means over ``repeat`` ticks timed in
    interleaved blocks of ``BLOCK``."""
    loop_ns = step_ns = 0
    ticks = 0
    published = 0
    while ticks < repeat:
        t0 = time.perf_counter_ns()
        for _ in range(BLOCK):
            mj_step()
        step_ns += time.perf_counter_ns() - t0
        t0 = time.perf_counter_ns()
        done = 0
        while done < BLOCK:
            k = loop._steps(min(10, BLOCK - done))
            if not k:
                raise RuntimeError(f"the benchmarked robot stopped: {loop.sim.status.message}")
            done += k
            if (ticks + done) // publish_every > published:
                published += 1
                loop._publish()
        loop_ns += time.perf_counter_ns() - t0
        ticks += done
    return (loop_ns / ticks) / (step_ns / (BLOCK * (ticks // BLOCK)))


def moving_stand() -> tuple[Robot, list[Attractor], Simulation]:
    """The benchmarked state: COMAN settled 0.3 s in double support at `stand`, every
    attractor on, both hand targets ``HAND_OFFSET`` from the wrists, joints moving at
    0.05 rad/s (every velocity term non-zero). Also bench/placo_compare.py's."""
    robot = load_robot()
    atts = default_attractors()
    for a in atts:
        if isinstance(a, Upright):
            a.site = "torso"  # (its scene's site; off, as in stand: timed on its own below)
    sim = Simulation(robot, atts, keyframe="stand")
    for _ in range(300):  # settle into steady double support
        sim.step()
    for ee in atts:
        if isinstance(ee, EndEffector):
            ee.enabled = True
            ee.target = sim.data.site(ee.site).xpos + HAND_OFFSET
    sim.data.qvel[6:] += 0.05
    mujoco.mj_forward(robot.mj, sim.data)
    return robot, atts, sim


def with_stepping(atts: list[Attractor]) -> list[Attractor]:
    """The attractors with the stepping one on (scenes/stand.toml has it on)."""
    for a in atts:
        if a.kind == "swing_foot":
            a.enabled = True
    return atts


def swinging() -> tuple[Simulation, history.Moment]:
    """`push_step` 20 ms into its first swing (the sole released, off the floor), and that
    moment (:func:`wbmc.history.capture`) to rewind to."""
    sim = simulation_from_scene(resolve_scene("push_step"))
    step = sim.attractor("swing_foot")
    while not step.stepping:
        if sim.step() is None:
            raise SystemExit(f"push_step: no step before {sim.status.message}")
    for _ in range(20):
        sim.step()
    return sim, history.capture(sim, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    robot, atts, sim = moving_stand()
    with_stepping(atts)
    state = sim.read_state()
    assert len(state.contacts) == 2, state.contacts
    n = robot.n

    def state_and_eq1() -> None:
        s = sim.read_state()
        compute_torques(s, atts)

    d = sim.data
    q, v = robot.q_from_mj(d.qpos), robot.v_from_mj(d.qpos, d.qvel)
    contacts, touching = sim.contacts.touching(d), sim.contacts.touching(d)

    def controller_call() -> None:  # the tick the simulation runs: WbmcController's one call
        sim.controller(q, v, contacts, sim.time, touching=touching)

    python_tick = WbmcController(robot, atts, tick="python")

    def python_tick_call() -> None:  # the reference implementation, same state
        python_tick(q, v, contacts, sim.time, touching=touching)

    fig: dict[str, float] = {}
    mj_step = mj_stepper(robot.mj, sim.data)
    fig.update(interleaved_us({"mj_step_us": mj_step, "tick_us": controller_call}, args.repeat))
    both = interleaved_us({"mj_step": mj_step, "python_tick": python_tick_call}, args.repeat)
    fig["python_tick_us"] = both["python_tick"]
    python_over = both["python_tick"] / both["mj_step"]
    compiled = sim.controller.compiled
    if compiled is not None:  # the C++ parts, timed inside C++ (no Python in the way)
        mask = compiled.robot.mask(contacts)
        names = dict(enumerate(compiled.names))
        for key, us in compiled.cpp.profile(q, v, mask, mask, args.repeat).items():
            if key.startswith("attractor_"):
                key = names[int(key.split("_")[1])]
            fig[f"cpp_{key}_us"] = us
    fig["state_and_eq1_us"] = median_us(state_and_eq1, args.repeat)
    fig["state_us"] = median_us(sim.read_state, args.repeat)
    fig["contacts_us"] = median_us(lambda: sim.contacts(sim.data), args.repeat)
    fig["gc_eq2_us"] = median_us(lambda: projector_eq2(state.jc, n) @ state.h, args.repeat)
    fig["gc_eq3_us"] = median_us(lambda: projector_eq3(state.jc, n) @ state.h, args.repeat)
    fig["gc_eq3_basis_us"] = median_us(
        lambda: projector_eq3_basis(state.jc, n) @ state.h, args.repeat
    )
    fig["gc_kkt_us"] = median_us(lambda: ContactKKT(state.jc).projector() @ state.h, args.repeat)
    fig["effort_gradient_us"] = median_us(lambda: effort_gradient(state), args.repeat)

    def fresh_attractor_torque(a):
        def run():
            state._solver = None  # do not reuse the tick's contact solver
            state._frame_cache.clear()
            return a.torque(state)

        return run

    for a in atts:
        fig[f"{a.name}_us"] = median_us(fresh_attractor_torque(a), args.repeat)
    # the full loop last: its recorder's Rerun threads must not disturb the figures above
    loop_sim = Simulation(robot, with_stepping(default_attractors()), keyframe="stand")
    for a in loop_sim.attractors:
        if isinstance(a, EndEffector):
            a.enabled = True
            a.target = loop_sim.data.site(a.site).xpos + np.array([0.1, 0.0, 0.05])
    for _ in range(300):
        loop_sim.step()
    out_dir = Path(tempfile.mkdtemp(prefix="wbmc-bench-"))
    recorder = Recorder(
        robot.joint_names,
        [a.name for a in loop_sim.attractors],
        rate_hz=100.0,
        max_wait_s=0.0,
        flush_every=FLUSH_EVERY,
    )
    recorder.save(out_dir / "bench.rrd")

    def on_step(_: Simulation, res: StepResult) -> None:  # the playground's, decimated
        if recorder.wants(res.state.time):
            recorder.log_tick(
                res.state.time, res.out, res.state.q_joints, measures(res.state), res.pushes
            )

    on_step.idle_window = recorder.idle_window  # the ticks it ignores (the loop skips them)
    loop = SimLoop(loop_sim, pacing="fast", on_step=on_step)
    publish_every = max(1, round(1.0 / (60.0 * robot.mj.opt.timestep)))  # 60 Hz snapshots
    count = [0]

    def loop_step(logger: Callable | None = on_step) -> None:
        """One full loop step: contacts, controller, mj_step, events, the recorder's
        decimation and (every 1/60 s of simulated time) the snapshot, amortized."""
        loop.on_step = logger
        loop._one_step()
        count[0] += 1
        if count[0] % publish_every == 0:
            loop._publish()

    if os.environ.get("ALIGN"):
        while (loop.history.tick + 1) % loop.history.every:
            loop._one_step()
        recorder._logger._last_time = loop_sim.time - 0.01 + 1e-12
        print("aligned", loop.history.tick, file=__import__("sys").stderr)
    # with and without the recorder's rows, in the same interleaved blocks (the machine's
    # slow spells fall on both alike)
    loop_fig, loop_mean, loop_quiet = interleaved_amortized_us(
        {"mj_step": mj_step, "loop": loop_step, "no_rerun": lambda: loop_step(None)}, args.repeat
    )
    fig["loop_mj_step_us"] = loop_fig["mj_step"]  # (the one interleaved with the loop)
    fig["loop_step_us"] = loop_fig["loop"]
    fig["loop_step_amortized_us"] = loop_mean["loop"]
    loop_over = loop_fig["loop"] / loop_fig["mj_step"]
    amortized_over = loop_mean["loop"] / loop_mean["mj_step"]
    fig["loop_step_no_rerun_us"] = loop_fig["no_rerun"]
    fig["loop_step_no_rerun_amortized_us"] = loop_mean["no_rerun"]
    no_rerun_over = loop_fig["no_rerun"] / loop_fig["mj_step"]
    no_rerun_amortized_over = loop_mean["no_rerun"] / loop_mean["mj_step"]
    loop.on_step = on_step
    batch_over = loop_batches_over_mj_step(loop, mj_step, publish_every, args.repeat)
    recorder.close()
    loop.on_step = None
    # while a foot swings: the controller's call at one state, the loop step along the swing
    swing_sim, moment = swinging()
    step = swing_sim.attractor("swing_foot")
    sd = swing_sim.data
    at = (sd.qpos.copy(), sd.qvel.copy(), swing_sim.last_contacts, sd.time)
    touching = swing_sim.contacts.touching(sd)
    swing_mj = mj_stepper(swing_sim.model, sd)

    def swing_tick() -> None:
        swing_sim.controller.from_mujoco(at[0], at[1], at[2], at[3], touching=touching)

    swing_fig = interleaved_us({"mj_step": swing_mj, "tick": swing_tick}, args.repeat)
    history.restore(swing_sim, moment)
    swing_loop = SimLoop(swing_sim, pacing="fast")

    def swing_step() -> None:
        if not step.stepping:  # touched down: back to the swing (rare, the median skips it)
            history.restore(swing_sim, moment)
        swing_loop._one_step()

    swing_loop_fig = interleaved_us({"mj_step": swing_mj, "step": swing_step}, args.repeat)
    fig["swing_tick_us"] = swing_fig["tick"]
    fig["swing_step_us"] = swing_loop_fig["step"]
    # each ratio from the mj_step timed interleaved with it
    fig["tick_over_mj_step"] = fig["tick_us"] / fig["mj_step_us"]
    fig["python_tick_over_mj_step"] = python_over
    fig["loop_step_over_mj_step"] = loop_over
    fig["loop_step_no_rerun_over_mj_step"] = no_rerun_over
    fig["loop_step_quiet_over_mj_step"] = loop_quiet["loop"]
    fig["loop_step_no_rerun_quiet_over_mj_step"] = loop_quiet["no_rerun"]
    fig["loop_step_amortized_over_mj_step"] = amortized_over
    fig["loop_batch_step_amortized_over_mj_step"] = batch_over
    fig["loop_step_no_rerun_amortized_over_mj_step"] = no_rerun_amortized_over
    fig["swing_tick_over_mj_step"] = swing_fig["tick"] / swing_fig["mj_step"]
    fig["swing_step_over_mj_step"] = swing_loop_fig["step"] / swing_loop_fig["mj_step"]
    fig["eq2_over_eq3"] = fig["gc_eq2_us"] / fig["gc_eq3_us"]

    shutil.rmtree(out_dir, ignore_errors=True)
    title = (
        f"COMAN, double support, {len(atts)} attractors on, {args.repeat} repeats (median); "
        f"tick: {sim.controller.tick_name}"
    )
    print_figures(title, fig, args.json)


if __name__ == "__main__":
    main()
