"""Scene files: one TOML file per experiment, loaded and validated into a :class:`Scene`.

A scene names the starting posture, how long it runs, when the WBMC takes over from the joint
PD and which joints it drives, the attractors' parameters, the end effectors, and timed
events (pushes, target moves, weight changes, switches, holds). Example::

    name = "bent_knees"
    description = "Paper Sec. III: from bent knees to the minimum-effort stance"
    model = "assets/coman/coman.xml"  # optional: any MJCF robot (repository-relative or next
                                      # to the scene file; from a browser: only the models the
                                      # server offers); a fixed base needs no contacts
    contacts = ["l_sole", "r_sole"]   # optional: the supports (a floating base; COMAN's soles
                                      # by default): sites, geoms or bodies of the model
    preset = "Eq. 17 (Sec. III)"  # optional: a preset button's label, <= 40 characters
    keyframe = "bent_knees"       # optional: one of the model's keyframes (none: its qpos0)
    initial_q = { LKneeSag = -0.5 }  # optional: [rad] joints set on top of the keyframe (or
                                     # qpos0), each within its range
    base_height = 0.55            # optional: [m] a floating base's root height, in (0, 10]
    duration = 6.0                # [s] in (0, 3600]
    wbmc_start = 2.0              # [s]; before it the joint PD (+ gravity comp.) holds all joints
    wbmc_joints = "all"           # or a list of joint names; the others stay held by the PD
    effort_limit = 50.0           # optional [N m] > 0: a cap below the model's motor limits
    gc_method = "eq3"             # "eq2" | "eq3" | "kkt"

    [hold]                        # joint PD of the held joints
    kp = 400.0                    # [N m/rad]
    kd = 4.0                      # [N m s/rad]

    [realism]                     # optional, every key off (0) by default (wbmc/realism.py)
    torque_bandwidth_hz = 50.0    # first-order torque tracking [Hz]; also torque_delay_ms,
    seed = 1                      # torque_noise_nm, torque_bias_nm, encoder_resolution_rad,
                                  # velocity_noise_rad_s, imu_orientation_noise_rad,
                                  # imu_velocity_noise, mass_error, com_offset_m, payload_kg

    [attractors.min_eff]          # enabled, weight, then the dataclass's own parameters
    gain = 0.1

    [end_effectors.r_wrist]       # an EndEffector on a site
    enabled = true
    target = [0.40, -0.16, 0.80]  # world [m]

    [[events]]
    type = "push"                 # push | known_force | move_target | set_weight | switch |
                                  # start_wbmc | hold
    t = 3.0
    body = "DWYTorso"
    force = [40.0, 0.0, 0.0]      # world [N], |force| <= 500
    duration = 0.1                # [s] in (0, 5]

The starting posture (:mod:`wbmc.scene.posture`): the keyframe if given (else the model's
``qpos0``), then ``initial_q``'s joints, then ``base_height``; a keyframe and ``initial_q``
together are allowed: ``initial_q`` overrides those joints of the keyframe.

A scene with a ``preset`` label is one of the playground's preset buttons
(:func:`list_presets`).

Which models a scene may name is the loader's explicit trust parameter, ``models``
(:class:`~wbmc.scene.schema.ModelPolicy`): any file for the user's own scenes (the command
line, the server's scene folder; the default), only the models the server offers for a scene
that came from a browser. Scene files are read only if they are regular files of at most
:data:`SCENE_FILE_MAX_BYTES`.

Every error is a :class:`SceneError` naming the file and the dotted field, e.g.
``scenes/x.toml: attractors.min_eff.gain: must be a finite number >= 0, got nan; allowed:
[0, inf)``. This module imports neither viser nor rerun.
"""

from __future__ import annotations

import dataclasses
import os
import re
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from wbmc.attractors import Attractor, attractor_class, kinds, site_attractor_name, site_class
from wbmc.controller import HoldGains
from wbmc.gravity import GC_METHODS
from wbmc.model import REPO_ROOT
from wbmc.realism import REALISM_RULES, RealismSettings
from wbmc.scene.events import EventContext, SceneEvent, StartWbmcEvent, event_types
from wbmc.scene.posture import parse_posture
from wbmc.scene.schema import (
    AttractorConfig,
    Ctx,
    FieldPath,
    ModelInfo,
    ModelPolicy,
    SceneError,
    attractor_config,
    choices,
    default_model_info,
    joint_list,
    model_info_for,
    show,
    string,
    table,
)
from wbmc.sim import MAX_DURATION_S
from wbmc.validation import Choice, Flag, Number

