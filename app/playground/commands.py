"""Validated commands: what a user can ask of the simulation, checked before it is queued.

Every command validates its input (finite, in the range the GUI offers, a known name), then
submits a request to the loop thread and returns at once: it never waits for the loop. A
refused value or a request that fails in the loop becomes a notice (:class:`Notices`).

The scene dropdown (:class:`SceneList`): the scene folder's files, the user's own file given
on the command line (``--scene FILE``, wherever it is), and the last 20 scenes loaded from the
page, each marked ``(uploaded)`` under a name of the safe characters
(:func:`~wbmc.app.playground.uploads.safe_name`). An uploaded scene may name only the models the
server offers (:class:`~wbmc.scene.ModelPolicy`).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import queue
import threading
from collections import OrderedDict, deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from wbmc.app.playground.uploads import MAX_UPLOADED_SCENES, UPLOAD_MAX_BYTES, safe_name

from wbmc.attractors import Param, attractor_class
from wbmc.loop import SPEED_RANGE, Robots, SimLoop, Ticket
from wbmc.push import push_body
from wbmc.scene import (
    ModelPolicy,
    Scene,
    SceneError,
    list_scenes,
    load_scene,
    parse_scene_text,
    resolve_scene,
    scene_text,
    simulation_from_scene,
    too_large,
)
from wbmc.scene.events.push import PUSH_DURATION
from wbmc.sim import PUSH_MAX_DURATION_S, PUSH_MAX_FORCE_N, Simulation
from wbmc.validation import (
    FieldPath,
    Number,
    Rule,
    ValidationError,
    Vector,
    choices,
    real,
    show,
)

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
PUSH_BODY = ""  # the push buttons: wherever the robot is pushed (its model's wbmc:push_body)
PUSH_FORCE_RANGE_N = (0.0, PUSH_MAX_FORCE_N)
PUSH_DURATION_RANGE_S = (0.0, PUSH_MAX_DURATION_S)  # open at 0
PUSH_FORCE = Number(*PUSH_FORCE_RANGE_N, unit="N")
PUSH_DIRECTION = Number(unit="deg")  # any finite angle
TARGET_RADIUS_M = 3.0  # a target must lie this close to the robot's start
TARGET_CENTRE = np.array([0.0, 0.0, 0.5])
SCENE_FILE_MAX_BYTES = UPLOAD_MAX_BYTES  # an uploaded scene file larger than this is refused
UPLOADED_MARK = " (uploaded)"  # after an uploaded scene's name in the dropdown and status line


def _text(exc: ValidationError) -> str:
    """The engine's message without the caller's field: ``<problem>; allowed: <allowed>`` (a
    vector component's index first: ``[1]: ...``)."""
    return f"{exc.field}: {exc.detail}" if exc.path else exc.detail


def problem(rule: Rule, value: Any) -> str | None:
    """None if ``rule`` allows ``value``, else the engine's text of what is wrong and allowed."""
    try:
        rule.check(value)
    except ValidationError as exc:
        return _text(exc)
    return None


def in_range(value: Any, lo: float, hi: float, unit: str = "") -> str | None:
    """None if ``value`` is a finite number with ``lo <= value <= hi``, else what is wrong:
    ``must be a finite number in [0, 2], got 5.0; allowed: [0, 2]``."""
    return problem(Number(lo, hi, unit=unit), value)


def _pow10(x: float) -> float:
    try:
        return 10.0**x
    except OverflowError:
        return math.inf


def gui_value(p: Param, raw: Any, path: FieldPath = ()) -> Any:
    """The value of parameter ``p`` a raw GUI value stands for (``10 ** raw`` on a log slider),
    checked by the validation engine: first by the parameter's own rule (:attr:`Param.rule`,
    the message the scene loader, :meth:`Attractor.validate` and ``wbmc tune`` give), then by
    what the control offers (the slider's range, when it is narrower).

    Raises:
        ValidationError: naming ``path`` (e.g. ``("probe", "gain")``).
    """
    if p.kind == "number" and p.log and real(raw) is not None:
        raw = _pow10(float(raw))
    value = p.rule.check(raw, path)
    rng = p.gui_range
    if rng is not None and p.kind == "number":
        Number(rng[0], rng[1], unit=p.unit).check(value, path)
    elif rng is not None and p.kind == "vector":
        Vector(len(value), rng[0], rng[1], unit=p.unit).check(value, path)
    return p.kept(value)


def gui_problem(p: Param, raw: Any) -> str | None:
    """Whether a raw GUI value of parameter ``p`` is one the GUI offers (None: it is), else the
    engine's text of what is wrong and allowed (the caller names the field)."""
    try:
        gui_value(p, raw)
    except ValidationError as exc:
        return _text(exc)
    return None


def gui_refusal(name: str, p: Param, raw: Any) -> str | None:
    """None if the GUI offers ``raw`` for attractor ``name``'s parameter ``p``, else the whole
    message: ``mom_j.gain: must be a finite number >= 0, got -1.0; allowed: [0, inf) 1/s``."""
    try:
        gui_value(p, raw, (name, p.name))
    except ValidationError as exc:
        return str(exc)
    return None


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
    render thread (:meth:`take`), so no thread but the UI's calls viser for them. A notice
    made while a browser's change is handled (:meth:`sender`) goes to that browser only (a
    refusal is the sender's business), the others to every browser."""

    def __init__(self, maxlen: int = 20) -> None:
        self.recent: deque[str] = deque(maxlen=maxlen)
        self._pending: queue.SimpleQueue[tuple[str, str, Any]] = queue.SimpleQueue()
        self._tls = threading.local()

    @contextmanager
    def sender(self, client_id: Any) -> Iterator[None]:
        """While inside (this thread), notices go to browser ``client_id`` (None: all)."""
        outer = getattr(self._tls, "client", None)
        self._tls.client = client_id
        try:
            yield
        finally:
            self._tls.client = outer

    @property
    def current_sender(self) -> Any:
        """The browser whose change this thread handles (None: none)."""
        return getattr(self._tls, "client", None)

    def add(self, title: str, body: str, to: Any = ...) -> None:
        """Record and queue a notice for browser ``to`` (default: the current sender's, else
        every browser; None: every browser)."""
        self.recent.append(f"{title}: {body}")
        self._pending.put((title, body, self.current_sender if to is ... else to))
        log.info("%s: %s", title, body)

    def __len__(self) -> int:
        return len(self.recent)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self.recent))

    def take(self) -> list[tuple[str, str, Any]]:
        """The notices queued: (title, body, the browser's client id or None for all)."""
        out = []
        while True:
            try:
                out.append(self._pending.get_nowait())
            except queue.Empty:
                return out


