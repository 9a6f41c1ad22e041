"""The playground on a robot given as a model file (``--model FILE``, ``--robot NAME``): the
scene ``wbmc init`` writes for it (:func:`wbmc.bringup.init_scene`), in the app's own temp
folder (:class:`TempFolder`, removed when the app stops; one a killed app left is removed at
the next start), so the scene dropdown, reset, save as scene, compare A/B and the rest work
on it as on a scene file.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import weakref
from pathlib import Path

from wbmc.app.playground.uploads import safe_name
from wbmc.app.recording import remove_stale_tmpdirs

TMP_PREFIX = "wbmc-playground-"  # then the app's pid


def remove_stale(root: str | os.PathLike[str] | None = None) -> list[Path]:
    """Remove the temp folders of playgrounds that are gone (a SIGKILL leaves them)."""
    return remove_stale_tmpdirs(root, TMP_PREFIX)


class TempFolder:
    """The playground's temp folder: created at once, removed by :meth:`remove` (idempotent)
    or when the object is collected, or at the interpreter's exit."""

    def __init__(self) -> None:
        remove_stale()
        self.path = Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{os.getpid()}-"))
        self._finalizer = weakref.finalize(self, shutil.rmtree, str(self.path), True)

    def remove(self) -> None:
        self._finalizer()


def scene_name(model: Path) -> str:
    """The scene's file stem for ``model``: its folder's name for a publisher's ``scene.xml``
    (``unitree_g1/scene.xml`` -> ``unitree_g1``), else the file's stem, in safe characters."""
    stem = model.stem
    if stem.lower() in ("scene", "model", "robot") and model.parent.name:
        stem = model.parent.name
    return safe_name(stem)


def write_model_scene(model: Path | str, folder: Path, servos_as_motors: bool = False) -> Path:
    """Write the scene ``wbmc init`` makes for ``model`` into ``folder``; returns its path.

    Raises:
        FileNotFoundError: no such model file.
        ValueError: a model that cannot run (the message names it and why).
    """
    path = Path(model).expanduser()
    if not path.is_file():
        what = "a folder, not an MJCF file" if path.is_dir() else "no such file"
        raise FileNotFoundError(f"--model {model}: {what}")
    path = path.resolve()
    from wbmc.bringup import init_scene

    try:
        scene = init_scene(path, servos_as_motors=servos_as_motors)
    except ValueError as exc:
        text = " ".join(str(exc).split())
        raise ValueError(text if str(path) in text else f"--model {path}: {text}") from None
    out = folder / f"{scene_name(path)}.toml"
    scene.write(out)
    return out