SCENES_DIR = REPO_ROOT / "scenes"
DEFAULT_SCENE = "stand"
SCENE_FILE_MAX_BYTES = 1024 * 1024  # a scene file larger than this is refused (1 MiB)
ANY_MODEL = ModelPolicy.anywhere()  # the user's own scenes: any MJCF file they name


def _event(ec: EventContext, path: FieldPath, value: Any, duration: float) -> SceneEvent:
    """One ``[[events]]`` table: its type's class (from the registry) parses the rest."""
    ctx = ec.ctx
    types = event_types()
    if not isinstance(value, Mapping):
        raise ctx.fail(path, f"must be a table, got {show(value)}", "a table with type and t")
    if "type" not in value:
        raise ctx.fail((*path, "type"), "missing required key", choices(types))
    cls = types[ctx.check(Choice(tuple(types)), (*path, "type"), value["type"])]
    keys = ("type", "t", *cls.keys)
    tbl = table(ctx, path, value, keys, required=keys)
    t = ctx.check(Number(0.0, unit="s"), (*path, "t"), tbl["t"])
    if t >= duration:
        raise ctx.fail(
            (*path, "t"),
            f"must be before the end of the scene (duration = {duration:g} s), got {t:g}",
            f"[0, {duration:g}) s",
        )
    return cls.parse(ec, path, t, tbl)


@dataclass
class Scene:
    """A validated scene.

    Attributes:
        name, description: as in the file.
        preset: the label of the scene's preset button (None: not a preset).
        keyframe: the start keyframe (None: the model's ``qpos0``).
        initial_q: ``{joint: value}`` [rad] set on top of the keyframe (or ``qpos0``).
        base_height: [m] a floating base's root height at the start (None: as the keyframe
            or ``qpos0`` has it).
        duration: [s].
        wbmc_start: [s] when the WBMC takes over ``wbmc_joints``: the file's ``wbmc_start``,
            or an earlier ``start_wbmc`` event's t (0 when neither is given). Before it every
            joint is held by the joint PD plus gravity compensation.
        wbmc_joints: the joints the WBMC drives, in the model's order (``"all"`` resolved).
        effort_limit: [N m] an optional cap on every motor's torque (None: the model's own
            limits, ctrlrange or forcerange times gear).
        servos_as_motors: joints the model drives with position or velocity actuators are
            driven as torque motors within their forcerange (False: such a model is refused).
        gc_method: the projection of Eqs. 2-3 (``"eq2"``, ``"eq3"``, ``"kkt"``).
        hold: the joint PD's gains.
        realism: the ``[realism]`` table: actuator, sensor and model errors (all off by
            default; :mod:`wbmc.realism`).
        attractors: every registered attractor kind's config, in registry order.
        end_effectors: by site; both hands always, then any other configured site.
        events: sorted by t (file order among equal t).
        path: the file it came from (None for in-memory data); source: the name in errors.
        model_joints: every actuated joint of the model it was checked against.
        model: the robot's MJCF file (None: the project's COMAN).
        contacts: the supports: sites, geoms or bodies of the model, as the file names them
            (None: the model's default).
    """

    name: str
    keyframe: str | None
    duration: float
    description: str = ""
    preset: str | None = None
    wbmc_start: float = 0.0
    wbmc_joints: tuple[str, ...] = ()
    effort_limit: float | None = None  # [N m] a cap; None: the model's limits
    servos_as_motors: bool = False  # position/velocity actuators driven as torque motors
    gc_method: str = "eq3"
    hold: HoldGains = field(default_factory=HoldGains)
    realism: RealismSettings = field(default_factory=RealismSettings)
    attractors: dict[str, AttractorConfig] = field(default_factory=dict)
    end_effectors: dict[str, AttractorConfig] = field(default_factory=dict)
    events: tuple[SceneEvent, ...] = ()
    path: Path | None = None
    model: Path | None = None
    contacts: tuple[str, ...] | None = None
    source: str = "<scene>"
    initial_q: dict[str, float] = field(default_factory=dict)
    base_height: float | None = None
    model_joints: tuple[str, ...] = ()

    @property
    def attractor_names(self) -> tuple[str, ...]:
        """Names of :meth:`build_attractors`'s attractors, in order."""
        return (*self.attractors, *(cfg.name for cfg in self.end_effectors.values()))

    @property
    def pd_joints(self) -> tuple[str, ...]:
        """Joints the WBMC never drives: held by the joint PD for the whole scene."""
        chosen = set(self.wbmc_joints)
        return tuple(j for j in self.model_joints if j not in chosen)

    def build_attractors(self, default_targets: Mapping[str, Any] | None = None) -> list[Attractor]:
        """Fresh attractors: every registered kind in registry order (min_eff, mom_j,
        lin_mom_com, ang_mom_com, jlim, foot_land, ...), then the end effectors (ee_l_wrist,
        ee_r_wrist, then other configured sites).

        An attractor absent from the file keeps its dataclass defaults and is disabled. An end
        effector without a ``target`` gets ``default_targets[site]`` if given (the caller passes
        the hands' positions at the start), else zeros.
        """
        targets = default_targets or {}
        out = [cfg.build() for cfg in self.attractors.values()]
        out += [cfg.build(targets.get(site)) for site, cfg in self.end_effectors.items()]
        return out

    def events_of(self, cls: type) -> list[Any]:
        """The events of one type, in time order, e.g. ``scene.events_of(PushEvent)``."""
        return [e for e in self.events if isinstance(e, cls)]


