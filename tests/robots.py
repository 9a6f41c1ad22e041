"""Third-party robots as their publishers ship them, read from ``../shared/robots/`` (or the
folder ``WBMC_ROBOTS`` names): data for tests, never copied into the repository. Without the
folder the tests that need it skip and say where they looked."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
ROBOTS_DIR = Path(os.environ.get("WBMC_ROBOTS", REPO_ROOT.parent / "shared" / "robots"))

SCENES = {  # robot: its publisher's scene.xml, unedited
    "h1": "menagerie/unitree_h1/scene.xml",
    "g1": "menagerie/unitree_g1/scene.xml",
    "go2": "unitree_mujoco/go2/scene.xml",
}
ROBOT_FILES = {
    "h1": "menagerie/unitree_h1/h1.xml",
    "g1": "menagerie/unitree_g1/g1.xml",
    "go2": "unitree_mujoco/go2/go2.xml",
}


def shared_robot(relative: str) -> Path:
    """A file of the shared robots folder; skips the test (saying where it looked) if absent."""
    path = ROBOTS_DIR / relative
    if not path.is_file():
        pytest.skip(f"third-party robot {relative} not found under {ROBOTS_DIR} (set WBMC_ROBOTS)")
    return path


def publisher_scene(robot: str) -> Path:
    """The publisher's ``scene.xml`` of ``robot`` (h1, g1, go2)."""
    return shared_robot(SCENES[robot])


def gymnasium_humanoid() -> Path:
    """gymnasium's ``humanoid.xml`` (several hinges on one body), from the installed package."""
    gymnasium = pytest.importorskip("gymnasium", reason="gymnasium (a test dependency) missing")
    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "humanoid.xml"
    if not path.is_file():
        pytest.skip(f"gymnasium has no {path}")
    return path
