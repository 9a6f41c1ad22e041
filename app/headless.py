"""``wbmc run SCENE --out DIR``: a scene headless, as fast as possible.

Writes ``DIR/recording.rrd`` (Rerun, every channel), ``DIR/metrics.json`` and
``DIR/figure.png`` (the paper's Figs. 5-6 for the run).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from wbmc.app.output import output_dir

from wbmc.measures import measures
from wbmc.model import Robot
from wbmc.push import steps_taken
from wbmc.scene import Scene, load_scene, resolve_scene, simulation_from_scene
from wbmc.sim import MAX_DURATION_S, Simulation
from wbmc.trace import Trace

MAX_LOG_RATE_HZ = 1000.0  # no more rows than control ticks


def check_log_rate(rate_hz: float) -> None:
    if not (np.isfinite(rate_hz) and 0 < rate_hz <= MAX_LOG_RATE_HZ):
        raise ValueError(
            f"--log-rate: must be a finite number in (0, {MAX_LOG_RATE_HZ:g}] Hz, got {rate_hz}"
        )


def focus_joint(scene: Scene, robot: Robot) -> str:
    """The joint a run's figure studies: the scene's ``studied_joint`` if it names one, else
    the first of the model's ``wbmc:studied_joints`` that the WBMC drives (COMAN: the right
    knee; the waist when the WBMC drives only the waist, the paper's robot test), else the
    first joint under the WBMC."""
    chosen = getattr(scene, "studied_joint", None)  # a scene's own choice, when it has one
    if chosen:
        return str(chosen)
    partial = bool(scene.wbmc_joints) and len(scene.wbmc_joints) < len(robot.joint_names)
    return robot.studied_joint_among(scene.wbmc_joints if partial else robot.joint_names)


def run_steps(scene: Scene, duration: float | None, dt: float) -> tuple[float, int]:
    """(the run's length [s], its ticks): the scene's duration or ``--duration``, checked
    (``wbmc run`` and ``wbmc compare``)."""
    total = float(scene.duration if duration is None else duration)
    if duration is not None and not (np.isfinite(total) and 0 < total <= MAX_DURATION_S):
        raise ValueError(
            f"--duration: must be a finite number in (0, {MAX_DURATION_S:g}] s, got {duration}"
        )
    n_steps = int(round(total / dt))
    if n_steps < 1:
        what = "--duration" if duration is not None else f"{scene.source}: duration"
        raise ValueError(
            f"{what}: must be at least one timestep ({dt:g} s), got {total:g} s; "
            f"allowed: [{dt:g}, {MAX_DURATION_S:g}] s"
        )
    return total, n_steps


def writable_file(path: Path) -> Path:
    """``path`` if an output file may be written there: absent, or a regular file (a FIFO
    would block the run in ``open``, a directory cannot be written).

    Raises:
        ValueError: naming the file and what is in the way (exit 2).
    """
    if path.exists() and not path.is_file():
        kind = "a directory" if path.is_dir() else "not a regular file"
        raise ValueError(f"cannot write {path}: it is {kind}; remove it or choose another --out")
    return path


def write_output(path: Path, write: Callable[[Path], object]) -> None:
    """``write(path)``, an OSError (a full disk, no permission) made a ValueError naming the
    file (the user's to fix: exit 2), never a traceback."""
    writable_file(path)
    try:
        write(path)
    except OSError as exc:
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}") from None


def _no_tick_metrics(sim: Simulation, wall_s: float) -> dict[str, Any]:
    """The metrics of a run whose first control tick failed (no sample to figure from)."""
    return {
        "scene": sim.scene.name if sim.scene is not None else "",
        "fell": bool(sim.status.fell),
        "diverged": bool(sim.status.diverged) or not sim.status.fell,
        "status": sim.status.message or "the first control tick failed",
        "sim_time_s": round(float(sim.time), 6),
        "wall_time_s": round(wall_s, 3),
        "realtime_factor": None,
        "wbmc_start_s": float(sim.wbmc_start),
        "effort_start": None,
        "effort_end": None,
        "realism": sim.realism.settings.as_table(),
        "steps_taken": 0,
    }


def run_metrics(
    sim: Simulation, arrays: dict[str, np.ndarray], wall_s: float, joint: str
) -> dict[str, Any]:
    """The run's figures, the paper's Sec. III/IV quantities among them."""
    names = sim.robot.joint_names
    t = arrays["t"]
    if len(t) == 0:  # the first tick failed: what happened, and no figures
        return _no_tick_metrics(sim, wall_s)
    j = names.index(joint)
    start = float(sim.wbmc_start)
    i0 = int(np.searchsorted(t, start))
    i0 = min(i0, len(t) - 1)
    q = arrays["q"][:, j]
    tau_gc = arrays["tau_gc"][:, j]
    effort = arrays["effort"]
    metrics: dict[str, Any] = {
        "scene": sim.scene.name if sim.scene is not None else "",
        "fell": bool(sim.status.fell),
        "diverged": bool(sim.status.diverged),
        "status": sim.status.message or "ok",
        "sim_time_s": round(float(sim.time), 6),
        "wall_time_s": round(wall_s, 3),
        "realtime_factor": round(float(sim.time) / wall_s, 3) if wall_s > 0 else None,
        "wbmc_start_s": start,
        "final_joint_angles_rad": {
            n: round(float(v), 5) for n, v in zip(names, arrays["q"][-1], strict=True)
        },
        "effort_start": round(float(effort[i0]), 4),
        "effort_end": round(float(effort[-1]), 4),
        "effort_ratio_start_over_end": round(float(effort[i0] / max(effort[-1], 1e-12)), 3),
        "focus_joint": joint,
        "focus_angle_start_rad": round(float(q[i0]), 5),
        "focus_angle_min_rad": round(float(q[i0:].min()), 5),
        "focus_angle_max_rad": round(float(q[i0:].max()), 5),
        "focus_angle_end_rad": round(float(q[-1]), 5),
        "focus_tau_gc_start_Nm": round(float(tau_gc[i0]), 4),
        "focus_tau_gc_end_Nm": round(float(tau_gc[-1]), 4),
        "momentum_peak": {
            k: round(float(arrays[k][i0:].max()), 5)
            for k in ("momentum_joint", "momentum_linear", "momentum_angular")
        },
        "momentum_end": {
            k: round(float(arrays[k][-1]), 5)
            for k in ("momentum_joint", "momentum_linear", "momentum_angular")
        },
    }
    # time for the focus joint to cover 90 % of its travel after WBMC starts
    travel = q[-1] - q[i0]
    if abs(travel) > 1e-3:
        reached = np.flatnonzero(np.abs(q[i0:] - q[i0]) >= 0.9 * abs(travel))
        if reached.size:
            metrics["focus_90pct_travel_s"] = round(float(t[i0 + reached[0]] - start), 4)
    metrics["realism"] = sim.realism.settings.as_table()  # the [realism] table
    metrics["steps_taken"] = steps_taken(sim)  # the stepping attractor's
    return metrics


def run_scene(
    scene_arg: str | Path,
    out_dir: Path,
    duration: float | None = None,
    progress: bool = True,
    rate_hz: float = 100.0,
    servos_as_motors: bool = False,
) -> dict[str, Any]:
    """Run a scene headless; write recording, metrics and figure into ``out_dir``
    (``servos_as_motors``: as the scene key of that name, set)."""
    from wbmc.app.figure import paper_figure
    from wbmc.app.recording import Recorder

    check_log_rate(rate_hz)
    scene = load_scene(resolve_scene(scene_arg))
    if servos_as_motors:
        scene = dataclasses.replace(scene, servos_as_motors=True)
    sim = simulation_from_scene(scene)
    dt = float(sim.model.opt.timestep)
    total, n_steps = run_steps(scene, duration, dt)
    names = sim.robot.joint_names
    out_dir = output_dir(out_dir, create=True)  # the CLI's one rule for --out
    joint = focus_joint(scene, sim.robot)
    recorder = Recorder(names, [a.name for a in sim.attractors], rate_hz=rate_hz, focus_joint=joint)
    recorder.save(writable_file(out_dir / "recording.rrd"))
    trace = Trace(names, rate_hz=200.0)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, unit="ms", desc=f"{scene.name} (sim time)", leave=False)
    wall0 = time.perf_counter()
    shown = 0
    try:
        for _ in range(n_steps):
            res = sim.step()
            if res is None:
                break
            trace.add(res)
            if recorder.wants(res.state.time):
                recorder.log_tick(
                    res.state.time,
                    res.out,
                    res.state.q_joints,
                    measures(res.state),
                    res.pushes,
                )
            steps = sim.data.time / sim.model.opt.timestep
            if bar is not None and steps - shown >= 50:
                bar.update(int(steps - shown))
                shown = int(steps)
    finally:
        if bar is not None:
            bar.close()
        recorder_complete = recorder.close(timeout=30.0)
    wall = time.perf_counter() - wall0
    arrays = trace.arrays()
    metrics = run_metrics(sim, arrays, wall, joint)
    metrics["tick"] = sim.controller.tick_name
    metrics["rerun_rows_dropped"] = recorder.rows_dropped
    metrics["recording_complete"] = bool(recorder_complete)
    if len(arrays["t"]):  # (no figure of a run whose first tick failed)
        j = names.index(joint)
        thresholds = None  # (those of an attractor that guards the joints: JLim's)
        guarded = sim.controller.attractor_set.joint_thresholds(sim.read_state())
        if guarded is not None:
            thresholds = (float(guarded[0][j]), float(guarded[1][j]))
        write_output(
            out_dir / "figure.png",
            lambda path: paper_figure(
                arrays,
                names,
                joint,
                (float(sim.robot.q_lower[j]), float(sim.robot.q_upper[j])),
                thresholds,
                path,
                title=f"{scene.name}: {scene.description}",
                wbmc_start=sim.wbmc_start,
            ),
        )
        write_output(out_dir / "trace.npz", lambda path: np.savez_compressed(path, **arrays))
    text = json.dumps(metrics, indent=2) + "\n"
    write_output(out_dir / "metrics.json", lambda path: path.write_text(text))
    return metrics