@dataclass(frozen=True)
class SceneEntry:
    """One entry of the scene dropdown.

    Attributes:
        label: the dropdown's text (an uploaded scene's ends in ``(uploaded)``).
        path: the scene's file (an uploaded scene: ``<label>.toml``, no file).
        stem: the saved file's name stem (the safe characters only).
        scene: an uploaded scene, as validated when it came (None: a file).
    """

    label: str
    path: Path
    stem: str
    scene: Scene | None = None


class SceneList:
    """The scene dropdown's entries (not thread-safe: :class:`Commands` locks): the folder's
    files, the command line's own scene file when it lies elsewhere, then the scenes loaded
    from the page, at most ``max_uploaded`` (the oldest dropped, but never the one running)."""

    def __init__(
        self, scenes_dir: Path, start: Path, max_uploaded: int = MAX_UPLOADED_SCENES
    ) -> None:
        self.scenes_dir = scenes_dir
        self.max_uploaded = max_uploaded
        self.own: SceneEntry | None = None  # the user's --scene FILE outside the folder
        self.uploaded: OrderedDict[str, SceneEntry] = OrderedDict()
        files = self._files()
        if start.stem in files and _same_file(files[start.stem].path, start):
            self.current = files[start.stem]
        else:
            label = start.stem if start.stem not in files else f"{start.stem} ({start.name})"
            self.own = SceneEntry(label, start, safe_name(start.stem))
            self.current = self.own

    def _files(self) -> dict[str, SceneEntry]:
        paths = list_scenes(self.scenes_dir)
        return {p.stem: SceneEntry(p.stem, p, safe_name(p.stem)) for p in paths}

    def entries(self) -> dict[str, SceneEntry]:
        out = self._files()
        for entry in (self.own, *self.uploaded.values()):
            if entry is not None and entry.label not in out:
                out[entry.label] = entry
        return out

    def add_upload(self, name: str, scene: Scene) -> SceneEntry:
        """Offer ``scene`` as ``<safe name> (uploaded)`` (replacing one of that name) and
        drop the oldest uploads past ``max_uploaded``."""
        stem = safe_name(name)
        label = stem + UPLOADED_MARK
        entry = SceneEntry(label, Path(f"{label}.toml"), stem, scene)
        self.uploaded.pop(label, None)
        self.uploaded[label] = entry
        while len(self.uploaded) > self.max_uploaded:
            oldest = next(k for k in self.uploaded if self.uploaded[k] is not self.current)
            del self.uploaded[oldest]
        return entry


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False


