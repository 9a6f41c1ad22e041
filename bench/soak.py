"""Soak test of the playground: several clients hammering one server for minutes.

Starts :class:`wbmc.app.playground.Playground` (Rerun ``embedded`` on free ports unless
``--no-rerun``), opens ``--browsers`` real pages in headless Chromium (``tests/browser.py``'s
binary and flags) for the whole run, then lets ``--clients`` client threads (each with its own
RNG) act several times a second for ``--minutes``:

- slider, checkbox, dropdown and vector changes on the attractor controls (most actions);
- hand-target drags: the transform-controls messages a browser sends (drag start, updates,
  drag end), delivered to viser's handler on its event loop as ``tests/test_playground.py``
  does, and releases (the "Release ... hand" buttons);
- pushes (force / duration sliders, then a direction button), pause / step / resume;
- a scene switch (the scene dropdown) or a reset (the button) every 10-20 s per client, and a
  reset whenever the robot fell (falls are expected under random pushes);
- deliberately bad values (NaN, inf, out of range, unknown options) that must be refused.

GUI changes go through the shared server-side handles (``handle.value = ...`` runs the same
callbacks as a browser's change, in the client's thread); with a browser connected, a fraction
(``--msg-fraction``) goes through viser's ``GuiUpdateMessage`` handler as that browser's client
instead (callbacks in viser's thread pool, as for a real browser). Pushes hold a lock around
"set force, set duration, click" so that a refusal is attributed to the client that caused it.

Instrumentation (observation only, nothing of the app is changed): a root logging handler
counts records >= ERROR (the loop's step failures, the render thread's ``log.exception``), the
app's refusal notices (``wbmc.app.playground`` INFO records "... refused") and warnings; stderr is
teed to count printed tracebacks (viser prints exceptions of its thread-pool callbacks);
``threading.excepthook`` records crashed threads; ``Playground.set_attractor`` is wrapped on the
instance to detect GUI changes whose callback never reached it (``_syncing`` set by another
thread) and callbacks fired by the app's own GUI writes (``_syncing`` cleared by another thread).

Every 5 s: sim time, real-time factor, tick / step medians, RSS of this process, of the Rerun
server and of the browser processes, CPU use, exceptions and refusals so far. The real-time
factor ``rtf`` is measured here from the loop's step counter (sim seconds stepped per wall
second) over the 5 s, counting only while the robot runs (not paused, not fallen): resets and
scene switches every few seconds make the loop's own 2 s window (``rtf_loop``) restart often.

    python bench/soak.py [--minutes 10] [--clients 3] [--browsers 1] [--no-rerun] [--json]

``--json`` prints one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import math
import os
import sys
import threading
import time
import traceback
from collections import Counter
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the browser harness (tests/browser.py)

from browser import (  # noqa: E402
    CHROMIUM,
    CHROMIUM_ARGS,
    crop,
    decode_png,
    free_port,
    image_stats,
    wait_for_canvas,
)
from wbmc.app.playground import (  # noqa: E402
    PUSH_DIRECTIONS,
    Playground,
    PlaygroundConfig,
)

from wbmc.attractors import Attractor  # noqa: E402

_WEIGHT = next(p for p in Attractor.params() if p.name == "weight")
WEIGHT_LOG10_RANGE = tuple(math.log10(x) for x in _WEIGHT.gui_range)  # the weight slider's
from wbmc.scene import list_scenes  # noqa: E402

log = logging.getLogger("soak")

SAMPLE_PERIOD_S = 5.0
ROW_PERIOD_S = 30.0
WARMUP_S = 30.0
MONITOR_PERIOD_S = 0.05
BIG_ACTION_S = (10.0, 20.0)  # a scene switch or reset every 10-20 s per client
ACTION_RATE_HZ = (3.0, 5.0)  # per client
NAN, INF = float("nan"), float("inf")

# Weights of the ordinary actions (the scene switch / reset is scheduled separately).
ACTIONS: dict[str, float] = {
    "weight": 24.0,
    "enabled": 9.0,
    "param": 20.0,
    "choice": 4.0,
    "vector": 4.0,
    "drag": 12.0,
    "release": 3.0,
    "push": 6.0,
    "pause_step": 1.0,
    "bad": 8.0,
}
# Deliberately bad values; each must be refused (a notice, the old value kept).
BAD_KINDS = (
    "weight_nan",  # weight slider NaN
    "weight_inf",  # weight slider +inf
    "weight_range",  # weight slider log10 in [2, 4], above the slider's [-3, 1]
    "weight_overflow",  # weight slider 400: 10 ** 400 does not fit a float
    "param_nan",  # a number slider NaN
    "param_inf",  # a number slider +-inf
    "param_range",  # a number slider above its maximum or below its minimum
    "vector_nan",  # v_ref / l_ref with a NaN component
    "vector_range",  # v_ref / l_ref beyond its bound
    "choice_bogus",  # a dropdown (reading / form) set to an option it does not offer
    "push_nan",  # push force NaN or duration inf
    "push_range",  # push force 1e4 N, duration 0 s or 10 s
    "target_nan",  # a gizmo dragged to a NaN position (message path, asynchronous)
    "target_far",  # a gizmo dragged 50 m away (message path, asynchronous)
    "scene_bogus",  # the scene dropdown set to a scene that does not exist
)
ASYNC_BAD = ("target_nan", "target_far")  # refused in viser's thread pool: counted in totals


# ---------------------------------------------------------------------------- bookkeeping
@dataclass
class Sample:
    """One look at the running playground (cumulative counters since the clients started)."""

    wall: float  # [s] since the clients started
    sim_time: float  # [s] the loop's (restarts at every reset)
    rtf: float | None  # sim s per wall s while running, over the last 5 s (None: hardly ran)
    rtf_loop: float  # the loop's own real-time factor (its ~2 s window)
    run_fraction: float  # fraction of the last 5 s the robot was running
    tick_us: float  # median controller tick [us]
    step_us: float  # median full step [us]
    rss_mb: float  # this process
    rerun_rss_mb: float | None  # the Rerun server
    browser_rss_mb: float | None  # sum over the playwright driver and Chromium processes
    cpu_self: float  # cores used by this process over the last 5 s
    cpu_rerun: float
    cpu_browser: float
    cpu_others: float  # the rest of the machine
    load1: float
    actions: int
    refused: int
    exceptions: int
    loop_exceptions: int
    falls: int
    diverged: int
    resets: int
    scene_switches: int
    ws_clients: int
    fps: float | None  # browser animation frames per second (first page)
    status: str


class Stats:
    """Thread-safe counters and collected tracebacks."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.counts: Counter[str] = Counter()
        self.actions: Counter[str] = Counter()
        self.bad: Counter[tuple[str, str]] = Counter()
        self.client_errors: list[str] = []
        self.notes: Counter[str] = Counter()  # what happened, by kind
        self.examples: dict[str, str] = {}  # the first example of each note

    def add(self, key: str, n: int = 1) -> None:
        with self.lock:
            self.counts[key] += n

    def action(self, kind: str) -> None:
        with self.lock:
            self.actions[kind] += 1

    def bad_outcome(self, kind: str, outcome: str) -> None:
        with self.lock:
            self.bad[(kind, outcome)] += 1

    def client_error(self, text: str) -> None:
        with self.lock:
            self.counts["client_exceptions"] += 1
            self.client_errors.append(text)

    def note(self, key: str, example: str) -> None:
        with self.lock:
            self.notes[key] += 1
            self.examples.setdefault(key, example)


