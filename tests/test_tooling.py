"""The project's own checks: lint, format, and the console script."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RUFF = str(Path(sys.executable).parent / "ruff")  # comes with the test extra


def test_wbmc_help() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "wbmc.app.cli", "--help"], capture_output=True, text=True, cwd=REPO
    )
    assert out.returncode == 0 and "wbmc" in out.stdout


def test_ruff_clean() -> None:
    lint = subprocess.run([RUFF, "check", "."], capture_output=True, text=True, cwd=REPO)
    assert lint.returncode == 0, lint.stdout
    fmt = subprocess.run([RUFF, "format", "--check", "."], capture_output=True, text=True, cwd=REPO)
    assert fmt.returncode == 0, fmt.stdout
