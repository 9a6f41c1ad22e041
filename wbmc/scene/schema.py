"""The scene file's schema: errors that name the field, the model's names, and each
attractor's table generated from its class's parameter metadata
(:class:`wbmc.attractors.Param`). Every value is checked by a rule of the one validation
engine, :mod:`wbmc.validation`; :meth:`Ctx.check` turns its error into a :class:`SceneError`
naming the file. This module imports neither viser nor rerun."""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import xml.parsers.expat
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from wbmc.attractors import Attractor, Param
from wbmc.validation import (
    FieldPath,
    JointTable,
    Number,
    Rule,
    Text,
    ValidationError,
    choices,
    format_path,
    show,
)

Num = Number  # the name the scene code used for a number's rule

# --------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------


class SceneError(ValueError):
    """A scene that does not load: ``"<file>: <dotted.field>: <what is wrong>; allowed: ..."``.

    Attributes:
        source: the file (or ``"<scene>"`` for in-memory data).
        field: the dotted field, e.g. ``attractors.min_eff.gain``; None for TOML syntax errors.
        problem: what is wrong.
        allowed: the allowed range or choices ("" when not applicable).
    """

    def __init__(self, source: str, field: str | None, problem: str, allowed: str = "") -> None:
        self.source = source
        self.field = field
        self.problem = problem
        self.allowed = allowed
        if field is None:
            msg = f"{source}: {problem}"
        else:
            msg = f"{source}: {field}: {problem}"
        if allowed:
            msg += f"; allowed: {allowed}"
        super().__init__(msg)


# --------------------------------------------------------------------------------------
# Model names
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ModelInfo:
    """The model's names a scene is checked against.

    Attributes:
        keyframes: keyframe names.
        joints: the actuated (hinge) joints, in MuJoCo's order.
        bodies: body names (``world`` excluded: it cannot be pushed).
        sites: site names.
        contacts: the supports (sites, geoms or bodies; the model's feet; a fixed base: its
            base).
        geoms: named geoms (a scene's ``contacts`` may name one: a sphere foot, a capsule's
            tip).
        joint_ranges: per joint of ``joints``, its ``(lo, hi)`` range from MuJoCo's compiled
            model ([rad], [m] for a slide joint; None: unlimited). Shorter than ``joints``:
            the rest unlimited.
        slide_joints: of ``joints``, the slide joints (their values in m).
        point_feet: the contacts that would be point feet: a site with a sphere foot geom, a
            sphere or capsule geom.
    """

    keyframes: tuple[str, ...]
    joints: tuple[str, ...]
    bodies: tuple[str, ...]
    sites: tuple[str, ...]
    contacts: tuple[str, ...] = ()  # the supports' sites (the model's feet; a fixed base: its base)
    feet: tuple[str, ...] = ()  # the model's feet (``wbmc:feet``): no end effector on them
    hands: tuple[str, ...] = ()  # the sites with an end effector by default (``wbmc:hands``)
    floating: bool = True  # a free root (else a fixed base)
    point_feet: tuple[str, ...] = ()  # the point feet (see above)
    geoms: tuple[str, ...] = ()
    joint_ranges: tuple[tuple[float, float] | None, ...] = ()
    slide_joints: tuple[str, ...] = ()

    @classmethod
    def from_mujoco(cls, model: Any, contacts: tuple[str, ...] | None = None) -> ModelInfo:
        """Names from a ``mujoco.MjModel``; its feet and hands from the model's data
        (:func:`wbmc.model.model_data`); ``contacts`` default to the feet."""
        import mujoco

        from wbmc.model import is_point_foot, model_data

        data = model_data(model)
        hinge = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        floating = bool(model.njnt) and int(model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
        sites = [model.site(i).name for i in range(model.nsite)]
        named = [(model.geom(i).name, int(model.geom_type[i])) for i in range(model.ngeom)]
        geoms = tuple(name for name, _ in named if name)
        tips = (int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CAPSULE))
        point_geoms = [name for name, kind in named if name and kind in tips]
        joints = [i for i in range(model.njnt) if int(model.jnt_type[i]) in hinge]
        ranges = tuple(
            (float(model.jnt_range[i, 0]), float(model.jnt_range[i, 1]))
            if bool(model.jnt_limited[i])
            else None
            for i in joints
        )
        slide = int(mujoco.mjtJoint.mjJNT_SLIDE)
        return cls(
            contacts=data.feet if contacts is None else tuple(contacts),
            floating=floating,
            point_feet=(
                *(s for s in sites if is_point_foot(model, s)),
                *(g for g in point_geoms if g not in sites),
            ),
            geoms=geoms,
            joint_ranges=ranges,
            slide_joints=tuple(model.joint(i).name for i in joints if model.jnt_type[i] == slide),
            feet=data.feet,
            hands=data.hands,
            keyframes=tuple(model.key(i).name for i in range(model.nkey)),
            joints=tuple(model.joint(i).name for i in joints),
            bodies=tuple(model.body(i).name for i in range(1, model.nbody)),
            sites=tuple(model.site(i).name for i in range(model.nsite)),
        )

    @property
    def soles(self) -> tuple[str, ...]:
        """Of the contacts, the soles (6D feet of a floating base: not point feet)."""
        return tuple(s for s in self.contacts if self.floating and s not in self.point_feet)

    @property
    def standing_feet(self) -> tuple[str, ...]:
        """The contacts a floating base stands on (soles and point feet); none for a fixed one."""
        return self.contacts if self.floating else ()

    @property
    def ee_sites(self) -> tuple[str, ...]:
        """Sites that may carry an end effector: every site but the contacts."""
        return tuple(s for s in self.sites if s not in self.contacts and s not in self.feet)


