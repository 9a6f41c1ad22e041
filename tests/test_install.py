"""The install without the compiled tick: it succeeds, the Python tick runs, and the user is
told which tick runs and how to get the compiled one.

The wheel is built the way `pip install` builds it (isolated build environment), with the
C++ build switched off (``-C cmake.define.WBMC_COMPILED=OFF``) in a build directory of its
own; it is installed to a folder, and a fresh interpreter imports the project from there with
``_wbmc_tick`` made unimportable (this venv has the compiled one).
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from wbmc import compiled

REPO = Path(__file__).resolve().parent.parent

# A fresh interpreter: the editable install's import hook and the compiled module removed.
PRELUDE = (
    "import sys\n"
    "sys.meta_path[:] = [f for f in sys.meta_path"
    " if not type(f).__module__.startswith('_editable')]\n"
    "sys.modules['_wbmc_tick'] = None  # as on a machine that could not build it\n"
)


@pytest.fixture(scope="module")
def installed_without_compiled(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("nocompiled")
    wheels, target = tmp / "wheels", tmp / "site"
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "-q",
            "--no-deps",
            "-w",
            str(wheels),
            "-C",
            "cmake.define.WBMC_COMPILED=OFF",
            "-C",
            f"build-dir={tmp / 'build'}",
            str(REPO),
        ],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = wheels.glob("wbmc-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "wbmc/compiled.py" in names and "wbmc/app/cli.py" in names  # the app, as wbmc.app
    assert not [n for n in names if n.startswith("app/")], names  # no top-level `app` module
    assert not [n for n in names if n.endswith((".so", ".pyd"))], names
    install = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(target),
            str(wheel),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    for data in ("assets", "scenes"):  # the checkout's data, beside the packages as in the repo
        (target / data).symlink_to(REPO / data)
    return target


def run_python(target: Path, code: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(target)}
    env.pop("WBMC_TICK", None)
    return subprocess.run(
        [sys.executable, "-c", PRELUDE + code],
        capture_output=True,
        text=True,
        cwd=target,
        env=env,
        timeout=300,
    )


@pytest.mark.slow  # the module's wheel build
def test_without_the_compiled_tick_the_python_tick_runs_and_says_so(
    installed_without_compiled: Path,
) -> None:
    res = run_python(
        installed_without_compiled,
        "import wbmc, wbmc.app.cli\n"
        f"assert wbmc.__file__.startswith({str(installed_without_compiled)!r}), wbmc.__file__\n"
        "from wbmc.scene import simulation_from_scene\n"
        "sim = simulation_from_scene('scenes/stand.toml')\n"
        "for _ in range(200):\n"
        "    assert sim.step() is not None\n"
        "print('TICK', sim.controller.tick_name)\n"
        "sys.exit(wbmc.app.cli.main(['info']))\n",
    )
    assert res.returncode == 0, res.stderr
    assert "TICK python (the compiled tick is not installed" in res.stdout
    info = [line for line in res.stdout.splitlines() if line.startswith("controller tick:")]
    assert info and "python" in info[0] and "pip install -e ." in info[0], res.stdout


@pytest.mark.slow  # the module's wheel build
def test_asking_for_the_compiled_tick_without_it_is_bad_input(
    installed_without_compiled: Path,
) -> None:
    res = run_python(
        installed_without_compiled,
        "import wbmc.app.cli\nsys.exit(wbmc.app.cli.main(['info', '--tick', 'compiled']))\n",
    )
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "--tick compiled" in res.stderr and "not installed" in res.stderr
    assert "Traceback" not in res.stderr


def test_ci_built_the_compiled_tick() -> None:
    """CI installs a compiler (.ci/run): there the compiled tick must exist, so that its
    equality tests (test_compiled.py) run instead of skipping."""
    if os.environ.get("WBMC_EXPECT_COMPILED") != "1":
        pytest.skip("WBMC_EXPECT_COMPILED is not set (set by .ci/run)")
    assert compiled.available(), compiled.IMPORT_ERROR
