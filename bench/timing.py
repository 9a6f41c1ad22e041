"""Timing helpers shared by the benchmarks (numpy, mujoco and the standard library only: the
placo worker of bench/placo_compare.py imports them from its own venv).

Every figure a benchmark prints is a ratio to one ``mj_step`` measured in the same run; the
machine is shared, so :func:`interleaved_us` times the things compared in interleaved blocks.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np

BLOCK = 100  # calls per block of interleaved_us


def median_us(fn: Callable[[], object], repeat: int) -> float:
    """Median time [us] of ``fn`` over ``repeat`` calls, after up to 50 warm-up calls."""
    for _ in range(min(50, repeat)):
        fn()
    samples = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter_ns()
        fn()
        samples[i] = time.perf_counter_ns() - t0
    return float(np.median(samples) / 1e3)


def interleaved_us(fns: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Median time [us] of each function over ``repeat`` calls (after 50 warm-up calls each),
    timed in interleaved blocks of ``BLOCK`` calls, so that the machine's slow and fast spells
    (they last ~0.1 s here and move figures by 1.5x) fall on every function alike: what the
    ratios to ``mj_step`` are computed from."""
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
    return {name: float(np.median(x) / 1e3) for name, x in samples.items()}


def mj_stepper(model: mujoco.MjModel, data: mujoco.MjData) -> Callable[[], None]:
    """One ``mujoco.mj_step`` from ``data``'s state, on a copy put back to that state after
    every step (the baseline the benchmarks divide by)."""
    copy = mujoco.MjData(model)
    mujoco.mj_copyData(copy, model, data)
    qpos, qvel = data.qpos.copy(), data.qvel.copy()

    def step() -> None:
        mujoco.mj_step(model, copy)
        copy.qpos[:] = qpos
        copy.qvel[:] = qvel

    return step


def mj_step_us(model: mujoco.MjModel, data: mujoco.MjData, repeat: int = 2000) -> float:
    """Median ``mujoco.mj_step`` [us] from ``data``'s state (see :func:`mj_stepper`)."""
    return median_us(mj_stepper(model, data), repeat)