@lru_cache(maxsize=16)
def model_info_for(xml_path: Path) -> ModelInfo:
    """Names of any MJCF robot (loaded once per file); its contacts as
    :func:`wbmc.model.load_robot` sets them."""
    from wbmc.model import BASE_SITE, load_mujoco

    model = load_mujoco(xml_path)
    import mujoco

    floating = bool(model.njnt) and int(model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)
    info = ModelInfo.from_mujoco(model, None if floating else (BASE_SITE,))
    if not floating:  # the base contact is pinocchio's frame, not a MuJoCo site
        info = dataclasses.replace(info, sites=tuple(s for s in info.sites if s != BASE_SITE))
    return info


@lru_cache(maxsize=1)
def default_model_info() -> ModelInfo:
    """Names of the project's COMAN (``assets/coman/coman.xml``), loaded once."""
    from wbmc.model import load_mujoco

    return ModelInfo.from_mujoco(load_mujoco())


# --------------------------------------------------------------------------------------
# Checking a file's fields
# --------------------------------------------------------------------------------------


class Ctx:
    """The file being parsed and the model it is checked against."""

    def __init__(self, source: str, info: ModelInfo) -> None:
        self.source = source
        self.info = info

    def fail(self, path: Sequence[str | int], problem: str, allowed: str = "") -> SceneError:
        return SceneError(self.source, format_path(path), problem, allowed)

    def check(self, rule: Rule, path: FieldPath, value: Any) -> Any:
        """``rule.check(value)``; its :class:`~wbmc.validation.ValidationError` becomes a
        :class:`SceneError` of this file (same field, problem and allowed text)."""
        try:
            return rule.check(value, path)
        except ValidationError as exc:
            raise SceneError(self.source, exc.field, exc.problem, exc.allowed) from None


def table(
    ctx: Ctx,
    path: FieldPath,
    value: Any,
    allowed: Sequence[str],
    required: Sequence[str] = (),
    what: str = "key",
) -> dict[str, Any]:
    """``value`` as a table whose keys are all in ``allowed`` and include ``required``."""
    if not isinstance(value, Mapping):
        raise ctx.fail(path, f"must be a table, got {show(value)}", f"a table of {what}s")
    for key in value:
        if not isinstance(key, str):
            raise ctx.fail(path, f"{what}s must be strings, got {show(key)}", choices(allowed))
        if key not in allowed:
            raise ctx.fail((*path, key), f"unknown {what}", choices(allowed))
    for key in required:
        if key not in value:
            raise ctx.fail((*path, key), f"missing required {what}", choices(allowed))
    return dict(value)


def string(ctx: Ctx, path: FieldPath, value: Any, allow_empty: bool = True) -> str:
    return ctx.check(Text(allow_empty), path, value)


def name_of(ctx: Ctx, path: FieldPath, value: Any, names: Sequence[str], what: str) -> str:
    if not isinstance(value, str) or value not in names:
        raise ctx.fail(path, f"unknown {what}, got {show(value)}", choices(names))
    return value