class LogCounter(logging.Handler):
    """Counts log records: errors (with text), warnings, and the app's refusal notices."""

    def __init__(self) -> None:
        super().__init__(level=logging.INFO)
        self.lock_ = threading.Lock()
        self.errors: list[tuple[str, str]] = []  # (thread name, message + traceback)
        self.errors_by_thread: Counter[str] = Counter()
        self.warnings: Counter[str] = Counter()
        self.refusals: Counter[str] = Counter()  # by notice title
        self.refusals_by_thread: Counter[int] = Counter()  # by thread ident
        self.refusals_by_kind: Counter[str] = Counter()  # client / viser pool / loop / other
        self.total_refusals = 0

    def emit(self, record: logging.LogRecord) -> None:
        try:
            msg = record.getMessage()
        except Exception:  # a malformed record must not break the count
            msg = str(record.msg)
        with self.lock_:
            if record.levelno >= logging.ERROR:
                text = msg
                if record.exc_info:
                    text += "\n" + "".join(traceback.format_exception(*record.exc_info))
                self.errors.append((record.threadName or "?", text))
                self.errors_by_thread[record.threadName or "?"] += 1
                print(f"[soak] ERROR logged in {record.threadName}: {msg[:200]}", flush=True)
            elif record.levelno >= logging.WARNING:
                self.warnings[f"{record.name}: {msg[:70]}"] += 1
            elif record.name.startswith("wbmc.app.playground") and record.args:
                title = str(record.args[0])
                if title.endswith("refused"):
                    self.total_refusals += 1
                    self.refusals[title] += 1
                    self.refusals_by_thread[record.thread or 0] += 1
                    self.refusals_by_kind[thread_kind(record.threadName or "")] += 1

    def refusals_of(self, ident: int) -> int:
        with self.lock_:
            return self.refusals_by_thread[ident]

    def errors_in(self, thread: str) -> int:
        with self.lock_:
            return self.errors_by_thread[thread]

    def errors_not_in(self, thread: str) -> int:
        with self.lock_:
            return sum(n for t, n in self.errors_by_thread.items() if t != thread)


def thread_kind(name: str) -> str:
    """Who refused, by thread name: a client thread, viser's pool, the loop, other."""
    if name.startswith("soak-client"):
        return "client"
    if name.startswith("ThreadPoolExecutor"):
        return "viser pool"
    if name == "wbmc-sim":
        return "loop"
    return name or "other"


class StderrTee:
    """Passes writes through to the real stderr, counting printed tracebacks."""

    def __init__(self, real: TextIO) -> None:
        self.real = real
        self.tracebacks = 0
        self.tail: list[str] = []
        self._partial = ""
        self._lock = threading.Lock()

    def write(self, s: str) -> int:
        with self._lock:
            self._partial += s
            *lines, self._partial = self._partial.split("\n")
            for line in lines:
                if line.startswith("Traceback (most recent call last)"):
                    self.tracebacks += 1
                self.tail = (self.tail + [line])[-60:]
        return self.real.write(s)

    def flush(self) -> None:
        self.real.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)


