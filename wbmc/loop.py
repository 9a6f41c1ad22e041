"""The simulation thread: the only owner of the :class:`~wbmc.sim.Simulation`.

The thread contract (every front end follows it):

- **One owner.** The loop thread alone touches the ``Simulation``, its ``MjData``, the
  controller, the attractor objects and pinocchio's data. Other threads change them only by
  :meth:`SimLoop.submit`: a request (a function of the simulation) the loop runs before its
  next tick. A UI callback submits and returns; it never waits for the loop
  (``submit(wait=True)`` is for scripts, tests and the UI's render thread,
  with a timeout). Every request returns a :class:`~wbmc.loop_requests.Ticket`: the loop
  marks it applied with the serial of the first snapshot showing its outcome, so a UI that
  holds a control while its click is on its way waits for that snapshot, never on wall time.
- **Snapshots are copies.** After each batch of ticks the loop publishes a :class:`Snapshot`:
  numpy copies, floats, strings and each attractor's parameter values as plain Python; never a
  live MuJoCo or pinocchio object. Any thread may read it (:meth:`SimLoop.snapshot`), under
  the loop's one lock, and keep it.
- **The loop never calls the UI.** What the loop has to tell the user is in the snapshot
  (``status``, ``error``) or in a thread-safe queue of the UI's own (the playground's
  ``Notices``), which the UI drains in its own thread.
- **A callback in the loop thread** (``on_step``) must not block (no network, no UI calls).
  One with an ``idle_window()`` (``[lo, hi)`` of sim time [s] in which it does nothing, a
  decimating logger's) is handed only the other ticks; then several ticks run in one C++ call
  that releases the GIL (:mod:`wbmc.loop_ticks`, :mod:`wbmc.fast_step`), as they do with no
  callback.
- **History and comparison.** The loop keeps the last minute of each robot's moments
  (:mod:`wbmc.history`); :meth:`SimLoop.scrub` shows one again (paused), and stepping on from
  it is a branch. :meth:`SimLoop.compare` adds robot B, a copy of A stepped in the same loop
  after A each tick; a request goes to the robot the board edits when it is served
  (``robots="edited"``), to both (``"all"``: pushes and events), to A (``"a"``) or to B
  (``"b"``: dropped if the comparison ended before it was served; a UI names the robot its
  user edits when it sends the request); the snapshot carries B's fields in ``Snapshot.b``.

Pacing: ``"realtime"`` keeps sim time on wall time times :attr:`SimLoop.speed` (slow motion:
0.05 to 1; the control still runs at the model's timestep of simulated time), sleeping
between batches, never trying to catch up more than ``max_lag_s``; ``"fast"`` steps as fast as
the machine allows.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any, Literal, Protocol

from wbmc.history import EVERY_TICKS, HISTORY_S, History, Twin
from wbmc.loop_requests import Request, Requests, Robots, Ticket, request_targets
from wbmc.loop_ticks import LastResult, steps
from wbmc.pacing import Pacer
from wbmc.sim import Simulation, StepResult
from wbmc.snapshot import (
    AttractorView,
    AttractorViews,
    RecentMedian,
    Snapshot,
    TickView,
    attractor_views,
    robot_fields,
)

__all__ = [
    "MAX_QUEUED_STEPS",
    "SPEED_RANGE",
    "Robots",
    "AttractorView",
    "Producer",
    "SimLoop",
    "Snapshot",
    "Ticket",
    "TickView",
    "attractor_views",
]

log = logging.getLogger(__name__)

Pacing = Literal["realtime", "fast"]
SPEED_RANGE = (0.05, 1.0)  # slow motion: sim time per wall time, in real-time pacing
MAX_QUEUED_STEPS = 1000  # single steps waiting at most (1 s of 1 ms steps); more are dropped
STEPS_PER_TURN = 20  # single steps run per turn of the loop (requests are served in between)


class Producer(Protocol):
    """Data a front end needs beyond the common :class:`Snapshot`, computed in the loop thread.

    The loop calls it at most every ``period_s`` of wall time, when it publishes, with the
    simulation and the last step's result (None before the first step or after a reset), and
    publishes what it returns in ``Snapshot.extra[name]``; it must return copies (plain Python,
    numpy copies, frozen dataclasses), never a live MuJoCo or pinocchio object. The last value
    is kept between two calls; a reset clears it."""

    period_s: float

    def __call__(self, sim: Simulation, last: StepResult | None) -> Any: ...


class Producers:
    """The producers a front end asked for and their last outputs (the loop thread only)."""

    def __init__(self) -> None:
        self._producers: dict[str, Producer] = {}
        self._produced: dict[str, tuple[float, Any]] = {}  # name -> (wall time, output)

    def set(self, name: str, producer: Producer | None) -> None:
        self._produced.pop(name, None)
        if producer is None:
            self._producers.pop(name, None)
        else:
            self._producers[name] = producer

    def forget_outputs(self) -> None:
        """After a reset: every producer computes afresh."""
        self._produced.clear()

    def produce(
        self, sim: Simulation, last: StepResult | None, now: float
    ) -> tuple[dict[str, Any], str]:
        """Every producer's output, each recomputed when its period has passed, and the error
        of one that raised ("" if none did): it publishes None and is dropped."""
        out: dict[str, Any] = {}
        error = ""
        for name, producer in list(self._producers.items()):
            at, value = self._produced.get(name, (-math.inf, None))
            if now - at >= producer.period_s:
                try:
                    value = producer(sim, last)
                except Exception as exc:  # a view's producer must not end the loop
                    error = f"{name} failed: {type(exc).__name__}: {exc}"
                    log.error("%s\n%s", error, traceback.format_exc())
                    del self._producers[name]
                    value = None
                self._produced[name] = (now, value)
            out[name] = value
        return out, error


class SimLoop:
    """Runs ``sim.step()`` in a thread with the given pacing; see the module docstring.

    Args:
        sim: the simulation (owned by the loop from now on).
        pacing: ``"realtime"`` or ``"fast"``.
        on_step: called in the loop thread after each step of robot A with (sim, result),
            e.g. a logger.
        publish_hz: how often the snapshot is refreshed.
        max_lag_s: in real time, how far behind wall time the loop may fall and still catch
            up (a stall of the thread longer than this is dropped: the RTF shows it).
        clock: the wall clock [s] the pacing follows (tests drive it: they count steps).
        history_s: simulated time the history keeps [s] (:mod:`wbmc.history`).
        history_every: ticks between two of its moments (fewer: less memory and GIL time).
    """

    def __init__(
        self,
        sim: Simulation,
        *,
        pacing: Pacing = "realtime",
        on_step: Callable[[Simulation, StepResult], None] | None = None,
        publish_hz: float = 60.0,
        max_lag_s: float = 0.25,
        clock: Callable[[], float] = time.perf_counter,
        history_s: float = HISTORY_S,
        history_every: int = EVERY_TICKS,
    ) -> None:
        self._clock = clock
        self.sim = sim
        self.pacing = pacing
        self.on_step = on_step
        self.publish_period = 1.0 / publish_hz
        self._requests = Requests()
        self._lock = threading.Lock()
        self._snapshot = Snapshot()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.paused = False
        self._auto_paused = False
        self._single_steps = 0
        self._resets = 0
        self._tick_ns = RecentMedian()  # [ns]
        self._step_ns = RecentMedian()  # [ns]
        self._error = ""
        self.exceptions = 0
        self.steps = self.calls = 0  # ticks done; robot A's calls for them (several each)
        self.pacer = Pacer(clock, max_lag_s)
        self.pacer.restart(sim.time)
        self._producers = Producers()
        self.history = History(history_s, history_every)  # robot A's (the loop thread only)
        self.history.start(sim)
        self.b: Twin | None = None  # robot B of a comparison
        self.editing = "a"  # the robot the board's requests go to
        self._views = AttractorViews()
        self._last_of: Callable[[], StepResult | None] | None = None
        self._last_value: StepResult | None = None
        self._publish()  # a first snapshot (this thread owns the simulation until start)

    # --- thread control -------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="wbmc-sim", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # --- requests from other threads ------------------------------------------------
    def submit(
        self, fn: Request, wait: bool = False, timeout: float = 5.0, robots: Robots = "edited"
    ) -> Any:
        """Queue ``fn(sim)`` for the loop thread: its :class:`Ticket` (applied, with the serial
        of the first snapshot showing the outcome, once the loop ran it); with ``wait``, block
        and return its result instead (:meth:`Ticket.outcome`). ``robots``: ``"edited"`` runs
        it on the robot the board edits when it is served (A unless a comparison edits B),
        ``"all"`` on A and then B (a push, an event), ``"a"`` on A, ``"b"`` on B (dropped
        without a comparison)."""
        ticket = self._requests.submit(fn, robots)
        return ticket.outcome(timeout) if wait else ticket

    def ask(self, fn: Request, robots: Robots = "edited") -> Ticket:
        """Queue ``fn(sim)`` (never waits): its :class:`Ticket` (``submit`` without ``wait``)."""
        return self._requests.submit(fn, robots)

    def _loop_request(self, fn: Callable[[], object]) -> Ticket:
        return self.ask(lambda _: fn(), robots="a")

    def pause(self) -> Ticket:
        """Stop stepping; single steps still waiting are dropped."""
        return self._loop_request(lambda: self._set_paused(True))

    def resume(self) -> Ticket:
        """Step in real time again (single steps still waiting are dropped: it runs anyway).
        From a moment of the history: a branch, with the settings now in force."""
        return self._loop_request(lambda: self._set_paused(False))

    def _set_paused(self, paused: bool) -> None:
        self.paused = paused
        self._single_steps = 0

    def step_once(self, n: int = 1) -> Ticket:
        """Pause, and advance ``n`` steps. At most :data:`MAX_QUEUED_STEPS` wait at any time
        (more are dropped); Pause, Resume and Reset drop those waiting."""

        def _step() -> None:
            self.paused = True
            self._single_steps = min(MAX_QUEUED_STEPS, self._single_steps + max(0, int(n)))

        return self._loop_request(_step)

    @property
    def queued_steps(self) -> int:
        """Single steps waiting (read by the loop thread; elsewhere a hint)."""
        return self._single_steps

    def reset(self) -> Ticket:
        """The scene from its start (a comparison ends: robot A is kept)."""
        return self._loop_request(self._do_reset)

    def set_speed(self, speed: float) -> Ticket:
        """Slow motion: sim time per wall time in real-time pacing, in :data:`SPEED_RANGE`."""
        lo, hi = SPEED_RANGE
        if not (isinstance(speed, (int, float)) and lo <= float(speed) <= hi):
            raise ValueError(f"speed must be in [{lo:g}, {hi:g}], got {speed!r}")

        def _set() -> None:
            self.pacer.speed = float(speed)
            self._restart_clock()

        return self._loop_request(_set)

    def set_producer(self, name: str, producer: Producer | None) -> Ticket:
        """Publish ``producer``'s output as ``Snapshot.extra[name]`` (None: stop). Queued like
        any request: the producer runs in the loop thread only."""
        return self._loop_request(lambda: self._producers.set(name, producer))

    def replace_simulation(self, new_sim: Simulation) -> Ticket:
        """Swap in another simulation (a scene switch), in the loop thread (a comparison
        ends)."""

        def _swap() -> None:
            self.sim = new_sim
            if self._auto_paused:  # paused by a failure, not by the user: run again
                self.paused = False
            self._after_reset()

        return self._loop_request(_swap)

    # --- the history and a comparison ------------------------------------
    def scrub(self, t: float) -> Ticket:
        """Pause and show the moment of sim time ``t`` [s] (the nearest tick the history
        keeps; both robots in a comparison): robot, torques, contacts, status. The newer
        moments are kept until the simulation steps on from there (a branch)."""
        if not (isinstance(t, (int, float)) and math.isfinite(t)):
            raise ValueError(f"timeline: a time must be a finite number of seconds, got {t!r}")
        return self._loop_request(lambda: self._scrub(float(t)))

    def _scrub(self, t: float) -> None:
        self.paused = True
        self._single_steps = 0
        if self.b is not None:  # both robots: the moments both keep
            t = max(t, self.b.history.span[0])
        tick = self.history.nearest_tick(t, self.sim.model.opt.timestep)
        self._last = self.history.seek(self.sim, tick, self.sim.step)
        if self.b is not None:
            self.b.seek(tick)
        self._restart_clock()

    def compare(self) -> Ticket:
        """Start a comparison: robot B, a copy of A in its moment now (shown or newest) with
        a copy of its settings. The board then edits the robot :meth:`edit` names."""
        return self._loop_request(
            lambda: setattr(self, "b", Twin.of(self.sim, self.history, self._last))
        )

    def end_compare(self, keep: str = "a") -> Ticket:
        """End the comparison, keeping robot ``keep`` (``"a"`` or ``"b"``) as the robot."""
        if keep not in ("a", "b"):
            raise ValueError(f"keep: must be 'a' or 'b', got {keep!r}")

        def _end() -> None:
            if self.b is not None and keep == "b":
                self.sim, self.history, self._last = self.b.sim, self.b.history, self.b.last
            self.b = None
            self.editing = "a"

        return self._loop_request(_end)

    def edit(self, robot: str) -> Ticket:
        """Which robot the board's requests go to: ``"a"`` or ``"b"`` (B only while
        comparing)."""
        if robot not in ("a", "b"):
            raise ValueError(f"edit: must be 'a' or 'b', got {robot!r}")

        return self._loop_request(lambda: setattr(self, "editing", robot if self.b else "a"))

    def snapshot(self) -> Snapshot:
        with self._lock:
            return self._snapshot

    # --- the loop -------------------------------------------------------------------
    def _do_reset(self) -> None:
        self.sim.reset()
        if self._auto_paused:  # paused by a failure, not by the user: run again
            self.paused = False
        self._after_reset()

    def _after_reset(self) -> None:
        self._resets += 1
        self._single_steps = 0  # a reset starts the scene again: no steps left from before
        self._error = ""
        self._auto_paused = False
        self._producers.forget_outputs()
        self.history.start(self.sim)
        self.b = None
        self.editing = "a"
        self._last = None
        self._restart_clock()
        self._publish()

    def _restart_clock(self) -> None:
        """Real-time pacing counts from now (after a reset, a pause or a speed change)."""
        self.pacer.restart(self.sim.time)

    def _targets(self, robots: Robots) -> list[Simulation]:
        return request_targets(self.sim, self.b, self.editing, robots)

    def _drain_requests(self) -> None:  # (each ticket: the serial of the next snapshot)
        error = self._requests.run(self._targets, lambda: self._snapshot.serial + 1)
        if error is None:
            return
        if error:
            self._error = error
        # a change of settings between two ticks: a moment of the history
        self.history.after_requests(self.sim)
        if self.b is not None:
            self.b.history.after_requests(self.b.sim)

    def _one_step(self) -> bool:
        """One tick of each robot that can step; whether one did."""
        return self._steps(1) > 0

    def _steps(self, limit: int) -> int:
        """Up to ``limit`` ticks of each robot that can step, B as many as A (several in one
        C++ call when the loop step applies: :func:`wbmc.loop_ticks.steps`); the ticks done."""
        return steps(self, limit)

    _last = LastResult()  # robot A's last tick's result (built when read)

    def _guarded(self, sim: Simulation) -> StepResult | None:
        try:
            return sim.step()
        except Exception as exc:  # a controller bug must not kill the server
            self._failed(exc)
            return None

    def _failed(self, exc: Exception) -> None:
        self.exceptions += 1
        self._error = f"step failed: {type(exc).__name__}: {exc}"
        log.error("%s\n%s", self._error, traceback.format_exc())
        self.paused = True
        self._auto_paused = True

    def _log(self, res: StepResult) -> None:
        if self.on_step is not None:
            try:
                self.on_step(self.sim, res)
            except Exception as exc:
                self.exceptions += 1
                self._error = f"logging failed: {type(exc).__name__}: {exc}"
                log.error("%s", self._error)

    def _publish(self) -> None:
        sim = self.sim
        now = self._clock()
        rtf = self.pacer.realtime_factor(now, sim.time)
        extra, error = self._producers.produce(sim, self._last, now)
        if error:
            self.exceptions += 1
            self._error = error
        snap = Snapshot(
            **robot_fields(sim, self._last, self._views),
            paused=self.paused,
            realtime_factor=rtf,
            tick_us=self._tick_ns.median() / 1e3,
            step_us=self._step_ns.median() / 1e3,
            speed=self.pacer.speed,
            extra=extra,
            serial=self._snapshot.serial + 1,
            resets=self._resets,
            error=self._error,
            **history_fields(self.history, self.b),
            editing=self.editing,
        )
        with self._lock:
            self._snapshot = snap

    @property
    def speed(self) -> float:
        """Sim time per wall time asked for (real-time pacing)."""
        return self.pacer.speed

    def _can_step(self) -> bool:
        return self.sim.status.ok or (self.b is not None and self.b.sim.status.ok)

    def _run(self) -> None:
        raise_priority()
        dt = self.sim.model.opt.timestep
        self.pacer.restart(self.sim.time)
        last_publish = 0.0
        self._publish()
        while not self._stop.is_set():
            self._drain_requests()
            now = self._clock()
            stepping = not self.paused and self._can_step()
            if stepping:
                n = 10 if self.pacing == "fast" else self.pacer.steps_due(now, self.sim.time, dt)
                done = 0
                while done < n:
                    k = self._steps(n - done)
                    if not k:
                        break
                    done += k
                    if self._clock() - now > 0.02:  # stay responsive to requests
                        break
            elif self._single_steps > 0:
                for _ in range(min(self._single_steps, STEPS_PER_TURN)):
                    self._single_steps -= 1
                    if not self._one_step():  # failed or stopped: the rest are dropped
                        self._single_steps = 0
                        break
            if not stepping:
                # paused or stopped: wall clock restarts on resume, no RTF across the pause
                self.pacer.restart(self.sim.time)
            now = self._clock()
            if now - last_publish >= self.publish_period or not stepping:
                try:
                    self._publish()
                except Exception as exc:  # a snapshot that fails must not end the loop
                    self.exceptions += 1
                    self._error = f"snapshot failed: {type(exc).__name__}: {exc}"
                    log.error("%s\n%s", self._error, traceback.format_exc())
                last_publish = now
            _rest(self, stepping, dt)


def _rest(loop: SimLoop, stepping: bool, dt: float) -> None:
    """The loop thread's sleep after a turn: 10 ms paused or stopped; in real time until a
    history moment's worth of ticks is due (2-10 ms: its ticks in one C++ call, few wake-ups
    of the threads that share the GIL, requests served in between); none running fast."""
    if not stepping:
        time.sleep(0.01)
    elif loop.pacing == "realtime":
        batch = loop.history.every * dt
        time.sleep(loop.pacer.wait_s(loop._clock(), loop.sim.time, batch, 0.002, 0.01))


def history_fields(history: History, b: Twin | None) -> dict[str, Any]:
    """The snapshot's history and comparison fields: the span both robots can show again,
    the memory both histories hold, whether the past is on show (and a change waits for the
    branch), and B's own fields."""
    span = history.span
    if b is None:
        return {"history_span": span, "history_bytes": history.nbytes,
                "in_past": not history.at_end, "settings_pending": history.pending}  # fmt: skip
    return {
        "history_span": (max(span[0], b.history.span[0]), span[1]),
        "history_bytes": history.nbytes + b.history.nbytes,
        "in_past": not history.at_end,
        "settings_pending": history.pending or b.history.pending,
        "b": Snapshot(**robot_fields(b.sim, b.last, b.views)),
    }


def raise_priority() -> None:
    """Ask the OS to favour this thread over the browser sharing the cores (nice -10).
    Allowed for root or with CAP_SYS_NICE; otherwise a no-op. ``WBMC_LOOP_NICE=0`` in the
    environment leaves the priority alone (what an ordinary user gets)."""
    if not hasattr(os, "setpriority") or os.environ.get("WBMC_LOOP_NICE") == "0":
        return
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -10)
    except OSError:
        pass