_TOP_KEYS = (
    "name",
    "description",
    "model",
    "contacts",
    "preset",
    "keyframe",
    "initial_q",
    "base_height",
    "duration",
    "wbmc_start",
    "wbmc_joints",
    "effort_limit",
    "servos_as_motors",
    "gc_method",
    "hold",
    "realism",
    "attractors",
    "end_effectors",
    "events",
)
_REQUIRED = ("name", "duration")
PRESET_MAX_CHARS = 40  # a preset button's label


def _preset(ctx: Ctx, value: Any) -> str:
    """The ``preset`` label: a non-empty one-line string of at most 40 characters."""
    allowed = f"a non-empty one-line string of at most {PRESET_MAX_CHARS} characters"
    if not isinstance(value, str) or not value.strip():
        raise ctx.fail(("preset",), f"must be a non-empty string, got {show(value)}", allowed)
    if len(value) > PRESET_MAX_CHARS:
        raise ctx.fail(
            ("preset",),
            f"must be at most {PRESET_MAX_CHARS} characters, got {len(value)}: {show(value)}",
            allowed,
        )
    if any(ord(c) < 0x20 or 0x7F <= ord(c) < 0xA0 or c in "\u2028\u2029" for c in value):
        raise ctx.fail(
            ("preset",), f"must be one line without control characters, got {show(value)}", allowed
        )
    return value


