"""A view is one file. The docs' example view (docs/add-view.md), dropped into a copy of the
repository with nothing else edited, appears in the page of a playground started from that copy
(a real browser reads its text, and the time in it advances)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from browser import chromium_page, free_port, wait_for_http
from wbmc.app.playground.views import view_classes

pytestmark = pytest.mark.browser  # every test here starts Chromium

REPO = Path(__file__).resolve().parent.parent
VIEW_PATH = "app/playground/views/probe.py"
DOCS_PAGE = "docs/add-view.md"  # the page "Adding a view"


def docs_view() -> str:
    """The docs page's code block whose first line names the view's path."""
    text = (REPO / DOCS_PAGE).read_text()
    for block in re.findall(r"```python\n(.*?)```", text, flags=re.S):
        if block.splitlines()[0].strip() == f"# {VIEW_PATH}":
            return block
    raise AssertionError(f"{DOCS_PAGE} has no python block starting with '# {VIEW_PATH}'")


def copy_repo(dest: Path) -> Path:
    ignore = shutil.ignore_patterns(".git", ".venv", "build", "runs", "__pycache__", "*.rrd")
    for name in ("wbmc", "scenes", "assets"):
        shutil.copytree(REPO / name, dest / name, ignore=ignore)
    shutil.copytree(REPO / "app", dest / "wbmc" / "app", ignore=ignore)  # installed as wbmc.app
    return dest


# Run the copy's code, not the editable install of this checkout (its finder comes first).
LAUNCH = """
import sys
sys.meta_path[:] = [f for f in sys.meta_path if "editable" not in type(f).__module__.lower()]
sys.path[:] = [p for p in sys.path if p.rstrip("/") != {repo!r}]
sys.path.insert(0, {root!r})
import wbmc.app
assert wbmc.app.__file__.startswith({root!r}), wbmc.app.__file__
from wbmc.app.cli import main
sys.exit(main(["playground", "--port", "{port}", "--rerun", "off"]))
"""


def test_the_docs_view_appears_from_one_added_file(tmp_path: Path) -> None:
    source = docs_view()
    assert "probe" not in {c.name for c in view_classes()}  # not in this checkout
    root = copy_repo(tmp_path / "repo")
    (root / "wbmc" / VIEW_PATH).write_text(source)  # the copy has the installed layout
    port = free_port()
    code = LAUNCH.format(repo=str(REPO), root=str(root), port=port)
    env = {**os.environ, "WBMC_LOOP_NICE": "0"}
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=root,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 90.0
        while True:  # up, or ended (then its output says why)
            try:
                wait_for_http(f"http://127.0.0.1:{port}", timeout=1.0)
                break
            except TimeoutError:
                assert proc.poll() is None, proc.communicate()[0].decode(errors="replace")[-3000:]
                assert time.monotonic() < deadline, "the playground of the copy did not start"
        with chromium_page(f"http://127.0.0.1:{port}") as page:
            probe = page.get_by_text(re.compile(r"Probe view: t = \d+\.\d\d s"))
            probe.first.wait_for(timeout=60_000)
            first = probe.first.inner_text()
            deadline = time.monotonic() + 30.0
            while probe.first.inner_text() == first and time.monotonic() < deadline:
                time.sleep(0.2)
            later = probe.first.inner_text()
        t0, t1 = (float(re.search(r"t = (\d+\.\d+)", s).group(1)) for s in (first, later))
        assert t1 > t0, (first, later)  # drawn from each snapshot: the sim time advances
    finally:
        proc.terminate()
        try:
            out, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, out.decode(errors="replace")[-2000:]
