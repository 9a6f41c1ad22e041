"""The simulation thread: the only owner of the :class:`~wbmc.sim.Simulation`.

The thread contract (every front end follows it):

- **One owner.** The loop thread alone touches the ``Simulation``, its ``MjData``, the
  controller, the attractor objects and pinocchio's data. Other threads change them only by
  :meth:`SimLoop.submit`: a request (a function of the simulation) the loop runs before its
  next tick. A UI callback submits and returns; it never waits for the loop
  (``submit(wait=True)`` is for scripts, tests and the UI's render thread,
  with a timeout).
- **Snapshots are copies.** After each batch of ticks the loop publishes a :class:`Snapshot`:
  numpy copies, floats, strings and each attractor's parameter values as plain Python; never a
  live MuJoCo or pinocchio object. Any thread may read it (:meth:`SimLoop.snapshot`), under
  the loop's one lock, and keep it.
- **The loop never calls the UI.** What the loop has to tell the user is in the snapshot
  (``status``, ``error``) or in a thread-safe queue of the UI's own (the playground's
  ``Notices``), which the UI drains in its own thread.
- **A callback in the loop thread** (``on_step``) must not block (no network, no UI calls).

Pacing: ``"realtime"`` keeps sim time on wall time times :attr:`SimLoop.speed` (slow motion:
0.05 to 1; the control still runs at the model's timestep of simulated time), sleeping
between batches, never trying to catch up more than ``max_lag_s``; ``"fast"`` steps as fast as
the machine allows.
"""

from __future__ import annotations

import logging
import math
import os
import queue
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np

from wbmc.measures import Measures, measures
from wbmc.overlay import OverlayData, overlay_data
from wbmc.sim import SimStatus, Simulation, StepResult

log = logging.getLogger(__name__)

Pacing = Literal["realtime", "fast"]
SPEED_RANGE = (0.05, 1.0)  # slow motion: sim time per wall time, in real-time pacing
MAX_QUEUED_STEPS = 1000  # single steps waiting at most (1 s of 1 ms steps); more are dropped
STEPS_PER_TURN = 20  # single steps run per turn of the loop (requests are served in between)
Request = Callable[[Simulation], object]


class Producer(Protocol):
    """Data a front end needs beyond the common :class:`Snapshot`, computed in the loop thread.

    The loop calls it at most every ``period_s`` of wall time, when it publishes, with the
    simulation and the last step's result (None before the first step or after a reset), and
    publishes what it returns in ``Snapshot.extra[name]``; it must return copies (plain Python,
    numpy copies, frozen dataclasses), never a live MuJoCo or pinocchio object. The last value
    is kept between two calls; a reset clears it."""

    period_s: float

    def __call__(self, sim: Simulation, last: StepResult | None) -> Any: ...


class RecentMedian:
    """The median of the last ``size`` samples, in a fixed ring buffer; recomputed after every
    ``every`` new samples (the status line needs no more, and a median costs ~10 us)."""

    def __init__(self, size: int = 500, every: int = 100) -> None:
        self._ring = np.zeros(size, dtype=np.int64)
        self._count = 0
        self._every = every
        self._median = 0.0
        self._at = 0  # the count the median was computed at

    def __len__(self) -> int:
        return min(self._count, len(self._ring))

    def add(self, x: int) -> None:
        self._ring[self._count % len(self._ring)] = x
        self._count += 1

    def median(self) -> float:
        if self._count and (self._at == 0 or self._count - self._at >= self._every):
            self._median = float(np.median(self._ring[: len(self)]))
            self._at = self._count
        return self._median


@dataclass(frozen=True)
class TickView:
    """One tick's controller signals, copied (n-vectors in the model's joint order).

    Attributes:
        time: sim time [s]; q_joints: joint angles [rad].
        tau_gc, tau_total, tau_cmd: [N m] (see :class:`~wbmc.controller.ControlOutput`).
        tau_attractors: each attractor's weighted torque [N m], by name.
        n_saturated: joints at their torque limit.
        measures: effort and momenta of the tick.
        pushes: (application point [m], force [N]) of the pushes acting.
    """

    time: float
    q_joints: np.ndarray
    tau_gc: np.ndarray
    tau_attractors: dict[str, np.ndarray]
    tau_total: np.ndarray
    tau_cmd: np.ndarray
    n_saturated: int
    measures: Measures
    pushes: tuple[tuple[np.ndarray, np.ndarray], ...]

    @classmethod
    def of(cls, res: StepResult) -> TickView:
        out, state = res.out, res.state
        return cls(
            time=float(state.time),
            q_joints=state.q_joints.copy(),
            tau_gc=out.tau_gc.copy(),
            tau_attractors={k: v.copy() for k, v in out.tau_attractors.items()},
            tau_total=out.tau_total.copy(),
            tau_cmd=out.tau_cmd.copy(),
            n_saturated=out.n_saturated,
            measures=measures(state),
            pushes=tuple((p.copy(), f.copy()) for p, f in res.pushes),
        )