def parse_scene(
    data: Any,
    source: str = "<scene>",
    model_info: ModelInfo | None = None,
    path: Path | None = None,
    *,
    models: ModelPolicy = ANY_MODEL,
) -> Scene:
    """Validate a scene's data (a TOML document as a dict) into a :class:`Scene`.

    ``models``: which MJCF files the scene may name (:class:`ModelPolicy`): any (the user's
    own scene, the default) or only the models the server offers (a scene from a browser;
    nothing else is opened, and the messages name no server path).

    Raises:
        SceneError: on anything invalid, naming ``source`` and the dotted field.
    """
    model_path = None
    if isinstance(data, dict) and "model" in data:
        pre = Ctx(source, default_model_info())
        model_path = _model_path(pre, data["model"], path, models)
        try:
            model_info = model_info_for(model_path)
        except ValueError as exc:  # MuJoCo's message (it names the file)
            if models.trusted:
                raise
            raise pre.fail(("model",), f"does not load: {models.redact(str(exc))}") from None
    contacts = None
    if isinstance(data, dict) and "contacts" in data:
        pre = Ctx(source, model_info or default_model_info())
        contacts = _contacts(pre, data["contacts"])
        model_info = dataclasses.replace(pre.info, contacts=contacts)
    ctx = Ctx(source, model_info or default_model_info())
    info = ctx.info
    top = table(ctx, (), data, _TOP_KEYS, required=_REQUIRED)

    name = string(ctx, ("name",), top["name"], allow_empty=False)
    description = string(ctx, ("description",), top.get("description", ""))
    preset = _preset(ctx, top["preset"]) if "preset" in top else None
    keyframe, initial_q, base_height = parse_posture(ctx, top)
    duration = ctx.check(
        Number(0.0, MAX_DURATION_S, lo_open=True, unit="s"), ("duration",), top["duration"]
    )
    wbmc_start_given = "wbmc_start" in top
    wbmc_start = 0.0
    if wbmc_start_given:
        wbmc_start = ctx.check(Number(0.0, duration, unit="s"), ("wbmc_start",), top["wbmc_start"])

    joints_value = top.get("wbmc_joints", "all")
    if isinstance(joints_value, str):
        if joints_value != "all":
            raise ctx.fail(
                ("wbmc_joints",),
                f'must be "all" or a list of joint names, got {show(joints_value)}',
                '"all" or a list of ' + choices(info.joints),
            )
        wbmc_joints = info.joints
    else:
        chosen = set(joint_list(ctx, ("wbmc_joints",), joints_value))
        wbmc_joints = tuple(j for j in info.joints if j in chosen)

    effort_limit = (  # an optional cap below the model's own limits (ctrlrange x gear)
        None
        if "effort_limit" not in top
        else ctx.check(
            Number(0.0, lo_open=True, unit="N m"), ("effort_limit",), top["effort_limit"]
        )
    )
    servos_as_motors = ctx.check(Flag(), ("servos_as_motors",), top.get("servos_as_motors", False))
    gc_method = ctx.check(Choice(GC_METHODS), ("gc_method",), top.get("gc_method", "eq3"))

    hold_table = table(ctx, ("hold",), top.get("hold", {}), ("kp", "kd"))
    defaults = HoldGains()
    kp, kd = Number(0.0, unit="N m/rad"), Number(0.0, unit="N m s/rad")
    hold = HoldGains(
        kp=ctx.check(kp, ("hold", "kp"), hold_table.get("kp", defaults.kp)),
        kd=ctx.check(kd, ("hold", "kd"), hold_table.get("kd", defaults.kd)),
    )

    realism_table = table(ctx, ("realism",), top.get("realism", {}), tuple(REALISM_RULES))
    realism = RealismSettings(  # every knob off unless the file turns it on
        **{k: ctx.check(REALISM_RULES[k], ("realism", k), v) for k, v in realism_table.items()}
    )

    points = bool(info.standing_feet) and not info.soles  # a floating base on point feet
    scene_kinds = tuple(  # the attractors the model can have (no feet: no foot landing)
        k
        for k in kinds()
        if (info.soles or not attractor_class(k).requires_soles)
        and (info.standing_feet or not attractor_class(k).requires_feet)
        and (points or not attractor_class(k).requires_points)
    )
    att_table = table(
        ctx, ("attractors",), top.get("attractors", {}), scene_kinds, what="attractor"
    )
    attractors: dict[str, AttractorConfig] = {}
    for kind in scene_kinds:
        cls = attractor_class(kind)
        if kind in att_table:
            attractors[kind] = attractor_config(
                ctx, ("attractors", kind), att_table[kind], kind, cls, None
            )
        else:
            attractors[kind] = AttractorConfig(name=kind, enabled=False, cls=cls)

    ee_table = table(
        ctx, ("end_effectors",), top.get("end_effectors", {}), info.ee_sites, what="site"
    )
    sites = [s for s in info.hands if s in info.sites]
    sites += [s for s in info.ee_sites if s in ee_table and s not in sites]
    ee_cls = site_class()
    end_effectors: dict[str, AttractorConfig] = {}
    for site in sites:
        ee_name = site_attractor_name(site, ee_cls)
        if site in ee_table:
            end_effectors[site] = attractor_config(
                ctx, ("end_effectors", site), ee_table[site], ee_name, ee_cls, site
            )
        else:
            end_effectors[site] = AttractorConfig(
                name=ee_name, enabled=False, site=site, cls=ee_cls
            )

    names = (*attractors, *(cfg.name for cfg in end_effectors.values()))
    ec = EventContext(ctx, tuple(end_effectors), names)
    raw_events = top.get("events", [])
    if not isinstance(raw_events, (list, tuple)):
        raise ctx.fail(
            ("events",), f"must be a list of tables, got {show(raw_events)}", "[[events]] tables"
        )
    events = [_event(ec, ("events", i), item, duration) for i, item in enumerate(raw_events)]
    events.sort(key=lambda e: e.t)
    starts = [e.t for e in events if isinstance(e, StartWbmcEvent)]
    if starts:
        wbmc_start = min(starts) if not wbmc_start_given else min(wbmc_start, *starts)

    return Scene(
        name=name,
        keyframe=keyframe,
        duration=duration,
        description=description,
        preset=preset,
        wbmc_start=wbmc_start,
        wbmc_joints=wbmc_joints,
        effort_limit=effort_limit,
        servos_as_motors=servos_as_motors,
        gc_method=gc_method,
        hold=hold,
        realism=realism,
        attractors=attractors,
        end_effectors=end_effectors,
        events=tuple(events),
        path=path,
        source=source,
        model_joints=info.joints,
        model=model_path,
        contacts=contacts,
        initial_q=initial_q,
        base_height=base_height,
    )