class Commands:
    """The playground's commands (any thread; each returns whether it was accepted: a bool, or
    the queued request's :class:`~wbmc.loop.Ticket` and None when refused).

    Args:
        loop: the simulation loop the requests go to.
        notices: where refusals go.
        scene_path: the scene running now (the command line's; it is in the dropdown
            wherever it lies).
        scenes_dir: the scene dropdown's folder: with the start scene and the uploaded ones,
            the only scenes a client may load.
        model_dirs: besides the repository's ``assets/``, the folders whose models an
            uploaded scene may name (``--model-dir``).
    """

    def __init__(
        self,
        loop: SimLoop,
        notices: Notices,
        scene_path: Path,
        scenes_dir: Path,
        model_dirs: Sequence[Path] = (),
    ) -> None:
        self.loop = loop
        self.notices = notices
        self.scenes_dir = scenes_dir
        self.models = ModelPolicy.offered(model_dirs)  # what an uploaded scene may name
        self._lock = threading.Lock()
        self._scenes = SceneList(scenes_dir, scene_path)
        # the robot the board edits as its users see it ("a" or "b": the compare view's
        # switch); a change goes to that robot, whatever the loop edits when it serves it
        self.editing: Robots = "a"
        # files for a browser to download: (client, file name, content), sent by the render
        # thread (the loop thread writes them; no thread but the UI's calls viser)
        self.downloads: queue.SimpleQueue[tuple[Any, str, bytes]] = queue.SimpleQueue()

    @property
    def scene_path(self) -> Path:
        """The running scene's file (an uploaded one: ``<name> (uploaded).toml``, no file)."""
        with self._lock:
            return self._scenes.current.path

    @property
    def scene_name(self) -> str:
        """The running scene's entry in the dropdown."""
        with self._lock:
            return self._scenes.current.label

    def scene_names(self) -> list[str]:
        """The scene dropdown: the scene folder's files, the command line's own scene file,
        then the scenes loaded from the page (at most 20, marked ``(uploaded)``)."""
        with self._lock:
            return list(self._scenes.entries())

    def notify(self, title: str, body: str) -> None:
        self.notices.add(title, body)

    def submit(
        self, fn: Callable[[Simulation], object], what: str, robots: Robots = "edited"
    ) -> Ticket:
        """Queue a change for the loop (for the robot the board edits now, :attr:`editing`,
        or ``robots``); a failure there becomes a notice (queued, not sent from the loop
        thread). A change for robot B is dropped if the comparison ends first. Returns the
        request's ticket (:class:`~wbmc.loop.Ticket`: when the loop applied it)."""
        notices, sender = self.notices, self.notices.current_sender  # (the loop tells it)
        if robots == "edited":
            robots = self.editing

        def guarded(sim: Simulation) -> object:
            try:
                return fn(sim)
            except Exception as exc:
                notices.add(f"{what} refused", str(exc), to=sender)
                raise

        ticket: Ticket = self.loop.submit(guarded, robots=robots)
        return ticket

    # --- attractor parameters -----------------------------------------------------------
    def set_attractor(self, name: str, field: str, value: Any, *, check=None) -> Ticket | None:
        """Validate (``check(value)`` -> problem or None, then the field's own rule when the
        latest snapshot knows the attractor), then queue ``attractor.update(field=value)`` for
        the next control tick: the update checks again in the loop and changes nothing if the
        value is refused there. Returns the queued request's ticket, None when refused."""
        if check is not None:
            problem = check(value)
            if problem:
                self.notify("Value refused", f"{name}.{field}: {problem}, got {value!r}")
                return None
        refusal = self._refusal(name, field, value)
        if refusal is not None:
            self.notify("Value refused", refusal)
            return None
        return self.submit(
            lambda sim: sim.attractor(name).update(**{field: value}), f"{name}.{field}"
        )

    def _refusal(self, name: str, field: str, value: Any) -> str | None:
        """The engine's message if the attractor ``name`` (as of the latest snapshot) has no
        parameter ``field`` or its rule refuses ``value``; None when it is allowed or the
        attractor is not known yet (the loop's update decides)."""
        view = self.loop.snapshot().attractor(name)
        try:
            params = {p.name: p for p in attractor_class(view.kind).params()} if view else {}
        except KeyError:
            return None
        if not params:
            return None
        p = params.get(field)
        try:
            if p is None:
                raise ValidationError((name, field), "unknown field", choices(params))
            p.rule.check(value, (name, field))
        except ValidationError as exc:
            return str(exc)
        return None

    # --- pushes -------------------------------------------------------------------------
    def push(self, direction_deg: float, magnitude_n: float, duration_s: float) -> bool:
        """Push the torso horizontally, ``direction_deg`` from the front (+x) toward the left."""
        try:
            a = math.radians(PUSH_DIRECTION.check(direction_deg, ("direction",)))
        except ValidationError as exc:
            self.notify("Push refused", str(exc))
            return False
        return self.push_body(
            PUSH_BODY, np.array([math.cos(a), math.sin(a), 0.0]), magnitude_n, duration_s
        )

    def push_body(
        self, body: str, direction: np.ndarray, magnitude_n: float, duration_s: float
    ) -> bool:
        """Push ``body`` (at its CoM) along ``direction`` (world) with ``magnitude_n`` [N]."""
        try:
            d = np.array(Vector(3).check(direction, ("direction",)))
            magnitude = PUSH_FORCE.check(magnitude_n, ("magnitude",))
            duration = PUSH_DURATION.check(duration_s, ("duration",))
        except ValidationError as exc:
            self.notify("Push refused", str(exc))
            return False
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            self.notify("Push refused", "the direction must not be zero")
            return False
        force = magnitude * d / norm

        def apply(sim: Simulation) -> None:  # the torso buttons: where this robot is pushed
            sim.add_push(push_body(sim) if body == PUSH_BODY else body, force, duration)

        self.submit(apply, f"push {body or 'the robot'}", robots="all")  # A and B alike
        return True

    # --- end-effector targets -----------------------------------------------------------
    def target_problem(self, position: Any) -> str | None:
        try:
            pos = np.array(Vector(3, unit="m").check(position, ("target",)))
        except ValidationError as exc:
            return str(exc)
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

        self.submit(lambda sim: sim.attractor(attractor).update(target=pos, enabled=True),
                    f"{attractor} target")  # fmt: skip
        return True

    def release_target(self, attractor: str) -> None:
        self.submit(lambda sim: sim.attractor(attractor).update(enabled=False), "release")

    # --- simulation ---------------------------------------------------------------------
    def load_scene(self, name: str) -> bool:
        """Switch to a scene of the dropdown (by name); any other name is refused."""
        with self._lock:
            entries = self._scenes.entries()
        entry = entries.get(name) if isinstance(name, str) else None
        if entry is None:
            self.notify("Scene refused", f"{show(name)} is not one of {list(entries)}")
            return False
        try:
            if entry.scene is not None:
                sim = simulation_from_scene(entry.scene)
            else:  # the server's file, or the user's own (any model it names)
                path = resolve_scene(entry.path, self.scenes_dir)
                sim = simulation_from_scene(load_scene(path))
        except (SceneError, FileNotFoundError, ValueError) as exc:
            self.notify("Scene refused", str(exc))
            return False
        with self._lock:
            self._scenes.current = entry
        self.loop.replace_simulation(sim)
        return True

    def refuse_upload(self, file_name: str, what: str) -> None:
        """An upload refused before it was read (:mod:`wbmc.app.playground.uploads`)."""
        self.notify("Scene file refused", f"uploaded file {file_name!r}: {what}")

    def load_scene_file(self, file_name: str, content: bytes) -> bool:
        """A scene file sent from the page: validated like any scene, naming only the models
        the server offers (a bad one gets the loader's message, naming no server path, and the
        running scene goes on), then run and offered in the dropdown as ``<name> (uploaded)``
        (the name in the safe characters; the oldest of 20 uploads dropped)."""
        source = f"uploaded file {safe_name(file_name, 60)!r}"
        if len(content) > SCENE_FILE_MAX_BYTES:
            self.notify(
                "Scene file refused", f"{source}: {too_large(len(content), SCENE_FILE_MAX_BYTES)}"
            )
            return False
        try:
            text = content.decode("utf-8")
            scene = parse_scene_text(text, source, models=self.models)
            scene = dataclasses.replace(scene, name=safe_name(scene.name))
            sim = simulation_from_scene(scene)
        except UnicodeDecodeError as exc:
            self.notify("Scene file refused", f"{source}: not UTF-8 text ({exc.reason})")
            return False
        except (SceneError, ValueError) as exc:
            self.notify("Scene file refused", self.models.redact(str(exc)))
            return False
        with self._lock:
            self._scenes.current = self._scenes.add_upload(scene.name, scene)
        self.loop.replace_simulation(sim)
        return True

    def save_scene(self, client: Any) -> None:
        """Queue a scene file of the running simulation (its weights, parameters and targets)
        for ``client`` to download (written in the loop thread, sent by the render thread),
        named ``<scene>_saved.toml`` in the safe characters."""
        with self._lock:
            stem = self._scenes.current.stem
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
            self.notify("Speed refused", f"speed: {problem}")
            return False
        self.loop.set_speed(float(speed))
        return True
