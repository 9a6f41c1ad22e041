"""The simulated users: client threads acting on the shared GUI handles (ordinary actions,
drags, pushes, scene switches, resets and deliberately bad values), and what they share."""

from __future__ import annotations

import asyncio
import math
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from wbmc.app.playground import PUSH_DIRECTIONS, Playground
from wbmc.app.viser_internals import gui_input_handles, handle_uuid

from wbmc.scene import list_scenes

from .counters import Stats
from .instrument import LogCounter
from .settings import ACTION_RATE_HZ, ASYNC_BAD, BIG_ACTION_S, INF, NAN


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
    for handle in list(gui_input_handles(app.server.gui).values()):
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
            msg = _messages.GuiUpdateMessage(handle_uuid(handle), {"value": payload})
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
