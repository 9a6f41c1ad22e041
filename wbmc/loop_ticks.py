"""The loop thread's ticks (:class:`~wbmc.loop.SimLoop`'s): each robot's, several in one C++
call when the loop step applies (:meth:`Simulation.advance <wbmc.sim.Simulation.advance>`,
:mod:`wbmc.fast_step`), else one Python step at a time; the history's moments and the
``on_step`` logger see every tick they would see one step at a time, and the last tick's
result is built only when it is read (a logger, the snapshot).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

TIMED_EVERY = 8  # robot A's calls: one in this many timed (the status line's medians)

if TYPE_CHECKING:
    from wbmc.history import History
    from wbmc.loop import SimLoop
    from wbmc.sim import Simulation, StepResult


class LastResult:
    """:attr:`SimLoop._last`, robot A's last tick's result: assigned, or after a loop step
    built from its buffers when first read (``_last_of``)."""

    def __get__(self, loop: SimLoop | None, owner: type | None = None) -> StepResult | None:
        if loop is None:
            return self  # type: ignore[return-value]
        if loop._last_of is not None:
            loop._last_value = loop._last_of()
            loop._last_of = None
        return loop._last_value

    def __set__(self, loop: SimLoop, value: StepResult | None) -> None:
        loop._last_value = value
        loop._last_of = None


def steps(loop: SimLoop, limit: int) -> int:
    """Up to ``limit`` ticks of each of the loop's robots that can step, robot B as many as
    A (in lockstep, as one tick of each at a time); the ticks done (the more of the two)."""
    a = robot_ticks(loop, loop.sim, loop.history, limit, True) if loop.sim.status.ok else 0
    done_b = 0
    b = loop.b
    if b is not None:
        target = a or limit
        while done_b < target and b.sim.status.ok:
            k = robot_ticks(loop, b.sim, b.history, target - done_b, False)
            if not k:
                break
            done_b += k
    ticks = max(a, done_b)
    loop.steps += ticks
    return ticks


def robot_ticks(loop: SimLoop, sim: Simulation, history: History, limit: int, a: bool) -> int:
    """Up to ``limit`` ticks of one robot (``a``: robot A, timed and logged): one call of the
    loop step, else one Python step; none past the next history moment. A logger with an
    ``idle_window()`` (``[lo, hi)`` of sim time [s] in which it does nothing) is handed the
    ticks outside it; one without, every tick."""
    limit = min(limit, history.every - history.tick % history.every)
    idle = None
    log = a and loop.on_step is not None
    if log:
        window = getattr(loop.on_step, "idle_window", None)
        idle = window() if window is not None else None
        if idle is None:  # a logger that looks at every tick
            limit = 1
    if a:
        loop.calls += 1
    timed = a and not loop.calls % TIMED_EVERY  # (the clock is read for a sample of calls)
    t0 = time.perf_counter_ns() if timed else 0
    try:
        k, logged = sim.advance(limit, idle, timed)
    except Exception as exc:  # (as a failing step)
        loop._failed(exc)
        return 0
    res = None
    if k == 0:
        if not sim.status.ok:  # (the loop step found a fault)
            return 0
        res = loop._guarded(sim)
        if res is None:
            return 0
        k, logged = 1, True
    if timed:
        loop._step_ns.add((time.perf_counter_ns() - t0) // k)
        loop._tick_ns.add(sim.last_tick_ns)
    history.after_steps(sim, k)
    if a:
        if res is None:
            loop._last_of = sim.last_result  # built when asked for
        else:
            loop._last = res
        if log and (logged or idle is None):
            loop._log(loop._last)
    else:
        assert loop.b is not None
        loop.b.last = res if res is not None else sim.last_result()
    return k
