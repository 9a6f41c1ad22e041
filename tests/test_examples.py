"""Every script of ``examples/`` runs (short settings, the venv's Python) and prints what its
docstring says it shows."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
# script -> (its arguments here, a line of its output)
RUNS = {
    "headless_run.py": (["--duration", "2.5"], "effort E when the WBMC took over"),
    "custom_attractor.py": (["--seconds", "0.8"], "torso_upright on : peak tilt rate"),
    "compare_two.py": (["--duration", "1.3"], "largest joint angle difference"),
    "tune_gains.py": ([], "best: {'mom_j.weight'"),
    "library_only.py": ([], "mom_j"),
}
ELSEWHERE = {"robot_view.py": "tests/test_scene_view.py::test_robot_view_example_runs"}


def run_example(name: str, *args: str, timeout: float = 300.0) -> str:
    """The example's standard output; asserted it exited 0."""
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=timeout,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return run.stdout


def test_every_example_is_run_by_a_test() -> None:
    scripts = {p.name for p in EXAMPLES.glob("*.py")}
    assert scripts == set(RUNS) | set(ELSEWHERE), scripts ^ (set(RUNS) | set(ELSEWHERE))


def test_every_example_says_what_it_shows_and_how_to_run_it() -> None:
    import ast

    for path in sorted(EXAMPLES.glob("*.py")):
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        assert doc and f"python examples/{path.name}" in doc, path.name


@pytest.mark.parametrize("name", sorted(RUNS))
def test_the_example_runs(name: str) -> None:
    args, expected = RUNS[name]
    out = run_example(name, *args)
    assert expected in out, out


def test_the_tuning_example_runs_its_spec_as_a_ray_study(tmp_path: Path) -> None:
    """``--ray``: the same spec through ``wbmc tune`` on a local Ray (10-25 s: Ray's start)."""
    out = run_example("tune_gains.py", "--ray", "--out", str(tmp_path), timeout=600.0)
    assert "2 trials (0 failed)" in out, out
    assert (tmp_path / "study" / "results.csv").is_file()
