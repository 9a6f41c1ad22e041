"""``wbmc compare`` signalled while it merges the recordings (real processes, real signals).

The merge is the bundled ``rerun rrd merge``, a child process. To signal the command while it
runs, the child is a stand-in that runs the real merge and then waits like a long merge would
(``sleep``), after writing its pid to a file the test waits for. SIGINT, SIGTERM and SIGHUP: the
command says so in one line, exits 128 + the signal, leaves no child and no temp folder, and
removes every file it had not finished (the runs' ``.part.rrd``, the merge's output). SIGKILL
leaves no chance to clean up: the child dies with its parent, only files marked ``.part``
remain, and the next start's sweep removes the temp folder.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import psutil
from wbmc.app.recording import remove_stale_tmpdirs, rerun_cli_path

from tests.helpers import wait_for

REPO = Path(__file__).resolve().parents[1]
SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP", "SIGKILL")

STAND_IN = """#!/bin/sh
# the real merge, then a wait as long as a big file's merge
"{real}" "$@" || exit $?
echo $$ > "{mark}.tmp" && mv "{mark}.tmp" "{mark}"
exec sleep 600
"""

LAUNCH = """
import sys
import wbmc.app.recording
wbmc.app.recording.rerun_cli_path = lambda: {stand_in!r}
from wbmc.app.cli import main
sys.exit(main({argv!r}))
"""


def _running(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_a_signal_during_the_merge_leaves_no_child_no_temp_folder_no_partial_file(
    tmp_path: Path,
) -> None:
    real = rerun_cli_path()
    started = {}
    for name in SIGNALS:  # all four at once: their start-ups overlap
        base = tmp_path / name
        (base / "tmp").mkdir(parents=True)
        mark = base / "merging.pid"
        stand_in = base / "rerun"
        stand_in.write_text(STAND_IN.format(real=real, mark=mark))
        stand_in.chmod(0o755)
        argv = ["compare", "stand", "--out", str(base / "out"), "--duration", "0.05", "--quiet"]
        code = LAUNCH.format(stand_in=str(stand_in), argv=argv)
        proc = subprocess.Popen(
            [sys.executable, "-c", code],
            cwd=REPO,
            env={**os.environ, "TMPDIR": str(base / "tmp")},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        started[name] = (proc, base, mark)
    try:
        for name, (proc, base, mark) in started.items():
            wait_for(mark.exists, bool, 240, f"{name}: the merge's start")
            child = int(mark.read_text())
            assert child in {c.pid for c in psutil.Process(proc.pid).children()}
            assert list((base / "tmp").glob("wbmc-rerun-*")), "the merge's temp folder"
            proc.send_signal(getattr(signal, name))
            out, err = proc.communicate(timeout=60)
            sig = getattr(signal, name)
            left = sorted(p.name for p in (base / "out").iterdir())
            if name == "SIGKILL":
                assert proc.returncode == -sig
                wait_for(lambda c=child: _running(c), lambda r: not r, 30, "the orphaned merge")
                assert left and all(n.endswith(".part.rrd") for n in left), left
                assert "compare.json" not in left
                (folder,) = (base / "tmp").glob("wbmc-rerun-*")
                assert folder.name.startswith(f"wbmc-rerun-{proc.pid}-")
                assert remove_stale_tmpdirs(base / "tmp") == [folder]
                continue
            assert proc.returncode == 128 + sig, (name, proc.returncode, err)
            lines = err.strip().splitlines()
            assert len(lines) == 1 and f"interrupted ({name})" in lines[0], err
            assert "unfinished files" in lines[0] and "Traceback" not in err
            assert not _running(child), f"{name}: the merge child outlived wbmc"
            assert left == [], f"{name}: left in --out: {left}"
            assert list((base / "tmp").iterdir()) == [], f"{name}: temp folder left"
    finally:
        for proc, _, mark in started.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=30)
            if mark.exists() and _running(int(mark.read_text())):
                os.kill(int(mark.read_text()), signal.SIGKILL)
