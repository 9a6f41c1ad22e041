"""The layers of pyproject.toml's import-linter contracts hold, and a break of each is caught.

The control law (the attractors, the controller, the compiled tick, the state, Eqs. 2-3 and the
effort) imports no simulation, loop, scene or app; the library (every ``wbmc`` module but the
app) never imports the app (``wbmc.app``, the folder ``app/``).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

# lint-imports on the package found first on sys.path (the editable install's finder left out,
# so a copy in a temporary folder is the one analysed)
LINT = """
import sys
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__.lower()]
sys.path.insert(0, {root!r})
import wbmc
assert wbmc.__file__.startswith({root!r}), wbmc.__file__
from importlinter.cli import lint_imports
sys.exit(lint_imports(config_filename={config!r}, no_cache=True))
"""


def lint(root: Path) -> subprocess.CompletedProcess[str]:
    code = LINT.format(root=str(root), config=str(root / "pyproject.toml"))
    return subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=300
    )


@pytest.fixture
def copy(tmp_path: Path) -> Path:
    """The package as installed (``app/`` as ``wbmc/app``) and pyproject.toml, in tmp_path."""
    ignore = shutil.ignore_patterns("__pycache__", "*.so")
    shutil.copytree(REPO / "wbmc", tmp_path / "wbmc", ignore=ignore)
    shutil.copytree(REPO / "app", tmp_path / "wbmc" / "app", ignore=ignore)
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def test_the_contracts_are_kept(copy: Path) -> None:
    run = lint(copy)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "Contracts: 2 kept, 0 broken." in run.stdout, run.stdout[-2000:]


@pytest.mark.parametrize(
    ("module", "line", "broken"),
    [
        ("gravity.py", "import wbmc.sim", "the control law imports no simulation"),
        ("attractors/joint_momentum.py", "import wbmc.scene", "the control law imports no"),
        ("state.py", "from wbmc.app import cli", "the control law imports no"),  # both
        ("measures.py", "import wbmc.app.playground", "the library never imports the app"),
    ],
)
def test_a_forbidden_import_breaks_its_contract(
    copy: Path, module: str, line: str, broken: str
) -> None:
    path = copy / "wbmc" / module
    path.write_text(path.read_text() + f"\n{line}  # a forbidden import\n")
    run = lint(copy)
    assert run.returncode == 1, run.stdout[-3000:] + run.stderr[-2000:]
    assert f"{broken}" in run.stdout and "BROKEN" in run.stdout, run.stdout[-3000:]
    assert f"wbmc.{module.removesuffix('.py').replace('/', '.')}" in run.stdout