def _contacts(ctx: Ctx, value: Any) -> tuple[str, ...]:
    """The ``contacts`` field: a non-empty list of the model's sites, geoms or bodies (no
    repeats), passed on as named (a name that is several is a site first, then a geom)."""
    info = ctx.info
    known = (*info.sites, *info.geoms, *info.bodies)
    allowed = "a site, geom or body of the model; its sites: " + (choices(info.sites) or "none")
    if not isinstance(value, list) or not value:
        raise ctx.fail(
            ("contacts",), f"must be a non-empty list of site, geom or body names, got "
            f"{show(value)}", allowed,
        )  # fmt: skip
    out: list[str] = []
    for i, item in enumerate(value):
        if not isinstance(item, str) or item not in known:
            raise ctx.fail(
                ("contacts", i), f"no site, geom or body of the model is named {show(item)}",
                allowed,
            )  # fmt: skip
        if item in out:
            raise ctx.fail(("contacts", i), f"{item!r} is listed twice", "each contact once")
        out.append(item)
    return tuple(out)


def _model_path(ctx: Ctx, value: Any, scene_path: Path | None, models: ModelPolicy) -> Path:
    """The ``model`` field: an MJCF file, relative to the repository or to the scene's folder
    (an untrusted scene: one of the models ``models`` offers)."""
    text = string(ctx, ("model",), value, allow_empty=False)
    if not models.trusted:
        return models.resolve(ctx, text)
    candidates = [REPO_ROOT / text]
    if scene_path is not None:
        candidates.insert(0, Path(scene_path).parent / text)
    if Path(text).is_absolute():
        candidates = [Path(text)]
    for candidate in candidates:
        if candidate.is_file() and candidate.suffix == ".xml":
            return candidate.resolve()
    raise ctx.fail(
        ("model",),
        f"no MJCF file {text!r} (looked in {', '.join(str(c.parent) for c in candidates)})",
        "the path of an .xml MJCF file, relative to the repository or the scene file",
    )


def parse_scene_text(
    text: str,
    source: str = "<scene>",
    model_info: ModelInfo | None = None,
    path: Path | None = None,
    *,
    models: ModelPolicy = ANY_MODEL,
) -> Scene:
    """Parse TOML text into a :class:`Scene` (syntax errors: "<file>: TOML syntax error: ...");
    ``models`` as for :func:`parse_scene`."""
    try:
        data = tomllib.loads(text)
    except (ValueError, RecursionError) as exc:  # TOMLDecodeError is a ValueError
        raise SceneError(source, None, f"TOML syntax error: {exc}") from exc
    return parse_scene(data, source, model_info, path, models=models)


