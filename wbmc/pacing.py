"""Real-time pacing of the simulation loop: sim time on wall time times a speed (slow motion)."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable


class Pacer:
    """How many steps are due, and the real-time factor measured (the loop thread only).

    Args:
        clock: the wall clock [s].
        max_lag_s: how far behind wall time the loop may fall and still catch up [s of sim].
    """

    def __init__(self, clock: Callable[[], float], max_lag_s: float) -> None:
        self.clock = clock
        self.max_lag_s = max_lag_s
        self.speed = 1.0  # sim time per wall time
        self.wall0 = clock()  # [s] wall time the count starts from
        self.sim0 = 0.0  # [s] sim time then
        self.rtf_window: deque[tuple[float, float]] = deque(maxlen=400)  # (wall, sim) [s]

    def restart(self, sim_time: float) -> None:
        """Count from now (after a reset, a pause, a scrub or a speed change): no catching up
        and no real-time factor across it."""
        self.rtf_window.clear()
        self.wall0 = self.clock()
        self.sim0 = sim_time

    def steps_due(self, now: float, sim_time: float, dt: float) -> int:
        """The steps of ``dt`` [s] that bring sim time to ``speed`` times the wall time since
        the count started (a debt beyond ``max_lag_s`` of sim time is dropped: the real-time
        factor shows it)."""
        speed = self.speed
        behind = (now - self.wall0) * speed - (sim_time - self.sim0)
        if behind > self.max_lag_s:
            self.wall0 = now - (sim_time - self.sim0 + self.max_lag_s) / speed
            behind = self.max_lag_s
        return max(0, int(behind / dt + 1e-6))  # (rounding of the wall clock difference)

    def wait_s(self, now: float, sim_time: float, ticks: float, lo: float, hi: float) -> float:
        """The wall time [s] until ``ticks`` more sim time [s] is due (a batch of ticks), in
        ``[lo, hi]``: the loop sleeps that long, so its ticks come in batches (one C++ call
        each, few wake-ups: eight loops of a classroom share the interpreter's lock)."""
        due = self.wall0 + (sim_time + ticks - self.sim0) / self.speed
        return min(max(due - now, lo), hi)

    def realtime_factor(self, now: float, sim_time: float) -> float:
        """Sim time per wall time over the last 2 s of wall time (0 until two samples)."""
        window = self.rtf_window
        window.append((now, sim_time))
        if len(window) < 2:
            return 0.0
        (w0, s0), (w1, s1) = window[0], window[-1]
        while len(window) > 2 and w1 - window[0][0] > 2.0:
            window.popleft()
            w0, s0 = window[0]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else 0.0