def joint_list(ctx: Ctx, path: FieldPath, value: Any) -> tuple[str, ...]:
    """A non-empty list of distinct joint names."""
    joints = ctx.info.joints
    if not isinstance(value, (list, tuple)) or not value:
        raise ctx.fail(
            path, f"must be a non-empty list of joint names, got {show(value)}", choices(joints)
        )
    seen: list[str] = []
    for i, item in enumerate(value):
        name = name_of(ctx, (*path, i), item, joints, "joint")
        if name in seen:
            raise ctx.fail((*path, i), f"duplicate joint {json.dumps(name)}", "each joint once")
        seen.append(name)
    return tuple(seen)


# --------------------------------------------------------------------------------------
# Attractor tables, from the classes' parameter metadata
# --------------------------------------------------------------------------------------


def scene_rule(p: Param, joints: Sequence[str] | None = None) -> Rule:
    """The rule of one attractor parameter in a scene: :attr:`Param.rule`, a joint table's
    keys restricted to the model's ``joints`` (when given)."""
    rule = p.rule
    if joints is not None and isinstance(rule, JointTable):
        rule = dataclasses.replace(rule, joints=tuple(joints))
    return rule


def attractor_checkers(
    cls: type[Attractor], joints: Sequence[str] | None = None
) -> dict[str, Rule]:
    """The rule of every key of a ``[attractors.<kind>]`` (or ``[end_effectors.<site>]``)
    table."""
    return {p.name: scene_rule(p, joints) for p in cls.params()}


@dataclass
class AttractorConfig:
    """One attractor's settings from the file.

    Attributes:
        name: the attractor's name (its kind, or ``<kind>_<site>`` for a per-site one).
        enabled: on at the start. A table present in the file enables it unless it says
            ``enabled = false``; an attractor absent from the file is off.
        params: validated overrides of the dataclass defaults (``weight`` included when
            given): floats, 3-tuples of floats, strings, ``{joint: float}`` dicts.
        listed: whether the file has a table for it.
        site: the end effector's site (per-site attractors only).
        cls: the attractor class.
    """

    name: str
    enabled: bool
    params: dict[str, Any] = field(default_factory=dict)
    listed: bool = False
    site: str | None = None
    cls: type[Attractor] | None = None

    def build(self, default_target: Any = None) -> Attractor:
        """A fresh attractor object; ``default_target`` fills an end effector's missing target."""
        from wbmc.attractors import attractor_class, site_class

        kwargs: dict[str, Any] = {}
        for key, value in self.params.items():
            if isinstance(value, tuple):
                kwargs[key] = np.array(value, dtype=float)
            elif isinstance(value, dict):
                kwargs[key] = dict(value)
            else:
                kwargs[key] = value
        if self.site is not None:
            cls = self.cls or site_class()
            if "target" not in kwargs and default_target is not None:
                kwargs["target"] = np.array(default_target, dtype=float).reshape(3)
            return cls(site=self.site, enabled=self.enabled, **kwargs)  # type: ignore[call-arg]
        cls = self.cls or attractor_class(self.name)
        return cls(enabled=self.enabled, **kwargs)


def attractor_config(
    ctx: Ctx, path: FieldPath, value: Any, name: str, cls: type[Attractor], site: str | None
) -> AttractorConfig:
    """Validate one attractor table against its class's parameters."""
    rules = attractor_checkers(cls, ctx.info.joints)
    tbl = table(ctx, path, value, tuple(rules))
    out = {key: ctx.check(rules[key], (*path, key), tbl[key]) for key in rules if key in tbl}
    enabled = out.pop("enabled", True)
    return AttractorConfig(name=name, enabled=enabled, params=out, listed=True, site=site, cls=cls)


# --------------------------------------------------------------------------------------
# Which models a scene may name (the loader's trust parameter)
# --------------------------------------------------------------------------------------

MJCF_MAX_BYTES = 16 * 1024 * 1024  # an offered model file (or one it includes) larger is refused
MJCF_MAX_FILES = 64  # a model and the files it includes
_MODEL_LIST_MAX = 200  # offered models scanned for the refusal's list
_DIR_ATTRS = ("meshdir", "texturedir", "assetdir")  # <compiler>'s folders


