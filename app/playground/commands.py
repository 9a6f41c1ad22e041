"""Validated commands: what a user can ask of the simulation, checked before it is queued.

Every command validates its input (finite, in the range the GUI offers, a known name), then
submits a request to the loop thread and returns at once: it never waits for the loop. A
refused value or a request that fails in the loop becomes a notice (:class:`Notices`).
"""

from __future__ import annotations

import logging
import math
import queue
import threading
from collections import deque
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from wbmc.attractors import Param
from wbmc.loop import SPEED_RANGE, SimLoop
from wbmc.push import TORSO_BODY, push_body
from wbmc.scene import (
    Scene,
    SceneError,
    list_scenes,
    load_scene,
    parse_scene_text,
    resolve_scene,
    scene_text,
    simulation_from_scene,
)
from wbmc.sim import PUSH_MAX_DURATION_S, PUSH_MAX_FORCE_N, Simulation

log = logging.getLogger(__name__)

PUSH_DIRECTIONS = {  # label -> angle from +x (front) toward +y (left) [deg]
    "front": 0,
    "front-left": 45,
    "left": 90,
    "back-left": 135,
    "back": 180,
    "back-right": 225,
    "right": 270,
    "front-right": 315,
}
PUSH_BODY = TORSO_BODY
PUSH_FORCE_RANGE_N = (0.0, PUSH_MAX_FORCE_N)
PUSH_DURATION_RANGE_S = (0.0, PUSH_MAX_DURATION_S)  # open at 0
TARGET_RADIUS_M = 3.0  # a target must lie this close to the robot's start
TARGET_CENTRE = np.array([0.0, 0.0, 0.5])
SCENE_FILE_MAX_BYTES = 64 * 1024  # an uploaded scene file larger than this is refused


def finite(value: Any) -> bool:
    try:
        return bool(np.all(np.isfinite(np.asarray(value, dtype=float))))
    except (TypeError, ValueError):
        return False


def in_range(value: Any, lo: float, hi: float) -> str | None:
    """None if ``lo <= value <= hi`` (finite), else what is wrong."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "must be a number"
    return None if math.isfinite(v) and lo <= v <= hi else f"must be in [{lo:g}, {hi:g}]"


def gui_problem(p: Param, raw: Any) -> str | None:
    """Whether a raw GUI value of parameter ``p`` is one the GUI offers (None: it is)."""
    if p.kind == "choice":
        return None if isinstance(raw, str) and raw in p.choices else f"must be one of {p.choices}"
    if p.kind == "bool":
        return None if isinstance(raw, (bool, np.bool_)) else "must be true or false"
    rng = p.gui_range
    if p.kind == "vector":
        try:
            arr = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            return "must be 3 finite numbers"
        if arr.shape != (3,) or not finite(arr):
            return "each component must be finite"
        if rng is not None and not np.all((arr >= rng[0]) & (arr <= rng[1])):
            return f"each component must be within [{rng[0]:g}, {rng[1]:g}] {p.unit}".rstrip()
        return p.check(arr)
    if not finite(raw) or isinstance(raw, (bool, np.bool_, str)):
        return "must be a finite number"
    if p.log and rng is not None:
        return in_range(raw, math.log10(rng[0]), math.log10(rng[1]))
    if rng is not None:
        return in_range(raw, *rng)
    return p.check(float(raw))


def from_gui(p: Param, raw: Any) -> Any:
    """The parameter's value for a (checked) GUI value: ``10 ** x`` on a log slider."""
    if p.kind == "vector":
        return np.asarray(raw, dtype=float)
    if p.kind == "choice":
        return str(raw)
    if p.kind == "bool":
        return bool(raw)
    return 10.0 ** float(raw) if p.log else float(raw)


def to_gui(p: Param, value: Any) -> Any:
    """The GUI value showing a parameter value (log10 for a log slider, clipped to its range)."""
    if p.kind == "vector":
        return tuple(float(x) for x in value)
    if p.kind in ("choice", "bool"):
        return value
    rng = p.gui_range
    if p.log and rng is not None:
        lo, hi = math.log10(rng[0]), math.log10(rng[1])
        return float(np.clip(math.log10(value), lo, hi)) if value > 0 else lo
    if rng is not None:
        return float(np.clip(value, *rng))
    return float(value)