_KINDS = (  # what a path that is not a regular file is, for the message
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def too_large(size: int, limit: int) -> str:
    """The refusal of a scene file of ``size`` bytes: ``2000000 bytes; a scene file must be at
    most 1048576 bytes (1 MiB)`` (the playground's uploads say it the same way)."""
    shown = f"{limit // 1024 // 1024} MiB" if limit % (1024 * 1024) == 0 else f"{limit // 1024} KiB"
    return f"{size} bytes; a scene file must be at most {limit} bytes ({shown})"


def read_scene_file(path: Path | str, max_bytes: int = SCENE_FILE_MAX_BYTES) -> bytes:
    """A scene file's bytes, read only if it is a regular file of at most ``max_bytes``: a
    device (``/dev/zero``), a FIFO or a directory is refused before it is read (a FIFO's open
    does not wait for a writer).

    Raises:
        SceneError: naming the file and what it is.
    """
    source = str(path)

    def kind(mode: int) -> str | None:
        if stat.S_ISREG(mode):
            return None
        return next((name for test, name in _KINDS if test(mode)), "not a regular file")

    def refuse(what: str) -> SceneError:
        return SceneError(source, None, f"is {what}, not a scene file", "a regular .toml file")

    try:
        what = kind(os.stat(path).st_mode)  # before opening: a device is never opened
        if what:
            raise refuse(what)
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as f:
            info = os.fstat(f.fileno())
            what = kind(info.st_mode)  # what was opened (it may have been swapped)
            if what:
                raise refuse(what)
            if info.st_size > max_bytes:
                raise SceneError(source, None, too_large(info.st_size, max_bytes))
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise SceneError(source, None, f"cannot read the file: {exc.strerror or exc}") from exc
    if len(data) > max_bytes:  # it grew while being read
        raise SceneError(source, None, too_large(len(data), max_bytes))
    return data


def load_scene(
    path: Path | str, model_info: ModelInfo | None = None, *, models: ModelPolicy = ANY_MODEL
) -> Scene:
    """Load and validate a scene file (:func:`read_scene_file`: a regular file of at most
    1 MiB); ``models`` as for :func:`parse_scene`."""
    path = Path(path)
    source = str(path)
    try:
        text = read_scene_file(path).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(source, None, f"TOML syntax error: not UTF-8 ({exc.reason})") from exc
    return parse_scene_text(text, source, model_info, path, models=models)


def list_scenes(directory: Path | str = SCENES_DIR) -> list[Path]:
    """The ``*.toml`` scene files of ``directory``, sorted by name."""
    return sorted(Path(directory).glob("*.toml"))


def _preset_order(label: str, path: Path) -> tuple[int, float, str, str]:
    """The paper's equations first (``"Eq. 17 ..."`` by number), then the others by file name."""
    match = re.match(r"Eq\.\s*(\d+(?:\.\d+)?)", label)
    if match:
        return (0, float(match.group(1)), path.name, label)
    return (1, 0.0, path.name, label)


def list_presets(directory: Path | str = SCENES_DIR) -> list[tuple[str, Path]]:
    """The preset scenes of ``directory``: ``(label, path)`` of every scene file with a
    ``preset`` key, the paper's equations first (``Eq. 17``, ``Eq. 18``, by equation number),
    then the others by file name. A file that does not load is no preset (it is still in the
    scene list, where choosing it shows the loader's message): a broken file in the folder
    never keeps the playground from starting.
    """
    found = []
    for path in list_scenes(directory):
        try:
            scene = load_scene(path)
        except SceneError:
            continue
        if scene.preset is not None:
            found.append((scene.preset, path))
    found.sort(key=lambda item: _preset_order(*item))
    return found


def resolve_scene(name_or_path: str | Path, directory: Path | str = SCENES_DIR) -> Path:
    """A scene file from a path, or from a name in ``directory`` (``"reach"`` -> reach.toml)."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        return candidate
    found = Path(directory) / f"{name_or_path}.toml"
    if not found.exists():
        known = ", ".join(p.stem for p in list_scenes(directory))
        raise SceneError(str(name_or_path), None, "no such scene", known)
    return found