def _within(path: str, roots: Sequence[str]) -> bool:
    return any(path == r or path.startswith(r.rstrip(os.sep) + os.sep) for r in roots)


@dataclass(frozen=True)
class ModelPolicy:
    """Which MJCF files a scene may name: the scene loader's trust parameter.

    ``ModelPolicy.anywhere()`` (``roots`` None): any ``.xml`` file the user names, as a scene
    given on the command line or read from the server's own scene folder may (the user's
    own). ``ModelPolicy.offered(model_dirs)``: only the models the server offers, i.e.
    ``.xml`` files inside the repository's ``assets/`` and the folders the user listed
    (``--model-dir``), after resolving symlinks; for a scene that came from a browser. Every
    ``<include file>``, ``<compiler meshdir/texturedir/assetdir>`` and asset ``file`` of such a
    model must stay inside those folders too: checked on the XML text (expat, no DOCTYPE and so
    no entities) before MuJoCo or pinocchio opens anything. Its messages name models only as a
    client may write them (``assets/one_link/one_link.xml``, or the path inside a listed
    folder), never a server path, and never tell whether another path exists.

    Attributes:
        roots: the folders (absolute, symlinks resolved); None: any file.
    """

    roots: tuple[Path, ...] | None = None

    @classmethod
    def anywhere(cls) -> ModelPolicy:
        return cls(None)

    @classmethod
    def offered(cls, model_dirs: Sequence[Path | str] = ()) -> ModelPolicy:
        from wbmc.model import REPO_ROOT

        dirs = [REPO_ROOT / "assets", *(Path(d) for d in model_dirs)]
        return cls(tuple(Path(os.path.realpath(d)) for d in dirs))

    @property
    def trusted(self) -> bool:
        return self.roots is None

    def _bases(self) -> list[tuple[Path, str]]:
        """Each root with the prefix a client writes before a path inside it: repository
        folders repository-relative (``assets/``), others relative to themselves."""
        from wbmc.model import REPO_ROOT

        repo = Path(os.path.realpath(REPO_ROOT))
        out = []
        for root in self.roots or ():
            try:
                rel = root.relative_to(repo).as_posix()
            except ValueError:
                out.append((root, ""))
            else:
                out.append((root, "" if rel == "." else rel + "/"))
        return out

    def names(self) -> list[str]:
        """The offered models, as a scene names them (sorted; at most 200 are scanned)."""
        found: set[str] = set()
        for root, prefix in self._bases():
            for path in sorted(itertools.islice(root.rglob("*.xml"), _MODEL_LIST_MAX)):
                real = os.path.realpath(path)
                if _within(real, [str(root)]) and os.path.isfile(real):
                    found.add(prefix + path.relative_to(root).as_posix())
        return sorted(found)

    def redact(self, text: str) -> str:
        """``text`` (e.g. MuJoCo's message) with every offered folder's server path written as
        a client names it."""
        from wbmc.model import REPO_ROOT

        bases = [*self._bases(), (Path(os.path.realpath(REPO_ROOT)), "")]
        for root, prefix in sorted(bases, key=lambda b: -len(str(b[0]))):  # deepest first
            text = text.replace(str(root) + os.sep, prefix).replace(str(root), prefix or ".")
        return text

    def resolve(self, ctx: Ctx, text: str) -> Path:
        """The offered model ``text`` names (absolute, symlinks resolved), checked with what
        it includes (see the class).

        Raises:
            SceneError: at ``model``, listing the offered models.
        """
        from wbmc.model import REPO_ROOT

        assert self.roots is not None
        roots = [str(r) for r in self.roots]
        if os.path.isabs(text):
            candidates = [text]
        else:
            candidates = [os.path.join(REPO_ROOT, text), *(os.path.join(r, text) for r in roots)]
        for candidate in candidates:
            lexical = os.path.normpath(os.path.abspath(candidate))
            if not _within(lexical, roots):  # never touch a path outside the folders
                continue
            real = os.path.realpath(lexical)
            if _within(real, roots) and real.endswith(".xml") and os.path.isfile(real):
                shown = json.dumps(text)
                _check_mjcf(ctx, Path(real), roots, shown)
                return Path(real)
        raise ctx.fail(
            ("model",),
            f"{show(text)} is not one of the models this server offers",
            ", ".join(self.names()) or "none",
        )