def rss_mb(pid: int | str = "self") -> float | None:
    """VmRSS of a process [MB] from /proc/<pid>/status (None if it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        return None
    return None


def browser_processes(exclude: set[int]) -> list[psutil.Process]:
    """Child processes of this one (playwright's driver, Chromium), without ``exclude``."""
    try:
        return [p for p in psutil.Process().children(recursive=True) if p.pid not in exclude]
    except psutil.Error:
        return []


def cpu_seconds(procs: list[psutil.Process]) -> float:
    """User + system CPU seconds of ``procs`` (those gone meanwhile count 0)."""
    total = 0.0
    for p in procs:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.Error:  # gone meanwhile
            continue
    return total


# ---------------------------------------------------------------------------- the monitor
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


# ---------------------------------------------------------------------------- the clients
@dataclass
class Shared:
    """What the client threads share."""

    app: Playground
    stats: Stats
    logs: LogCounter
    stop: threading.Event
    scenes: list[str]
    msg_fraction: float
    bad_kinds: tuple[str, ...]
    action_weights: dict[str, float]
    push_lock: threading.Lock = field(default_factory=threading.Lock)
    pauses_lock: threading.Lock = field(default_factory=threading.Lock)
    pauses_active: int = 0
    calls: threading.local = field(default_factory=threading.local)  # set_attractor calls


def instrument_set_attractor(shared: Shared) -> None:
    """Wrap ``Commands.set_attractor`` on the app's instance (the GUI callbacks look it up at
    call time): count calls per thread, and calls from the render thread (the app's own GUI
    writes are meant to be skipped while it writes)."""
    app = shared.app
    original = app.commands.set_attractor

    def counted(*args: Any, **kwargs: Any) -> bool:
        shared.calls.n = getattr(shared.calls, "n", 0) + 1
        if threading.current_thread().name == "wbmc-render":
            shared.stats.add("callbacks_from_app_writes")
            shared.stats.note(
                "a GUI write of the app ran its callback", f"set_attractor{args[:2]} (render)"
            )
        return original(*args, **kwargs)

    app.commands.set_attractor = counted  # type: ignore[method-assign]


def find_button(app: Playground, label: str) -> Any | None:
    """A GUI button by label (the release buttons keep no attribute on the app)."""
    assert app.server is not None
    for handle in list(app.server.gui._gui_input_handle_from_uuid.values()):
        if getattr(handle, "label", None) == label:
            return handle
    return None


def viser_value(old: Any, new: Any) -> Any:
    """``new`` as viser stores it in a handle holding ``old`` (to know whether it changes)."""
    if isinstance(old, tuple):
        return tuple(type(o)(n) for o, n in zip(old, new, strict=False))
    return type(old)(new)


def same(a: Any, b: Any) -> bool:
    """``a == b`` as viser compares values (False if it cannot compare)."""
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def same_robot_scenes(start: str) -> list[str]:
    """The scenes of ``scenes/`` on the start scene's robot with its attractor set: the clients
    act on the controls that set has (a scene of another robot, e.g. the 1-link, rebuilds the
    board with other controls)."""
    from wbmc.scene import load_scene, resolve_scene

    def key(path: Path) -> tuple[object, tuple[str, ...]]:
        scene = load_scene(path)
        return scene.model, tuple(sorted(scene.attractors)) + tuple(sorted(scene.end_effectors))

    first = key(resolve_scene(start))
    return [p.stem for p in list_scenes() if key(p) == first]


class Client(threading.Thread):
    """One simulated user: random actions at 3-5 per second through the GUI handles."""

    def __init__(self, index: int, seed: int, shared: Shared) -> None:
        super().__init__(name=f"soak-client-{index}", daemon=True)
        self.index = index
        self.rng = np.random.default_rng(seed)
        self.sh = shared
        self.app = shared.app
        self.rate = float(self.rng.uniform(*ACTION_RATE_HZ))
        self.client_id = f"soak-client-{index}"  # a gizmo drag's sender (not a real browser)
        self._notok_since: float | None = None
        self._notok_delay = 1.0
        self._paused_since: float | None = None
        kinds = list(shared.action_weights)
        p = np.array([shared.action_weights[k] for k in kinds])
        if not shared.bad_kinds:
            p[kinds.index("bad")] = 0.0
        self.kinds, self.p = kinds, p / p.sum()
        self.weights = list(self.app.gui.weight)
        self.numbers = [k for k, h in self.app.gui.params.items() if isinstance(h.value, float)]
        self.choices = [k for k, h in self.app.gui.params.items() if isinstance(h.value, str)]
        self.vectors = [k for k, h in self.app.gui.params.items() if isinstance(h.value, tuple)]

    # --- the loop ----------------------------------------------------------------
    def run(self) -> None:
        next_big = time.monotonic() + self.rng.uniform(*BIG_ACTION_S)
        while not self.sh.stop.is_set():
            self.sh.stop.wait(float(np.clip(self.rng.exponential(1.0 / self.rate), 0.02, 1.0)))
            if self.sh.stop.is_set():
                break
            try:
                self.recover()
                if time.monotonic() >= next_big:
                    next_big = time.monotonic() + self.rng.uniform(*BIG_ACTION_S)
                    self.scene_or_reset()
                else:
                    kind = str(self.rng.choice(self.kinds, p=self.p))
                    getattr(self, f"do_{kind}")()
            except Exception as exc:  # an exception no refusal explains
                text = f"{self.name}: {type(exc).__name__}: {exc}\n{traceback.format_exc()}"
                self.sh.stats.client_error(text)
                print(f"[soak] {self.name} raised {type(exc).__name__}: {exc}", flush=True)

    def recover(self) -> None:
        """Press Reset after a fall (0.5-2 s later, as a user would) and Resume when the loop
        stopped itself (a failed step pauses it) while nobody is pausing on purpose."""
        snap = self.app.loop.snapshot()
        now = time.monotonic()
        if not snap.status.ok:
            if self._notok_since is None:
                self._notok_since = now
                self._notok_delay = float(self.rng.uniform(0.5, 2.0))
            elif now - self._notok_since > self._notok_delay:
                self._notok_since = None
                self.click(self.app.gui.reset)
                self.sh.stats.add("resets")
                self.sh.stats.add("fall_resets")
        else:
            self._notok_since = None
        with self.sh.pauses_lock:
            pausing = self.sh.pauses_active > 0
        if snap.paused and not pausing:
            if self._paused_since is None:
                self._paused_since = now
            elif now - self._paused_since > 1.5:
                self._paused_since = None
                if snap.error.startswith("step failed"):
                    self.click(self.app.gui.reset)
                    self.sh.stats.add("resets")
                self.click(self.app.gui.resume)
                self.sh.stats.add("stuck_pause_recoveries")
                self.sh.stats.note(
                    f"resumed the loop, paused by: {snap.error[:60] or '(no error shown)'}",
                    snap.error,
                )
        else:
            self._paused_since = None

    # --- how a change reaches the app ----------------------------------------------
    def click(self, button: Any) -> None:
        """A button click, as viser's handle runs it."""
        button.value = True

    def set_value(
        self, handle: Any, value: Any, *, allow_msg: bool = True, track: bool = True
    ) -> bool:
        """A user's change of a GUI input: through the handle (callbacks in this thread) or,
        sometimes, as a connected browser's ``GuiUpdateMessage`` (callbacks in viser's pool).
        With ``track`` (an attractor control), detects a change whose callback never reached
        ``set_attractor`` (the app's ``_syncing`` flag was set by another thread).

        Returns whether the value differed from the one shown (viser runs no callback for an
        unchanged value; a message is assumed to differ).
        """
        app = self.app
        assert app.server is not None
        clients = list(app.server.get_clients())
        if allow_msg and clients and self.rng.random() < self.sh.msg_fraction:
            from viser import _messages

            payload = list(value) if isinstance(value, tuple) else value
            msg = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": payload})
            cid = clients[int(self.rng.integers(len(clients)))]
            asyncio.run_coroutine_threadsafe(
                app.server.gui._handle_gui_updates(cid, msg), app.server._event_loop
            ).result(5.0)
            self.sh.stats.add("gui_messages")
            return True
        old = handle.value
        changes = not same(old, viser_value(old, value))
        before = getattr(self.sh.calls, "n", 0)
        refusals = self.sh.logs.refusals_of(threading.get_ident())
        handle.value = value
        refused = self.sh.logs.refusals_of(threading.get_ident()) > refusals
        if track and changes and not refused and getattr(self.sh.calls, "n", 0) == before:
            self.sh.stats.add("dropped_updates")
            self.sh.stats.note(
                "a GUI change never reached set_attractor", f"{handle.label!r} = {value!r}"
            )
        return changes

    def step_value(self, handle: Any, value: float) -> float:
        """``value`` on the slider's grid, inside its range (as a browser's slider sends)."""
        lo, hi, step = float(handle.min), float(handle.max), float(handle.step)
        return float(np.clip(round(value / step) * step, lo, hi))

    def current(self, handle: Any, fallback: float) -> float:
        """The slider's value, or ``fallback`` if it shows something not finite (a refused
        value the app left on display)."""
        v = float(handle.value)
        return v if math.isfinite(v) else fallback

    # --- ordinary actions ------------------------------------------------------------
    def do_weight(self) -> None:
        """A weight slider moved (mostly a small step, sometimes back to weight 1)."""
        name = self.weights[int(self.rng.integers(len(self.weights)))]
        h = self.app.gui.weight[name]
        if self.rng.random() < 0.25:
            v = 0.0  # back to weight 1
        else:
            v = self.current(h, 0.0) + self.rng.normal(0.0, 0.4)
        self.set_value(h, self.step_value(h, v))
        self.sh.stats.action("weight")

    def do_enabled(self) -> None:
        """An attractor's checkbox (switched back on more often than off)."""
        name = list(self.app.gui.enabled)[int(self.rng.integers(len(self.app.gui.enabled)))]
        h = self.app.gui.enabled[name]
        on = bool(h.value)
        self.set_value(h, (self.rng.random() < 0.7) if on else (self.rng.random() < 0.8))
        self.sh.stats.action("enabled")

    def do_param(self) -> None:
        """A gain / bound slider moved (mostly near its value, sometimes anywhere)."""
        key = self.numbers[int(self.rng.integers(len(self.numbers)))]
        h = self.app.gui.params[key]
        lo, hi = float(h.min), float(h.max)
        if self.rng.random() < 0.15:
            v = self.rng.uniform(lo, hi)
        else:
            v = self.current(h, 0.5 * (lo + hi)) + self.rng.normal(0.0, 0.1 * (hi - lo))
        self.set_value(h, self.step_value(h, v))
        self.sh.stats.action("param")

    def do_choice(self) -> None:
        """A dropdown (MinEff reading, momentum form) set to one of its options."""
        key = self.choices[int(self.rng.integers(len(self.choices)))]
        h = self.app.gui.params[key]
        self.set_value(h, str(self.rng.choice(list(h.options))))
        self.sh.stats.action("choice")

    def do_vector(self) -> None:
        """v_ref / l_ref: zero or a small random vector."""
        key = self.vectors[int(self.rng.integers(len(self.vectors)))]
        h = self.app.gui.params[key]
        if self.rng.random() < 0.5:
            v = (0.0, 0.0, 0.0)
        else:
            bound = 0.1 if key[1] == "v_ref" else 0.5
            v = tuple(float(round(x, 2)) for x in self.rng.uniform(-bound, bound, 3))
        self.set_value(h, v)
        self.sh.stats.action("vector")

    def hand(self, site: str) -> np.ndarray:
        """Where the hand is now (the loop's snapshot) [m]."""
        ov = self.app.loop.snapshot().overlay
        if ov is None:
            return np.array([0.2, 0.2 if site[0] == "l" else -0.2, 0.8])
        return np.asarray(ov.sites[site], dtype=float)

    def drag(self, site: str, target: np.ndarray, n_updates: int) -> None:
        """What a browser sends while the user drags a gizmo: start, updates along the way
        (from where the gizmo is to ``target``), end."""
        from viser import _messages

        app = self.app
        assert app.server is not None
        scene, loop = app.server.scene, app.server._event_loop
        name = f"/targets/{site}"
        start = np.asarray(app.view("targets").handles[f"ee_{site}"].position, dtype=float)
        if not np.all(np.isfinite(start)) or np.linalg.norm(start) > 3.0:
            start = self.hand(site)  # the gizmo was left somewhere odd: grab it at the hand

        def send(coro: Any) -> None:
            asyncio.run_coroutine_threadsafe(coro, loop).result(5.0)

        cid = self.client_id
        send(
            scene._handle_transform_controls_drag_start(
                cid, _messages.TransformControlsDragStartMessage(name=name)
            )
        )
        for i in range(1, n_updates + 1):
            pos = start + (target - start) * (i / n_updates)
            msg = _messages.TransformControlsUpdateMessage(
                name=name, wxyz=(1.0, 0.0, 0.0, 0.0), position=tuple(float(x) for x in pos)
            )
            send(scene._handle_transform_controls_updates(cid, msg))
            time.sleep(float(self.rng.uniform(0.02, 0.05)))
        send(
            scene._handle_transform_controls_drag_end(
                cid, _messages.TransformControlsDragEndMessage(name=name)
            )
        )

    def do_drag(self) -> None:
        """A hand gizmo dragged to within 12 cm (per axis) of the hand."""
        site = "l_wrist" if self.rng.random() < 0.5 else "r_wrist"
        target = self.hand(site) + self.rng.uniform(-0.12, 0.12, 3)
        self.drag(site, target, int(self.rng.integers(3, 7)))
        self.sh.stats.action("drag")

    def do_release(self) -> None:
        """A "Release ... hand" button."""
        side = "left" if self.rng.random() < 0.5 else "right"
        button = find_button(self.app, f"Release {side} hand")
        if button is None:
            self.app.release_target("l_wrist" if side == "left" else "r_wrist")
        else:
            self.click(button)
        self.sh.stats.action("release")

    def do_push(self) -> None:
        """Force and duration sliders, then a direction button (10-100 N, 0.05-0.15 s)."""
        app = self.app
        label = str(self.rng.choice(list(PUSH_DIRECTIONS)))
        with self.sh.push_lock:
            mag = float(round(self.rng.uniform(10.0, 100.0)))
            self.set_value(app.gui.push_mag, mag, track=False)
            dur = float(round(self.rng.uniform(0.05, 0.15), 2))
            self.set_value(app.gui.push_dur, dur, track=False)
            app.gui.push.value = label
        self.sh.stats.action("push")

    def do_pause_step(self) -> None:
        """Pause, one to three 10 ms steps, resume."""
        with self.sh.pauses_lock:
            self.sh.pauses_active += 1
        try:
            self.click(self.app.gui.pause)
            time.sleep(0.15)
            for _ in range(int(self.rng.integers(1, 4))):
                self.click(self.app.gui.step)
                time.sleep(0.05)
            self.click(self.app.gui.resume)
        finally:
            with self.sh.pauses_lock:
                self.sh.pauses_active -= 1
        self.sh.stats.action("pause_step")

    def scene_or_reset(self) -> None:
        """Another scene from the dropdown, or the reset button (half each)."""
        if self.rng.random() < 0.5:
            current = self.app.gui.scene.value
            others = [s for s in self.sh.scenes if s != current]
            name = str(self.rng.choice(others))
            self.set_value(self.app.gui.scene, name, allow_msg=False, track=False)
            self.sh.stats.add("scene_switches")
            self.sh.stats.action("scene")
        else:
            self.click(self.app.gui.reset)
            self.sh.stats.add("resets")
            self.sh.stats.action("reset")

    # --- bad values ------------------------------------------------------------------
    def do_bad(self) -> None:
        """One deliberately bad value; record whether it was refused (a notice from this
        thread), accepted (no notice) or raised."""
        kind = str(self.rng.choice(list(self.sh.bad_kinds)))
        self.sh.stats.action("bad")
        if kind in ASYNC_BAD:
            site = "l_wrist" if self.rng.random() < 0.5 else "r_wrist"
            target = np.array([NAN, 0.0, 0.5]) if kind == "target_nan" else np.array([50, 0, 0.5])
            self.drag(site, target.astype(float), 1)
            self.sh.stats.bad_outcome(kind, "sent")
            return
        ident = threading.get_ident()
        before = self.sh.logs.refusals_of(ident)
        try:
            fired = self.bad_value(kind)
        except Exception:
            self.sh.stats.bad_outcome(kind, "raised")
            raise
        refused = self.sh.logs.refusals_of(ident) > before
        if not fired:  # the GUI still showed this bad value: viser ran no callback
            self.sh.stats.bad_outcome(kind, "unchanged")
            return
        self.sh.stats.bad_outcome(kind, "refused" if refused else "accepted")
        if not refused:
            self.sh.stats.note(f"bad value {kind} accepted", f"{self.name}")

    def bad_value(self, kind: str) -> bool:
        """Send one bad value; returns whether a callback ran (the value was new)."""
        app, rng = self.app, self.rng
        pick = lambda xs: xs[int(rng.integers(len(xs)))]  # noqa: E731
        if kind.startswith("weight_"):
            h = app.gui.weight[pick(self.weights)]
            value = {
                "weight_nan": NAN,
                "weight_inf": INF,
                "weight_range": float(rng.uniform(2.0, 4.0)),
                "weight_overflow": 400.0,
            }[kind]
            return self.set_value(h, value, allow_msg=False)
        elif kind.startswith("param_"):
            h = app.gui.params[pick(self.numbers)]
            lo, hi = float(h.min), float(h.max)
            if kind == "param_nan":
                value = NAN
            elif kind == "param_inf":
                value = INF if rng.random() < 0.5 else -INF
            else:
                value = hi + 0.5 * (hi - lo) + 1.0 if rng.random() < 0.5 else lo - 1.0
            return self.set_value(h, value, allow_msg=False)
        elif kind.startswith("vector_"):
            h = app.gui.params[pick(self.vectors)]
            value = (NAN, 0.0, 0.0) if kind == "vector_nan" else (0.0, 50.0, 0.0)
            return self.set_value(h, value, allow_msg=False)
        elif kind == "choice_bogus":
            return self.set_value(app.gui.params[pick(self.choices)], "bogus", allow_msg=False)
        elif kind.startswith("push_"):
            with self.sh.push_lock:
                mag0, dur0 = app.gui.push_mag.value, app.gui.push_dur.value
                if kind == "push_nan":
                    mag, dur = (NAN, 0.1) if rng.random() < 0.5 else (40.0, INF)
                else:
                    mag, dur = pick([(1e4, 0.1), (40.0, 0.0), (40.0, 10.0)])
                try:
                    self.set_value(app.gui.push_mag, mag, allow_msg=False, track=False)
                    self.set_value(app.gui.push_dur, dur, allow_msg=False, track=False)
                    app.gui.push.value = str(rng.choice(list(PUSH_DIRECTIONS)))
                finally:  # as a user would: put sane values back
                    app.gui.push_mag.value = mag0
                    app.gui.push_dur.value = dur0
            return True  # a button click always runs its callback
        elif kind == "scene_bogus":
            return self.set_value(app.gui.scene, "no_such_scene", allow_msg=False, track=False)
        raise ValueError(f"unknown bad kind {kind!r}")


# ---------------------------------------------------------------------------- the browsers
class Browsers(threading.Thread):
    """``n`` pages of the playground in one headless Chromium, open for the whole run.

    Counts page errors (uncaught JS exceptions), console errors, crashes, and the animation
    frame rate of the first page (a ``requestAnimationFrame`` counter).
    """

    def __init__(self, url: str, n: int, stop: threading.Event) -> None:
        super().__init__(name="soak-browser", daemon=True)
        self.url, self.n, self.stop_event = url, n, stop
        self.ready = threading.Event()
        self.error: str | None = None
        self.lock = threading.Lock()
        self.page_errors: list[str] = []
        self.console_errors: Counter[str] = Counter()
        self.crashes = 0
        self.fps: float | None = None
        self.final: list[dict[str, Any]] = []
        self.drawn_after_s: float | None = None

    def _on_console(self, msg: Any) -> None:
        if msg.type == "error":
            with self.lock:
                self.console_errors[str(msg.text)[:120]] += 1

    def _on_page_error(self, err: Any) -> None:
        with self.lock:
            self.page_errors.append(str(err)[:500])

    def _on_crash(self, _page: Any) -> None:
        with self.lock:
            self.crashes += 1

    def run(self) -> None:
        try:
            self._run()
        except Exception as exc:
            self.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
            print(f"[soak] browser thread failed: {type(exc).__name__}: {exc}", flush=True)
        finally:
            self.ready.set()

    def _run(self) -> None:
        if not CHROMIUM.exists():
            raise RuntimeError(f"Chromium not found at {CHROMIUM}")
        from playwright.sync_api import sync_playwright

        t0 = time.perf_counter()
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
            try:
                pages = []
                for _ in range(self.n):
                    page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
                    page.on("console", self._on_console)
                    page.on("pageerror", self._on_page_error)
                    page.on("crash", self._on_crash)
                    page.goto(self.url, wait_until="domcontentloaded")
                    pages.append(page)
                for page in pages:
                    wait_for_canvas(page, timeout=120.0)
                    page.evaluate(
                        "() => { window.__soakFrames = 0; const f = () => "
                        "{ window.__soakFrames++; requestAnimationFrame(f); }; "
                        "requestAnimationFrame(f); }"
                    )
                self.drawn_after_s = time.perf_counter() - t0
                self.ready.set()
                last_t, last_frames = time.perf_counter(), 0
                while not self.stop_event.is_set():
                    pages[0].wait_for_timeout(1000)  # lets playwright deliver page events
                    now = time.perf_counter()
                    if now - last_t >= SAMPLE_PERIOD_S:
                        frames = int(pages[0].evaluate("() => window.__soakFrames"))
                        self.fps = (frames - last_frames) / (now - last_t)
                        last_t, last_frames = now, frames
                for page in pages:
                    png = page.screenshot(type="png")
                    stats = image_stats(crop(decode_png(png), (0.25, 0.2, 0.72, 1.0)))
                    self.final.append(
                        {
                            "std": round(stats.std, 2),
                            "distinct_colors": stats.distinct_colors,
                            "nonblank": stats.std >= 3.0 and stats.distinct_colors >= 16,
                        }
                    )
            finally:
                browser.close()


# ---------------------------------------------------------------------------- the run
@contextmanager
def instrumented() -> Iterator[tuple[LogCounter, StderrTee, list[str]]]:
    """Root log counter, stderr tee and a thread excepthook, removed on exit."""
    counter = LogCounter()
    root = logging.getLogger()
    root.addHandler(counter)
    app_log = logging.getLogger("wbmc.app.playground")
    old_level = app_log.level
    app_log.setLevel(logging.INFO)  # the refusal notices are INFO records
    tee = StderrTee(sys.stderr)
    sys.stderr = tee  # type: ignore[assignment]
    crashed: list[str] = []
    old_hook = threading.excepthook

    def hook(args: threading.ExceptHookArgs) -> None:
        name = args.thread.name if args.thread is not None else "?"
        crashed.append(f"{name}: {args.exc_type.__name__}: {args.exc_value}")
        old_hook(args)

    threading.excepthook = hook
    try:
        yield counter, tee, crashed
    finally:
        threading.excepthook = old_hook
        sys.stderr = tee.real
        app_log.setLevel(old_level)
        root.removeHandler(counter)


def exception_total(app: Playground, sh: Shared, tee: StderrTee, crashed: list[str]) -> int:
    """Every kind of exception, each counted once: the loop's (also logged from its thread),
    the clients' unexplained ones, other threads' ERROR records (the render thread's
    ``log.exception``), printed tracebacks (viser's thread-pool callbacks; crashed threads)."""
    loop_part = max(app.loop.exceptions, sh.logs.errors_in("wbmc-sim"))
    return (
        loop_part
        + sh.stats.counts["client_exceptions"]
        + sh.logs.errors_not_in("wbmc-sim")
        + max(tee.tracebacks, len(crashed))
    )


def gui_mismatches(app: Playground) -> list[str]:
    """Where the (shared) GUI shows something other than what the simulation uses."""
    lo, hi = WEIGHT_LOG10_RANGE

    def read(sim: Any) -> dict[str, dict[str, Any]]:
        out = {}
        for a in sim.attractors:
            fields = {f: getattr(a, f) for (n, f) in app.gui.params if n == a.name}
            fields = {f: v.copy() if isinstance(v, np.ndarray) else v for f, v in fields.items()}
            target = getattr(a, "target", None)
            out[a.name] = {
                "enabled": bool(a.enabled),
                "weight": float(a.weight),
                "target": None if target is None else np.array(target, dtype=float),
                **fields,
            }
        return out

    sim_values = app.loop.submit(read, wait=True)
    assert isinstance(sim_values, dict)
    problems = []
    if app.gui.scene.value != app.scene_path.stem:
        problems.append(f"scene dropdown {app.gui.scene.value!r}, scene {app.scene_path.stem!r}")
    for name, values in sim_values.items():
        if name in app.gui.enabled and bool(app.gui.enabled[name].value) != values["enabled"]:
            problems.append(f"{name}.enabled: GUI {app.gui.enabled[name].value}, sim {values}")
        if name in app.gui.weight:
            shown = float(app.gui.weight[name].value)
            w = values["weight"]
            used = math.log10(w) if w > 0 and math.isfinite(w) else lo
            if not (abs(shown - used) < 1e-6 or abs(shown - float(np.clip(used, lo, hi))) < 1e-6):
                problems.append(f"{name}.weight: GUI log10 {shown}, sim weight {w}")
        for (n, f), h in app.gui.params.items():
            if n != name:
                continue
            shown, used = h.value, values[f]
            if isinstance(shown, tuple):
                ok = np.allclose(np.array(shown, dtype=float), used, atol=1e-9)
            elif isinstance(shown, float):
                clipped = float(np.clip(used, float(h.min), float(h.max)))
                ok = abs(shown - used) < 1e-9 or abs(shown - clipped) < 1e-9
            else:
                ok = shown == used
            if not ok:
                problems.append(f"{name}.{f}: GUI {shown!r}, sim {used!r}")
    for name, gizmo in app.view("targets").handles.items():
        site = app.view("targets").sites[name]
        values = sim_values.get(name)
        pos = np.array(gizmo.position, dtype=float)
        if not np.all(np.isfinite(pos)):
            problems.append(f"gizmo {site} at {pos.tolist()} (not finite)")
        elif values is not None and values["enabled"] and values["target"] is not None:
            if not np.allclose(pos, values["target"], atol=1e-4):
                problems.append(f"gizmo {site} at {pos.tolist()}, target {values['target']}")
    return problems


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The soak; returns the figures (and prints progress)."""
    bad_kinds = tuple(k for k in BAD_KINDS if k not in set(args.skip_bad))
    cfg = PlaygroundConfig(
        port=free_port(),
        scene=args.scene,
        rerun="off" if args.no_rerun else "embedded",
        rerun_grpc_port=None,  # free ports
        rerun_web_port=None,
    )
    stop_clients, stop_rest = threading.Event(), threading.Event()
    samples: list[Sample] = []
    with instrumented() as (logs, tee, crashed), ExitStack() as stack:
        app = Playground(cfg)
        app.start()
        stack.callback(app.stop)
        rerun_pid = app.recorder.server_pid if app.recorder is not None else None
        print(f"[soak] playground at {app.url}, Rerun server pid {rerun_pid}", flush=True)
        browsers: Browsers | None = None
        if args.browsers > 0:
            browsers = Browsers(app.url, args.browsers, stop_rest)
            browsers.start()
            stack.callback(lambda: browsers.join(60.0))
            stack.callback(stop_rest.set)
            browsers.ready.wait(180.0)
            if browsers.error:
                raise RuntimeError(f"the browser did not come up:\n{browsers.error}")
            print(f"[soak] {args.browsers} page(s) drawn after {browsers.drawn_after_s:.1f} s")
        stack.callback(stop_rest.set)
        shared = Shared(
            app=app,
            stats=Stats(),
            logs=logs,
            stop=stop_clients,
            scenes=same_robot_scenes(args.scene),
            msg_fraction=args.msg_fraction if args.browsers > 0 else 0.0,
            bad_kinds=bad_kinds,
            action_weights={**ACTIONS, **dict(args.action_weights)},
        )
        instrument_set_attractor(shared)
        monitor = Monitor(app, stop_rest)
        monitor.start()
        clients = [Client(i, args.seed + 1000 * i, shared) for i in range(args.clients)]
        me = psutil.Process()
        load0 = os.getloadavg()

        def cpu_now() -> tuple[float, float, float, float, float]:
            children = browser_processes({rerun_pid} if rerun_pid else set())
            rerun_procs = [psutil.Process(rerun_pid)] if rerun_pid and rss_mb(rerun_pid) else []
            t = psutil.cpu_times()
            busy = sum(t) - t.idle - getattr(t, "iowait", 0.0)
            return (
                time.perf_counter(),
                cpu_seconds([me]),
                cpu_seconds(rerun_procs),
                cpu_seconds(children),
                busy,
            )

        def sample(t0: float, cpu0: tuple[float, ...]) -> tuple[float, ...]:
            snap = app.loop.snapshot()
            rtf, fraction = monitor.take()
            cpu1 = cpu_now()
            dw = max(1e-6, cpu1[0] - cpu0[0])
            own, rr, br, busy = ((cpu1[i] - cpu0[i]) / dw for i in range(1, 5))
            st = shared.stats.counts
            children = browser_processes({rerun_pid} if rerun_pid else set())
            brss = [rss_mb(p.pid) for p in children]
            status = "ok" if snap.status.ok else ("fell" if snap.status.fell else "diverged")
            samples.append(
                Sample(
                    wall=time.perf_counter() - t0,
                    sim_time=snap.sim_time,
                    rtf=rtf,
                    rtf_loop=snap.realtime_factor,
                    run_fraction=fraction,
                    tick_us=snap.tick_us,
                    step_us=snap.step_us,
                    rss_mb=rss_mb() or 0.0,
                    rerun_rss_mb=rss_mb(rerun_pid) if rerun_pid else None,
                    browser_rss_mb=sum(r for r in brss if r) if children else None,
                    cpu_self=own,
                    cpu_rerun=rr,
                    cpu_browser=br,
                    cpu_others=max(0.0, busy - own - rr - br),
                    load1=os.getloadavg()[0],
                    actions=sum(shared.stats.actions.values()),
                    refused=logs.total_refusals,
                    exceptions=exception_total(app, shared, tee, crashed),
                    loop_exceptions=app.loop.exceptions,
                    falls=monitor.falls,
                    diverged=monitor.diverged,
                    resets=st["resets"],
                    scene_switches=st["scene_switches"],
                    ws_clients=len(app.server.get_clients()) if app.server else 0,
                    fps=browsers.fps if browsers is not None else None,
                    status=("paused " if snap.paused else "") + status,
                )
            )
            return cpu1

        t0 = time.perf_counter()
        cpu = cpu_now()
        monitor.take()
        sample(t0, cpu)
        for c in clients:
            c.start()
        print(f"[soak] {args.clients} clients started; running {args.minutes} min", flush=True)
        duration = 60.0 * args.minutes
        interrupted = False
        try:
            while (elapsed := time.perf_counter() - t0) < duration:
                time.sleep(max(0.0, SAMPLE_PERIOD_S * len(samples) - elapsed))
                cpu = sample(t0, cpu)
                s = samples[-1]
                if len(samples) % int(ROW_PERIOD_S / SAMPLE_PERIOD_S) == 1:
                    print(
                        f"[soak] t={s.wall:5.0f} s rtf={fmt(s.rtf)} rss={s.rss_mb:.0f} MB "
                        f"rerun={fmt(s.rerun_rss_mb, 0)} MB actions={s.actions} "
                        f"exc={s.exceptions} refused={s.refused} falls={s.falls}",
                        flush=True,
                    )
        except KeyboardInterrupt:
            interrupted = True
        stop_clients.set()
        for c in clients:
            c.join(10.0)
        wall = time.perf_counter() - t0
        # Quiet: let the render thread show the last reset, then compare GUI and simulation.
        deadline = time.monotonic() + 10.0
        while app._last_resets != app.loop.snapshot().resets and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        mismatches = gui_mismatches(app)
        stop_rest.set()
        monitor.join(2.0)
        final_snap = app.loop.snapshot()
        if browsers is not None:
            browsers.join(60.0)
        exceptions_before_stop = exception_total(app, shared, tee, crashed)
        stack.close()  # app.stop(): the loop, the render thread, the recorder, the server
        rerun_left = bool(rerun_pid and rss_mb(rerun_pid) is not None)
        load1 = os.getloadavg()
        figures = summarize(args, samples, shared, logs, tee, crashed, app, monitor)
        figures.update(
            {
                "interrupted": interrupted,
                "wall_s": round(wall, 1),
                "exceptions_during_shutdown": exception_total(app, shared, tee, crashed)
                - exceptions_before_stop,
                "gui_mismatches_at_end": mismatches,
                "final_status": final_snap.status.message or "ok",
                "rerun_server_left_running": rerun_left,
                "loadavg": [round(x, 2) for x in (*load0, *load1)],
                "browser": None
                if browsers is None
                else {
                    "pages": args.browsers,
                    "drawn_after_s": round(browsers.drawn_after_s or 0.0, 1),
                    "page_errors": len(browsers.page_errors),
                    "page_error_samples": browsers.page_errors[:5],
                    "console_errors": sum(browsers.console_errors.values()),
                    "console_error_top": browsers.console_errors.most_common(5),
                    "crashes": browsers.crashes,
                    "final_screenshot": browsers.final,
                    "thread_error": browsers.error,
                },
            }
        )
    figures["_samples"] = samples
    figures["_tracebacks"] = tracebacks(shared, logs, tee, crashed)
    return figures


def fmt(x: float | None, digits: int = 3) -> str:
    """A number for the table ("-" for none)."""
    return "   -" if x is None else f"{x:.{digits}f}"


def summarize(
    args: argparse.Namespace,
    samples: list[Sample],
    sh: Shared,
    logs: LogCounter,
    tee: StderrTee,
    crashed: list[str],
    app: Playground,
    monitor: Monitor,
) -> dict[str, Any]:
    """The figures of the run (the brief's keys first)."""
    warm = next((s for s in samples if s.wall >= WARMUP_S), samples[-1])
    first, last = samples[0], samples[-1]
    rtf = np.array([s.rtf for s in samples if s.rtf is not None])
    rtf_loop = np.array([s.rtf_loop for s in samples[1:]])
    after = [s for s in samples if s.wall >= WARMUP_S]

    def slope(values: list[float | None]) -> float | None:
        pts = [(s.wall, v) for s, v in zip(after, values, strict=True) if v is not None]
        if len(pts) < 3:
            return None
        x, y = np.array(pts).T
        return round(float(np.polyfit(x / 60.0, y, 1)[0]), 2)

    def growth(end: float | None, start: float | None) -> float | None:
        return None if end is None or start is None else round(end - start, 1)

    st = sh.stats
    bad: dict[str, dict[str, int]] = {}
    for (kind, outcome), n in sorted(st.bad.items()):
        bad.setdefault(kind, {})[outcome] = n
    async_sent = sum(st.bad[(k, "sent")] for k in ASYNC_BAD)
    return {
        "minutes": args.minutes,
        "actions": sum(st.actions.values()),
        "exceptions": exception_total(app, sh, tee, crashed),
        "rss_start_mb": round(first.rss_mb, 1),
        "rss_warm_mb": round(warm.rss_mb, 1),
        "rss_end_mb": round(last.rss_mb, 1),
        "rss_growth_mb": growth(last.rss_mb, warm.rss_mb),
        "rss_slope_mb_per_min": slope([s.rss_mb for s in after]),
        "rerun_rss_start_mb": first.rerun_rss_mb and round(first.rerun_rss_mb, 1),
        "rerun_rss_warm_mb": warm.rerun_rss_mb and round(warm.rerun_rss_mb, 1),
        "rerun_rss_end_mb": last.rerun_rss_mb and round(last.rerun_rss_mb, 1),
        "rerun_rss_growth_mb": growth(last.rerun_rss_mb, warm.rerun_rss_mb),
        "rerun_rss_slope_mb_per_min": slope([s.rerun_rss_mb for s in after]),
        "browser_rss_warm_mb": warm.browser_rss_mb and round(warm.browser_rss_mb, 1),
        "browser_rss_end_mb": last.browser_rss_mb and round(last.browser_rss_mb, 1),
        "browser_rss_growth_mb": growth(last.browser_rss_mb, warm.browser_rss_mb),
        "rtf_mean": round(float(rtf.mean()), 3) if len(rtf) else None,
        "rtf_min": round(float(rtf.min()), 3) if len(rtf) else None,
        "rtf_p10": round(float(np.percentile(rtf, 10)), 3) if len(rtf) else None,
        "rtf_loop_mean": round(float(rtf_loop.mean()), 3) if len(rtf_loop) else None,
        "rtf_loop_p10": round(float(np.percentile(rtf_loop, 10)), 3) if len(rtf_loop) else None,
        "run_fraction_mean": round(float(np.mean([s.run_fraction for s in samples[1:]])), 3),
        "tick_us_median": round(float(np.median([s.tick_us for s in samples[1:]])), 1),
        "step_us_median": round(float(np.median([s.step_us for s in samples[1:]])), 1),
        "falls": monitor.falls,
        "diverged": monitor.diverged,
        "resets": st.counts["resets"],
        "fall_resets": st.counts["fall_resets"],
        "scene_switches": st.counts["scene_switches"],
        "loop_resets": monitor.loop_resets,
        "refused_values": logs.total_refusals,
        "refused_by_title": dict(logs.refusals.most_common()),
        "refused_by_thread": dict(logs.refusals_by_kind),
        "bad_values": bad,
        "bad_values_sent": st.actions["bad"],
        "bad_async_sent": async_sent,
        "exceptions_breakdown": {
            "loop_exceptions": app.loop.exceptions,
            "loop_error_records": logs.errors_in("wbmc-sim"),
            "client_exceptions": st.counts["client_exceptions"],
            "error_records_other_threads": logs.errors_not_in("wbmc-sim"),
            "error_records_by_thread": dict(logs.errors_by_thread),
            "printed_tracebacks": tee.tracebacks,
            "crashed_threads": len(crashed),
        },
        "dropped_updates": st.counts["dropped_updates"],
        "callbacks_from_app_writes": st.counts["callbacks_from_app_writes"],
        "stuck_pause_recoveries": st.counts["stuck_pause_recoveries"],
        "gui_messages": st.counts["gui_messages"],
        "actions_by_kind": dict(st.actions.most_common()),
        "warnings": dict(logs.warnings.most_common(8)),
        "notes": {k: f"{n}x, e.g. {st.examples[k]}" for k, n in st.notes.most_common()},
        "cpu_cores_mean": {
            k: round(float(np.mean([getattr(s, k) for s in samples[1:]])), 2)
            for k in ("cpu_self", "cpu_rerun", "cpu_browser", "cpu_others")
        },
        "fps_mean": round(float(np.mean(f)), 1)
        if (f := [s.fps for s in samples if s.fps is not None])
        else None,
        "cpus": os.cpu_count() or 0,
        "clients": args.clients,
        "browsers": args.browsers,
        "rerun": not args.no_rerun,
        "seed": args.seed,
        "skipped_bad_kinds": list(args.skip_bad),
        "action_weights": {**ACTIONS, **dict(args.action_weights)},
    }


def tracebacks(sh: Shared, logs: LogCounter, tee: StderrTee, crashed: list[str]) -> list[str]:
    """One text per distinct exception (first occurrence), with its count."""
    seen: Counter[str] = Counter()
    first: dict[str, str] = {}
    texts = [t for t in sh.stats.client_errors] + [f"[{th}] {t}" for th, t in logs.errors]
    texts += [f"[crashed thread] {c}" for c in crashed]
    for text in texts:
        key = text.splitlines()[0][:160]
        seen[key] += 1
        first.setdefault(key, text)
    out = [f"({seen[k]}x) {first[k]}" for k in seen]
    if tee.tracebacks:
        out.append(
            f"{tee.tracebacks} traceback(s) printed to stderr; its last lines:\n"
            + "\n".join(tee.tail[-40:])
        )
    return out


def table(samples: list[Sample]) -> str:
    """One row per :data:`ROW_PERIOD_S` (RTF: mean and min of the 5 s values in the row)."""
    head = (
        f"{'t [s]':>6} {'sim t':>6} {'RTF':>6} {'min':>6} {'loop':>6} {'run':>5} {'tick':>5} "
        f"{'step':>5} {'RSS':>6} {'rerun':>6} {'brows':>6} {'cpu':>4} {'rr':>4} {'br':>4} "
        f"{'oth':>4} {'load':>5} {'acts':>6} {'refus':>5} {'exc':>4} {'falls':>5} "
        f"{'reset':>5} {'scene':>5} {'fps':>5} status"
    )
    units = (
        f"{'':>6} {'[s]':>6} {'':>6} {'':>6} {'':>6} {'':>5} {'[us]':>5} {'[us]':>5} "
        f"{'[MB]':>6} {'[MB]':>6} {'[MB]':>6} {'[cores]':>19}"
    )
    rows = [head, units]
    groups: dict[int, list[Sample]] = {}
    for s in samples:
        k = round(s.wall / SAMPLE_PERIOD_S)  # the sample's index (its time drifts a little)
        groups.setdefault(math.ceil(k * SAMPLE_PERIOD_S / ROW_PERIOD_S), []).append(s)
    for _, group in sorted(groups.items()):
        s = group[-1]
        rtfs = [g.rtf for g in group if g.rtf is not None]

        def mean(name: str, group: list[Sample] = group) -> float:
            return float(np.mean([getattr(g, name) for g in group]))

        rows.append(
            f"{s.wall:6.0f} {s.sim_time:6.1f} {fmt(float(np.mean(rtfs)) if rtfs else None):>6} "
            f"{fmt(min(rtfs) if rtfs else None):>6} {mean('rtf_loop'):6.3f} "
            f"{mean('run_fraction'):5.2f} {s.tick_us:5.0f} {s.step_us:5.0f} {s.rss_mb:6.0f} "
            f"{fmt(s.rerun_rss_mb, 0):>6} {fmt(s.browser_rss_mb, 0):>6} "
            f"{mean('cpu_self'):4.2f} {mean('cpu_rerun'):4.2f} {mean('cpu_browser'):4.2f} "
            f"{mean('cpu_others'):4.2f} {s.load1:5.2f} {s.actions:6d} {s.refused:5d} "
            f"{s.exceptions:4d} {s.falls:5d} {s.resets:5d} {s.scene_switches:5d} "
            f"{fmt(s.fps, 1):>5} {s.status}"
        )
    return "\n".join(rows)


def report(fig: dict[str, Any]) -> None:
    """The table, the summary and the tracebacks, on stdout."""
    samples: list[Sample] = fig.pop("_samples")
    texts: list[str] = fig.pop("_tracebacks")
    print("\nover time (RTF: sim s per wall s while running; loop: the loop's 2 s window;")
    print("run: fraction of time running; cpu/rr/br/oth: cores used by this process, the")
    print("Rerun server, the browser, everything else on the machine)")
    print(table(samples))
    print("\nsummary")
    for k, v in fig.items():
        if isinstance(v, dict | list) and v:
            print(f"  {k}:")
            items = v.items() if isinstance(v, dict) else enumerate(v)
            for kk, vv in items:
                print(f"      {kk}: {vv}")
        else:
            print(f"  {k}: {v}")
    goals = [
        ("exceptions == 0", fig["exceptions"] == 0),
        ("rss growth < 50 MB", (fig["rss_growth_mb"] or 0.0) < 50.0),
    ]
    print("\ngoals: " + ", ".join(f"{g}: {'met' if ok else 'NOT met'}" for g, ok in goals))
    if texts:
        print(f"\nexceptions ({len(texts)} distinct):")
        for text in texts:
            print("-" * 100)
            print(text.rstrip())
    fig["_samples_table"] = [asdict(s) for s in samples]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--clients", type=int, default=3)
    parser.add_argument("--browsers", type=int, default=1, help="Chromium pages (0: none)")
    parser.add_argument("--no-rerun", action="store_true", help="rerun='off'")
    parser.add_argument("--scene", default="stand")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--msg-fraction",
        type=float,
        default=0.3,
        help="share of GUI changes sent as a connected browser's GuiUpdateMessage",
    )
    parser.add_argument(
        "--skip-bad",
        type=lambda s: [k for k in s.split(",") if k],
        default=[],
        help=f"comma-separated bad-value kinds not to send, of: {', '.join(BAD_KINDS)}",
    )
    parser.add_argument(
        "--action-weights",
        type=lambda s: [(k, float(v)) for k, v in (kv.split("=") for kv in s.split(",") if kv)],
        default=[],
        help=f"override action weights, e.g. push=0,bad=2 (of: {', '.join(ACTIONS)})",
    )
    parser.add_argument("--samples-json", type=Path, help="also write every 5 s sample here")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    unknown = set(args.skip_bad) - set(BAD_KINDS)
    if unknown:
        parser.error(f"unknown bad-value kinds: {sorted(unknown)}")
    unknown = {k for k, _ in args.action_weights} - set(ACTIONS)
    if unknown:
        parser.error(f"unknown actions: {sorted(unknown)}")

    fig = run(args)
    report(fig)
    rows = fig.pop("_samples_table")
    if args.samples_json is not None:
        args.samples_json.write_text(json.dumps(rows))
    if args.json:
        print(json.dumps(fig, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
