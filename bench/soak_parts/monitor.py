"""The monitor: polls the loop for falls, divergences, resets and the running-time
real-time factor."""

from __future__ import annotations

import threading
import time

from wbmc.app.playground import Playground

from .settings import MONITOR_PERIOD_S


class Monitor(threading.Thread):
    """Polls the loop at 20 Hz: falls, divergences, resets and the running-time RTF."""

    def __init__(self, app: Playground, stop: threading.Event) -> None:
        super().__init__(name="soak-monitor", daemon=True)
        self.app = app
        self.stop_event = stop
        self.dt = float(app.loop.sim.model.opt.timestep)
        self.lock = threading.Lock()
        self.falls = 0
        self.diverged = 0
        self.loop_resets = 0
        self._run_wall = 0.0  # running wall time since the last take()
        self._run_sim = 0.0
        self._wall = 0.0  # all wall time since the last take()

    def run(self) -> None:
        loop = self.app.loop
        prev_t, prev_steps = time.perf_counter(), loop.steps
        snap = loop.snapshot()
        prev_ok, prev_running, prev_resets = snap.status.ok, False, snap.resets
        while not self.stop_event.wait(MONITOR_PERIOD_S):
            snap = loop.snapshot()
            now, steps = time.perf_counter(), loop.steps
            ok = snap.status.ok
            running = ok and not snap.paused and loop.running
            with self.lock:
                if prev_ok and snap.status.fell:
                    self.falls += 1
                if prev_ok and snap.status.diverged:
                    self.diverged += 1
                self.loop_resets += max(0, snap.resets - prev_resets)
                self._wall += now - prev_t
                if running and prev_running:
                    self._run_wall += now - prev_t
                    self._run_sim += (steps - prev_steps) * self.dt
            prev_t, prev_steps, prev_ok, prev_running = now, steps, ok, running
            prev_resets = snap.resets

    def take(self) -> tuple[float | None, float]:
        """(RTF while running, running fraction) since the last call."""
        with self.lock:
            run_wall, run_sim, wall = self._run_wall, self._run_sim, self._wall
            self._run_wall = self._run_sim = self._wall = 0.0
        fraction = run_wall / wall if wall > 0 else 0.0
        rtf = run_sim / run_wall if run_wall >= 1.0 else None
        return rtf, fraction
