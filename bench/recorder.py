"""Time :meth:`wbmc.app.recording.Recorder.log_tick` per 1 kHz control tick next to one ``mj_step``.

Synthetic ticks of COMAN's 23 joints and 7 attractors, logged at 100 Hz into an .rrd file in a
temporary directory. Background sending (the default) is measured in a loop paced at 1 kHz, as
the app runs it: the worker sends while the loop sleeps. Synchronous sending is measured
unpaced: its send cost lands in the tick that fills a batch. Prints per-tick medians, the
median of the logged ticks, mean, p99 and max; ``--json`` prints one JSON object as the last
line. Figures are ratios to ``mj_step`` of the COMAN model measured in the same run (the machine
is shared); the tests count the sends instead (tests/test_recording.py).

    python bench/recorder.py [--ticks 2000] [--json]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from controller import print_figures  # bench/controller.py
from timing import mj_step_us  # bench/timing.py
from wbmc.app.recording import Recorder

from wbmc.controller import ControlOutput
from wbmc.measures import Measures
from wbmc.model import JOINT_NAMES, load_mujoco
from wbmc.sim import default_attractors

ATTRACTORS = tuple(a.name for a in default_attractors())  # every registered one
CONTROL_HZ = 1000
RATE_HZ = 100.0


def tick_inputs(k: int) -> tuple[float, ControlOutput, np.ndarray, Measures, list]:
    """The arguments of ``log_tick`` at tick ``k``: smooth synthetic values, a push at times."""
    t = k / CONTROL_HZ
    n = len(JOINT_NAMES)
    base = np.arange(n, dtype=float) + t
    saturated = np.zeros(n, dtype=bool)
    saturated[: k % 5] = True
    out = ControlOutput(
        tau_gc=base,
        tau_attractors={a: base + i for i, a in enumerate(ATTRACTORS)},
        tau_total=base + 10.0,
        tau_cmd=base + 20.0,
        saturated=saturated,
    )
    meas = Measures(
        effort=10.0 + t,
        momentum_joint=20.0 + t,
        momentum_linear=30.0 + t,
        momentum_angular=40.0 + t,
        com_world=np.array([t, 2.0 * t, 1.0]),
    )
    pushes = [(np.array([0.1, 0.0, 1.0]), np.array([50.0, 0.0, 0.0]))] if k % 1000 < 100 else []
    return t, out, 0.01 * base, meas, pushes


def log_tick_us(directory: Path, ticks: int, *, background: bool) -> np.ndarray:
    """Wall time [us] of every ``log_tick`` of ``ticks`` ticks (paced at 1 kHz if background)."""
    inputs = [tick_inputs(k) for k in range(ticks)]
    dt = np.empty(ticks)
    with Recorder(JOINT_NAMES, ATTRACTORS, rate_hz=RATE_HZ, background=background) as rec:
        rec.save(directory / f"background_{background}.rrd")
        start = time.perf_counter()
        for i, args in enumerate(inputs):
            if background:
                wait = start + i / CONTROL_HZ - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            t0 = time.perf_counter_ns()
            rec.log_tick(*args)
            dt[i] = time.perf_counter_ns() - t0
    return dt / 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    os.environ.setdefault("XDG_CONFIG_HOME", tempfile.mkdtemp(prefix="rerun_config_"))

    model = load_mujoco()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    fig: dict[str, float] = {"mj_step_us": mj_step_us(model, data)}
    every = round(CONTROL_HZ / RATE_HZ)  # ticks per logged row
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        for background, name in ((True, "background"), (False, "synchronous")):
            us = log_tick_us(Path(tmp), args.ticks, background=background)
            fig[f"{name}_median_us"] = float(np.median(us))
            fig[f"{name}_logged_median_us"] = float(np.median(us[::every]))
            fig[f"{name}_mean_us"] = float(us.mean())
            fig[f"{name}_p99_us"] = float(np.percentile(us, 99))
            fig[f"{name}_max_us"] = float(us.max())
    fig["background_mean_over_mj_step"] = fig["background_mean_us"] / fig["mj_step_us"]
    fig["synchronous_mean_over_mj_step"] = fig["synchronous_mean_us"] / fig["mj_step_us"]

    title = (
        f"Recorder.log_tick, {len(JOINT_NAMES)} joints, {len(ATTRACTORS)} attractors, "
        f"{args.ticks} ticks at {CONTROL_HZ} Hz logged at {RATE_HZ:.0f} Hz "
        "(background paced at 1 kHz, synchronous unpaced)"
    )
    print_figures(title, fig, args.json)


if __name__ == "__main__":
    main()