class Notices:
    """Messages for the user: recorded at once (``recent``), delivered to the browsers by the
    render thread (:meth:`take`), so no thread but the UI's calls viser for them."""

    def __init__(self, maxlen: int = 20) -> None:
        self.recent: deque[str] = deque(maxlen=maxlen)
        self._pending: queue.SimpleQueue[tuple[str, str]] = queue.SimpleQueue()

    def add(self, title: str, body: str) -> None:
        self.recent.append(f"{title}: {body}")
        self._pending.put((title, body))
        log.info("%s: %s", title, body)

    def __len__(self) -> int:
        return len(self.recent)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self.recent))

    def take(self) -> list[tuple[str, str]]:
        out = []
        while True:
            try:
                out.append(self._pending.get_nowait())
            except queue.Empty:
                return out


class Commands:
    """The playground's commands (any thread; each returns whether it was accepted).

    Args:
        loop: the simulation loop the requests go to.
        notices: where refusals go.
        scene_path: the scene running now.
        scenes_dir: the scene dropdown's folder: the only scenes a client may load.
    """

    def __init__(self, loop: SimLoop, notices: Notices, scene_path: Path, scenes_dir: Path) -> None:
        self.loop = loop
        self.notices = notices
        self.scenes_dir = scenes_dir
        self._lock = threading.Lock()
        self._scene_path = scene_path
        self._uploaded: dict[str, Scene] = {}  # scenes loaded from the page, by name
        # files for a browser to download: (client, file name, content), sent by the render
        # thread (the loop thread writes them; no thread but the UI's calls viser)
        self.downloads: queue.SimpleQueue[tuple[Any, str, bytes]] = queue.SimpleQueue()

    @property
    def scene_path(self) -> Path:
        with self._lock:
            return self._scene_path

    def scene_names(self) -> list[str]:
        """The scene dropdown: the scene folder's files, then the scenes loaded from the page."""
        with self._lock:
            uploaded = [n for n in self._uploaded if n not in self._file_names()]
        return self._file_names() + uploaded

    def _file_names(self) -> list[str]:
        return [p.stem for p in list_scenes(self.scenes_dir)]

    def notify(self, title: str, body: str) -> None:
        self.notices.add(title, body)

    def submit(self, fn: Callable[[Simulation], object], what: str) -> None:
        """Queue a change for the loop; a failure there becomes a notice (queued, not sent from
        the loop thread)."""
        notices = self.notices

        def guarded(sim: Simulation) -> object:
            try:
                return fn(sim)
            except Exception as exc:
                notices.add(f"{what} refused", str(exc))
                raise

        self.loop.submit(guarded)

    # --- attractor parameters -----------------------------------------------------------
    def set_attractor(self, name: str, field: str, value: Any, *, check=None) -> bool:
        """Validate (``check(value)`` -> problem or None), then queue ``attractor.field = value``
        for the next control tick; the attractor's own :meth:`validate` runs in the loop and
        restores the old value if the new one is out of its declared range."""
        if check is not None:
            problem = check(value)
            if problem:
                self.notify("Value refused", f"{name}.{field}: {problem}, got {value!r}")
                return False

        def apply(sim: Simulation) -> None:
            attractor = sim.attractor(name)
            old = getattr(attractor, field)
            setattr(attractor, field, value)
            try:
                attractor.validate()
            except ValueError:
                setattr(attractor, field, old)
                raise

        self.submit(apply, f"{name}.{field}")
        return True

    # --- pushes -------------------------------------------------------------------------
    def push(self, direction_deg: float, magnitude_n: float, duration_s: float) -> bool:
        """Push the torso horizontally, ``direction_deg`` from the front (+x) toward the left."""
        if not finite(direction_deg):
            self.notify("Push refused", "the direction must be finite")
            return False
        a = math.radians(direction_deg)
        return self.push_body(
            PUSH_BODY, np.array([math.cos(a), math.sin(a), 0.0]), magnitude_n, duration_s
        )

    def push_body(
        self, body: str, direction: np.ndarray, magnitude_n: float, duration_s: float
    ) -> bool:
        """Push ``body`` (at its CoM) along ``direction`` (world) with ``magnitude_n`` [N]."""
        d = np.asarray(direction, dtype=float).reshape(3)
        if not (finite(d) and finite(magnitude_n) and finite(duration_s)):
            self.notify("Push refused", "direction, magnitude and duration must be finite")
            return False
        f_lo, f_hi = PUSH_FORCE_RANGE_N
        d_lo, d_hi = PUSH_DURATION_RANGE_S
        if not (d_lo < duration_s <= d_hi and f_lo <= magnitude_n <= f_hi):
            self.notify(
                "Push refused",
                f"duration in ({d_lo:g}, {d_hi:g}] s and magnitude in [{f_lo:g}, {f_hi:g}] N",
            )
            return False
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            self.notify("Push refused", "the direction must not be zero")
            return False
        force = magnitude_n * d / norm

        def apply(sim: Simulation) -> None:  # the torso buttons: where this robot is pushed
            sim.add_push(push_body(sim) if body == PUSH_BODY else body, force, duration_s)

        self.submit(apply, f"push {body}")
        return True

    # --- end-effector targets -----------------------------------------------------------
    def target_problem(self, position: Any) -> str | None:
        pos = np.asarray(position, dtype=float) if finite(position) else None
        if pos is None or pos.shape != (3,):
            return "target must be 3 finite numbers"
        if np.linalg.norm(pos - TARGET_CENTRE) > TARGET_RADIUS_M:
            return f"target must lie within {TARGET_RADIUS_M:g} m of the robot"
        return None

    def set_target(self, attractor: str, position: Any) -> bool:
        """Move an end effector's target and switch it on."""
        problem = self.target_problem(position)
        if problem is not None:
            self.notify("Target refused", f"{attractor}: {problem}")
            return False
        pos = np.asarray(position, dtype=float).copy()

        def apply(sim: Simulation) -> None:
            ee = sim.attractor(attractor)
            ee.target = pos
            ee.enabled = True

        self.submit(apply, f"{attractor} target")
        return True

    def release_target(self, attractor: str) -> None:
        self.submit(lambda sim: setattr(sim.attractor(attractor), "enabled", False), "release")

    # --- simulation ---------------------------------------------------------------------
    def load_scene(self, name: str) -> bool:
        """Switch to a scene of the dropdown (by name); any other name is refused."""
        if not isinstance(name, str) or name not in self.scene_names():
            self.notify("Scene refused", f"{name!r} is not one of {self.scene_names()}")
            return False
        with self._lock:
            uploaded = self._uploaded.get(name) if name not in self._file_names() else None
        try:
            if uploaded is not None:
                path, sim = Path(f"{name}.toml"), simulation_from_scene(uploaded)
            else:
                path = resolve_scene(name, self.scenes_dir)
                sim = simulation_from_scene(load_scene(path))
        except (SceneError, FileNotFoundError, ValueError) as exc:
            self.notify("Scene refused", str(exc))
            return False
        with self._lock:
            self._scene_path = path
        self.loop.replace_simulation(sim)
        return True

    def load_scene_file(self, file_name: str, content: bytes) -> bool:
        """A scene file sent from the page: validated like any scene (a bad one gets the
        loader's message, and the running scene goes on), then run and offered in the
        dropdown under its ``name``."""
        source = f"uploaded file {file_name!r}"
        if len(content) > SCENE_FILE_MAX_BYTES:
            self.notify(
                "Scene file refused",
                f"{source}: {len(content)} bytes; a scene file must be at most "
                f"{SCENE_FILE_MAX_BYTES} bytes",
            )
            return False
        try:
            text = content.decode("utf-8")
            scene = parse_scene_text(text, source)
            sim = simulation_from_scene(scene)
        except UnicodeDecodeError as exc:
            self.notify("Scene file refused", f"{source}: not UTF-8 text ({exc.reason})")
            return False
        except (SceneError, ValueError) as exc:
            self.notify("Scene file refused", str(exc))
            return False
        name = scene.name
        if name in self._file_names():  # never shadow a file of the folder
            name = f"{name} (uploaded)"
        with self._lock:
            self._uploaded[name] = scene
            self._scene_path = Path(f"{name}.toml")
        self.loop.replace_simulation(sim)
        return True

    def save_scene(self, client: Any) -> None:
        """Queue a scene file of the running simulation (its weights, parameters and targets)
        for ``client`` to download (written in the loop thread, sent by the render thread)."""
        stem = self.scene_path.stem
        downloads = self.downloads

        def write(sim: Simulation) -> None:
            name = f"{stem}_saved"
            text = scene_text(
                sim, name=name, description=f"saved from the playground (scene {stem})"
            )
            downloads.put((client, f"{name}.toml", text.encode("utf-8")))

        self.submit(write, "save as scene")

    def set_speed(self, speed: Any) -> bool:
        """Slow motion: sim time per wall time, in :data:`~wbmc.loop.SPEED_RANGE`."""
        problem = in_range(speed, *SPEED_RANGE)
        if problem is not None:
            self.notify("Speed refused", f"speed: {problem}, got {speed!r}")
            return False
        self.loop.set_speed(float(speed))
        return True