@dataclass(frozen=True)
class AttractorView:
    """An attractor's identity and current parameter values (plain Python, a copy), and what
    the page calls its site (a per-site attractor: the model's label of it, else "")."""

    name: str
    kind: str
    values: dict[str, Any]
    site_label: str = ""


def attractor_views(sim: Simulation) -> tuple[AttractorView, ...]:
    """Copies of the simulation's attractors' identities and values (in the loop thread)."""

    def label(a: Any) -> str:
        site = getattr(a, "site", None)
        return sim.coman.site_label(site) if isinstance(site, str) and site else ""

    return tuple(AttractorView(a.name, a.kind, a.values(), label(a)) for a in sim.attractors)


@dataclass
class Snapshot:
    """A copy of what the UI shows, taken by the loop thread (safe to read anywhere)."""

    sim_time: float = 0.0
    xpos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    xquat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    status: SimStatus = field(default_factory=SimStatus)
    paused: bool = False
    realtime_factor: float = 0.0
    tick_us: float = 0.0  # median controller tick (state + torques) [us]
    tick_name: str = ""  # which tick runs: "compiled" or "python (<why>)"
    step_us: float = 0.0  # median full step incl. mj_step [us]
    contacts: tuple[str, ...] = ()
    last: TickView | None = None
    wbmc_on: bool = False
    serial: int = 0  # increments on every publish
    resets: int = 0  # increments on every reset / scene load
    error: str = ""  # last request or tick error, shown to the user
    overlay: OverlayData | None = None
    attractors: tuple[AttractorView, ...] = ()
    scene: str = ""
    speed: float = 1.0  # sim time per wall time asked for (real-time pacing)
    joint_anchor: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [m], world
    joint_axis: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # unit, world
    extra: dict[str, Any] = field(default_factory=dict)  # each producer's output, by name
    robot: str = ""  # the robot's MJCF file (a scene switch may change it)

    def attractor(self, name: str) -> AttractorView | None:
        return next((a for a in self.attractors if a.name == name), None)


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
        on_step: called in the loop thread after each step with (sim, result), e.g. a logger.
        publish_hz: how often the snapshot is refreshed.
        max_lag_s: in real time, how far behind wall time the loop may fall and still catch
            up (a stall of the thread longer than this is dropped: the RTF shows it).
        clock: the wall clock [s] the pacing follows (``time.perf_counter``; tests drive the
            pacing with a clock of their own, so they count steps instead of timing them).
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
    ) -> None:
        self._clock = clock
        self.sim = sim
        self.pacing = pacing
        self.on_step = on_step
        self.publish_period = 1.0 / publish_hz
        self.max_lag_s = max_lag_s
        self._requests: queue.Queue[tuple[Request, threading.Event | None, list]] = queue.Queue()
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
        self._rtf_window: deque[tuple[float, float]] = deque(maxlen=400)
        self._error = ""
        self.exceptions = 0
        self.steps = 0
        self._wall0 = self._clock()
        self._sim0 = sim.time
        self._views_key: tuple = ()
        self._views: tuple[AttractorView, ...] = ()
        self.speed = 1.0
        self._producers = Producers()
        self._publish(None)  # a first snapshot (this thread owns the simulation until start)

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
    def submit(self, fn: Request, wait: bool = False, timeout: float = 5.0) -> object:
        """Queue ``fn(sim)`` for the loop thread. With ``wait``, block and return its result
        (re-raising its exception)."""
        done = threading.Event() if wait else None
        box: list = []
        self._requests.put((fn, done, box))
        if done is None:
            return None
        if not done.wait(timeout):
            raise TimeoutError("the simulation loop did not answer in time")
        if box and isinstance(box[0], BaseException):
            raise box[0]
        return box[0] if box else None

    def pause(self) -> None:
        """Stop stepping; single steps still waiting are dropped."""

        def _pause(sim: Simulation) -> None:
            self.paused = True
            self._single_steps = 0

        self.submit(_pause)

    def resume(self) -> None:
        """Step in real time again (single steps still waiting are dropped: it runs anyway)."""

        def _resume(sim: Simulation) -> None:
            self.paused = False
            self._single_steps = 0

        self.submit(_resume)

    def step_once(self, n: int = 1) -> None:
        """Pause, and advance ``n`` steps. At most :data:`MAX_QUEUED_STEPS` wait at any time
        (more are dropped); Pause, Resume and Reset drop those waiting."""

        def _step(sim: Simulation) -> None:
            self.paused = True
            self._single_steps = min(MAX_QUEUED_STEPS, self._single_steps + max(0, int(n)))

        self.submit(_step)

    @property
    def queued_steps(self) -> int:
        """Single steps waiting (read by the loop thread; elsewhere a hint)."""
        return self._single_steps

    def reset(self) -> None:
        self.submit(lambda sim: self._do_reset(sim))

    def set_speed(self, speed: float) -> None:
        """Slow motion: sim time per wall time in real-time pacing, in :data:`SPEED_RANGE`."""
        lo, hi = SPEED_RANGE
        if not (isinstance(speed, (int, float)) and lo <= float(speed) <= hi):
            raise ValueError(f"speed must be in [{lo:g}, {hi:g}], got {speed!r}")

        def _set(sim: Simulation) -> None:
            self.speed = float(speed)
            self._restart_clock()

        self.submit(_set)

    def set_producer(self, name: str, producer: Producer | None) -> None:
        """Publish ``producer``'s output as ``Snapshot.extra[name]`` (None: stop). Queued like
        any request: the producer runs in the loop thread only."""
        self.submit(lambda sim: self._producers.set(name, producer))

    def replace_simulation(self, new_sim: Simulation) -> None:
        """Swap in another simulation (a scene switch), in the loop thread."""

        def _swap(_: Simulation) -> None:
            self.sim = new_sim
            if self._auto_paused:  # paused by a failure, not by the user: run again
                self.paused = False
            self._after_reset()

        self.submit(_swap)

    def snapshot(self) -> Snapshot:
        with self._lock:
            return self._snapshot

    # --- the loop -------------------------------------------------------------------
    def _do_reset(self, sim: Simulation) -> None:
        sim.reset()
        if self._auto_paused:  # paused by a failure, not by the user: run again
            self.paused = False
        self._after_reset()

    def _after_reset(self) -> None:
        self._resets += 1
        self._single_steps = 0  # a reset starts the scene again: no steps left from before
        self._error = ""
        self._auto_paused = False
        self._producers.forget_outputs()
        self._restart_clock()
        self._publish(None)

    def _restart_clock(self) -> None:
        """Real-time pacing counts from now (after a reset, a pause or a speed change)."""
        self._rtf_window.clear()
        self._wall0 = self._clock()
        self._sim0 = self.sim.time

    def _drain_requests(self) -> None:
        while True:
            try:
                fn, done, box = self._requests.get_nowait()
            except queue.Empty:
                return
            try:
                box.append(fn(self.sim))
            except Exception as exc:  # a bad request must not kill the loop
                box.append(exc)
                self._error = f"{type(exc).__name__}: {exc}"
                log.warning("request failed: %s", self._error)
            finally:
                if done is not None:
                    done.set()

    def _one_step(self) -> StepResult | None:
        t0 = time.perf_counter_ns()
        try:
            res = self.sim.step()
        except Exception as exc:  # a controller bug must not kill the server
            self.exceptions += 1
            self._error = f"step failed: {type(exc).__name__}: {exc}"
            log.error("%s\n%s", self._error, traceback.format_exc())
            self.paused = True
            self._auto_paused = True
            return None
        self._step_ns.add(time.perf_counter_ns() - t0)
        self.steps += 1
        if res is not None:
            self._tick_ns.add(getattr(self.sim, "last_tick_ns", 0))
            if self.on_step is not None:
                try:
                    self.on_step(self.sim, res)
                except Exception as exc:
                    self.exceptions += 1
                    self._error = f"logging failed: {type(exc).__name__}: {exc}"
                    log.error("%s", self._error)
        return res

    def _publish(self, last: StepResult | None) -> None:
        sim = self.sim
        d = sim.data
        now = self._clock()
        self._rtf_window.append((now, self.sim.time))
        rtf = 0.0
        if len(self._rtf_window) >= 2:
            (w0, s0), (w1, s1) = self._rtf_window[0], self._rtf_window[-1]
            while len(self._rtf_window) > 2 and w1 - self._rtf_window[0][0] > 2.0:
                self._rtf_window.popleft()
                w0, s0 = self._rtf_window[0]
            rtf = (s1 - s0) / (w1 - w0) if w1 > w0 else 0.0
        snap = Snapshot(
            sim_time=self.sim.time,
            xpos=d.xpos.copy(),
            xquat=d.xquat.copy(),
            status=self.sim.status,
            paused=self.paused,
            realtime_factor=rtf,
            tick_us=self._tick_ns.median() / 1e3,
            tick_name=sim.controller.tick_name,
            step_us=self._step_ns.median() / 1e3,
            contacts=last.state.contacts if last is not None else (),
            last=TickView.of(last) if last is not None else None,
            speed=self.speed,
            joint_anchor=d.xanchor.copy(),
            joint_axis=d.xaxis.copy(),
            extra=self._produce(sim, last, now),
            robot=str(sim.coman.xml_path),
            wbmc_on=sim.wbmc_on,
            serial=self._snapshot.serial + 1,
            resets=self._resets,
            error=self._error,
            overlay=overlay_data(sim.model, d, sim.last_contacts, sim.contacts),
            attractors=self._attractor_views(sim),
            scene=sim.scene.name if sim.scene is not None else "",
        )
        with self._lock:
            self._snapshot = snap

    def _produce(self, sim: Simulation, last: StepResult | None, now: float) -> dict[str, Any]:
        out, error = self._producers.produce(sim, last, now)
        if error:
            self.exceptions += 1
            self._error = error
        return out

    def _steps_due(self, now: float, dt: float) -> int:
        """Real-time pacing: the steps of ``dt`` [s] that bring sim time to ``speed`` times the
        wall time since the clock started (a debt beyond ``max_lag_s`` of sim time is dropped:
        the real-time factor shows it)."""
        speed = self.speed
        behind = (now - self._wall0) * speed - (self.sim.time - self._sim0)
        if behind > self.max_lag_s:
            self._wall0 = now - (self.sim.time - self._sim0 + self.max_lag_s) / speed
            behind = self.max_lag_s
        return max(0, int(behind / dt + 1e-6))  # (rounding of the wall clock difference)

    def _attractor_views(self, sim: Simulation) -> tuple[AttractorView, ...]:
        """:func:`attractor_views`, rebuilt only when an attractor was assigned to (its
        version) or the set changed."""
        key = tuple((id(a), a.version) for a in sim.attractors)
        if key != self._views_key:
            self._views = attractor_views(sim)
            self._views_key = key
        return self._views

    def _raise_priority(self) -> None:
        """Ask the OS to favour this thread over the browser sharing the cores (nice -10).
        Allowed for root or with CAP_SYS_NICE; otherwise a no-op. ``WBMC_LOOP_NICE=0`` in the
        environment leaves the priority alone (what an ordinary user gets)."""
        if not hasattr(os, "setpriority") or os.environ.get("WBMC_LOOP_NICE") == "0":
            return
        try:
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -10)
        except OSError:
            pass

    def _run(self) -> None:
        self._raise_priority()
        dt = self.sim.model.opt.timestep
        self._wall0 = self._clock()
        self._sim0 = self.sim.time
        last_publish = 0.0
        last: StepResult | None = None
        self._publish(None)
        while not self._stop.is_set():
            self._drain_requests()
            now = self._clock()
            stepping = not self.paused and self.sim.status.ok
            if stepping:
                n = 10 if self.pacing == "fast" else self._steps_due(now, dt)
                for _ in range(n):
                    res = self._one_step()
                    if res is None:
                        break
                    last = res
                    if self._clock() - now > 0.02:  # stay responsive to requests
                        break
            elif self._single_steps > 0:
                for _ in range(min(self._single_steps, STEPS_PER_TURN)):
                    if not self.sim.status.ok:
                        break
                    self._single_steps -= 1
                    res = self._one_step()
                    if res is None:  # failed or stopped: the rest of the steps are dropped
                        self._single_steps = 0
                        break
                    last = res
            if not stepping:
                # paused or stopped: wall clock restarts on resume, no RTF across the pause
                self._wall0 = self._clock()
                self._sim0 = self.sim.time
                self._rtf_window.clear()
            now = self._clock()
            if now - last_publish >= self.publish_period or not stepping:
                try:
                    self._publish(last)
                except Exception as exc:  # a snapshot that fails must not end the loop
                    self.exceptions += 1
                    self._error = f"snapshot failed: {type(exc).__name__}: {exc}"
                    log.error("%s\n%s", self._error, traceback.format_exc())
                last_publish = now
            if self.pacing == "realtime" or not stepping:
                time.sleep(0.002 if stepping else 0.01)