class _Mjcf:
    """What MuJoCo and pinocchio would open for one MJCF file: its includes, compiler folders
    and asset files, read with expat (a DOCTYPE, and so any entity, is refused)."""

    def __init__(self, data: bytes) -> None:
        self.root: str | None = None
        self.includes: list[tuple[str, int]] = []  # (file, line)
        self.dirs: list[tuple[str, str, int]] = []  # (attribute, folder, line)
        self.files: list[tuple[str, str, int]] = []  # (element.attribute, file, line)
        parser = xml.parsers.expat.ParserCreate()

        def doctype(*_: Any) -> None:
            raise ValueError("it has a DOCTYPE (an MJCF file has none)")

        def start(tag: str, attrs: dict[str, str]) -> None:
            line = parser.CurrentLineNumber
            if self.root is None:
                self.root = tag
            if tag == "include" and "file" in attrs:
                self.includes.append((attrs["file"], line))
            for key, value in attrs.items():
                if tag == "compiler" and key in _DIR_ATTRS:
                    self.dirs.append((key, value, line))
                elif key.startswith("file") and tag != "include":
                    self.files.append((f"{tag}.{key}", value, line))

        parser.StartDoctypeDeclHandler = doctype
        parser.StartElementHandler = start
        parser.Parse(data, True)


def _check_mjcf(ctx: Ctx, main: Path, roots: list[str], shown: str) -> None:
    """Refuse (a :class:`SceneError` at ``model``) an offered model that would make MuJoCo or
    pinocchio open anything outside ``roots``: its includes (relative, no ``..``: a copy of the
    file elsewhere, as pinocchio's fixed-base parse makes, must not reach out either), compiler
    folders and asset files; include files are checked the same way, at most 64 files."""
    allowed = "a model whose includes, compiler folders and asset files stay inside its folder"
    base = str(main.parent)

    def refuse(where: str, line: int, problem: str) -> SceneError:
        return ctx.fail(("model",), f"{shown}: {where} (line {line}) {problem}", allowed)

    def inside(value: str, bases: Sequence[str]) -> bool:
        for b in bases:
            lexical = os.path.normpath(os.path.join(b, value))
            if not _within(lexical, roots) or not _within(os.path.realpath(lexical), roots):
                return False
        return True

    todo, seen, docs = [str(main)], set(), []
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        if len(seen) > MJCF_MAX_FILES:
            raise ctx.fail(
                ("model",), f"{shown} includes more than {MJCF_MAX_FILES} files", allowed
            )
        try:
            with open(path, "rb") as f:
                data = f.read(MJCF_MAX_BYTES + 1)
            if len(data) > MJCF_MAX_BYTES:
                raise ValueError(f"it is larger than {MJCF_MAX_BYTES} bytes")
            doc = _Mjcf(data)
        except (OSError, ValueError, xml.parsers.expat.ExpatError) as exc:
            what = "a file it includes" if path != str(main) else "it"
            reason = getattr(exc, "strerror", None) or str(exc)
            raise ctx.fail(("model",), f"{shown}: {what} does not read as MJCF: {reason}",
                           allowed) from None  # fmt: skip
        if doc.root != "mujoco":
            raise ctx.fail(("model",), f"{shown}: not an MJCF model (no <mujoco> root)", allowed)
        docs.append(doc)
        here = os.path.dirname(path)
        for value, line in doc.includes:
            parts = Path(value).parts
            if os.path.isabs(value) or ".." in parts or not inside(value, [base, here]):
                raise refuse("<include file>", line, "is not a file beside or below the model")
            found = {os.path.realpath(os.path.join(b, value)) for b in (base, here)}
            found = {f for f in found if os.path.isfile(f)}
            if not found:
                raise refuse("<include file>", line, "names no file")
            todo += sorted(found)
    dirs = [base]  # where asset files are looked for: the model's folder, the compiler's
    for attr, value, line in (d for doc in docs for d in doc.dirs):
        if not inside(value, [base]):
            raise refuse(f"<compiler {attr}>", line, "leaves the folders of the offered models")
        dirs.append(os.path.normpath(os.path.join(base, value)))
    for attr, value, line in (f for doc in docs for f in doc.files):
        if not inside(value, dirs):
            raise refuse(f"<{attr}>", line, "leaves the folders of the offered models")
