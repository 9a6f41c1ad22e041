"""A MuJoCo Menagerie robot by name (``unitree_g1``): its scene file on disk, through the
``mujoco-menagerie`` package.

The package downloads a robot on first use into its cache (``MENAGERIE_CACHE_DIR``, by default
``~/.cache/mujoco_menagerie``), with a progress bar on a terminal, and reads it from there
afterwards. With ``MENAGERIE_ROOT`` set (a folder laid out as Menagerie is: one folder per
robot name, e.g. a clone of the repository) it reads ``MENAGERIE_ROOT/<name>/`` and never
downloads. The scene file is the robot's default scene (``scene.xml``: the robot, a floor and
lights), else its model.

Every failure is a :class:`MenagerieLookupError` with a one-line message for the command
line (an unknown name lists a few valid ones; a robot neither cached nor downloadable says so
and how to use ``MENAGERIE_ROOT``).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

ROOT_ENV = "MENAGERIE_ROOT"
EXAMPLES = ("unitree_g1", "unitree_h1", "unitree_go2", "booster_t1", "berkeley_humanoid")
HOW_TO_INSTALL = "pip install mujoco-menagerie"

Progress = Callable[[str, int, int], None]


class MenagerieLookupError(ValueError):
    """A robot name that does not resolve to a scene file (the message is one line)."""


def _package():  # noqa: ANN202 - the module, or a one-line error
    try:
        import mujoco_menagerie
    except ImportError:
        raise MenagerieLookupError(
            f"--robot needs the mujoco-menagerie package ({HOW_TO_INSTALL})"
        ) from None
    return mujoco_menagerie


def robot_names() -> list[str]:
    """Every robot name the installed package knows (no I/O)."""
    return list(_package().names())


def _some_names(mm, suggestions: list[str]) -> str:  # noqa: ANN001
    known = set(mm.names())
    picked = [n for n in (*suggestions, *EXAMPLES) if n in known]
    picked = list(dict.fromkeys(picked))[:5] or sorted(known)[:5]
    return ", ".join(picked)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _bar() -> Progress:
    """The package's progress bar on a terminal; else a line per 10 % on stderr."""
    if sys.stderr.isatty():
        from mujoco_menagerie import print_progress

        return print_progress
    shown = [-1]

    def lines(name: str, done: int, total: int) -> None:
        tenth = 10 * done // total if total else 0
        if tenth != shown[0]:
            shown[0] = tenth
            print(f"{name}: {done / 2**20:.1f}/{total / 2**20:.1f} MB", file=sys.stderr)

    return lines


def _announced(progress: Progress, name: str) -> Progress:
    said = [False]

    def first(what: str, done: int, total: int) -> None:
        if not said[0]:
            said[0] = True
            size = f" ({total / 2**20:.1f} MB)" if total else ""
            print(f"downloading {name} from MuJoCo Menagerie{size} ...", file=sys.stderr)
        progress(what, done, total)

    return first


def robot_scene(name: str, progress: Progress | None = None, say: bool = True) -> Path:
    """The scene file of the Menagerie robot ``name``: ``MENAGERIE_ROOT/<name>/scene.xml``
    when that variable is set (the package reads it), else the package's cached copy,
    downloaded first if needed (``progress(name, bytes done, bytes total)``; by default a bar
    on stderr; ``say``: one line when a download starts).

    Raises:
        MenagerieLookupError: an unknown name, a robot missing under ``MENAGERIE_ROOT``, or
            one neither cached nor downloadable (no network).
    """
    mm = _package()
    try:
        robot = mm.get(name)
    except mm.UnknownRobotError as exc:
        raise MenagerieLookupError(
            f"--robot {name}: not a MuJoCo Menagerie robot; e.g. {_some_names(mm, exc.suggestions)}"
        ) from None
    entry = robot.entry(None)  # the default scene, else the robot's model
    cache = mm.Cache()  # reads MENAGERIE_ROOT (a checkout: <root>/<name>/, never a download)
    bar = progress or _bar()
    if say:  # a line before the first bytes arrive (none when nothing downloads)
        bar = _announced(bar, robot.name)
    try:
        folder = robot.path(cache, bar)
    except mm.MenagerieError as exc:
        if cache.root is not None:
            raise MenagerieLookupError(
                f"--robot {name}: no {robot.name}/ under {ROOT_ENV}={cache.root} (a folder "
                "laid out as MuJoCo Menagerie: one folder per robot; unset it to download)"
            ) from None
        raise MenagerieLookupError(
            f"--robot {name}: not cached and cannot be downloaded ({_one_line(exc)}); connect "
            f"to the network, or set {ROOT_ENV} to a folder with {robot.name}/{entry.file} "
            "(a MuJoCo Menagerie checkout)"
        ) from None
    except OSError as exc:  # the cache folder cannot be written
        raise MenagerieLookupError(
            f"--robot {name}: cannot write the Menagerie cache {cache.dir}: {_one_line(exc)}"
        ) from None
    path = Path(folder).absolute() / entry.file
    if not path.is_file():
        raise MenagerieLookupError(f"--robot {name}: no {entry.file} in {folder}")
    return path
