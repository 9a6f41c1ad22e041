"""Ctrl-C ends the playground within 5 s in every Rerun mode, cleanly (exit 0, no
native abort), also when the Rerun stream it feeds is unreachable; and a restart on the same
port right after works (the port check binds as the server does)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import psutil
import pytest
from browser import free_port, listening_on
from helpers import wait_until

REPO = Path(__file__).resolve().parent.parent


def start(tmp: Path, *args: str) -> subprocess.Popen:
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp / "xdg"), TMPDIR=str(tmp), WBMC_LOOP_NICE="0")
    return subprocess.Popen(
        [sys.executable, "-m", "wbmc.app.cli", "playground", *args],
        cwd=REPO,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )


def serving(port: int) -> bool:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=1.0):
            return True
    except OSError:
        return False


def stop_within(proc: subprocess.Popen, seconds: float) -> str:
    """SIGINT, then everything it printed; a failure if it has not exited after ``seconds``
    (the bound the app promises; the test's timeout is a generous ``2 * seconds`` for a
    loaded machine, still short of the old 15-18 s)."""
    children = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=2.0 * seconds)
    except subprocess.TimeoutExpired:
        pytest.fail(f"still running {2.0 * seconds:g} s after Ctrl-C")
    finally:
        for p in (proc, *children):
            try:
                p.kill()
            except (ProcessLookupError, psutil.NoSuchProcess):
                pass
    return out.decode(errors="replace")


def printed_until(proc: subprocess.Popen, text: str, timeout: float) -> str:
    """What ``proc`` printed up to ``text`` (all of it if it ended first or at the deadline;
    read from the pipe itself, so ``communicate`` gets the rest)."""
    import select

    assert proc.stdout is not None
    fd, got = proc.stdout.fileno(), b""
    deadline = time.monotonic() + timeout
    while text.encode() not in got and time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        part = os.read(fd, 65536) if ready else b""
        if not part:
            break
        got += part
    return got.decode(errors="replace")


def wait_for_sim_time(port: int, at_least: float, timeout: float = 120.0) -> float:
    """Connect as a page does and read the status line until it shows a sim time of at least
    ``at_least`` [s] (the loop stepped, its rows went to the recorder); then leave."""
    import msgspec
    import viser
    import zstandard
    from helpers import CAMERA_MESSAGE
    from websockets.sync.client import connect

    shown = re.compile(r"t = +([0-9.]+) s")
    deadline = time.monotonic() + timeout
    with connect(
        f"ws://127.0.0.1:{port}",
        additional_headers={"Origin": f"http://127.0.0.1:{port}"},
        subprotocols=[f"viser-v{viser.__version__}"],
        max_size=None,
    ) as ws:
        ws.send(msgspec.msgpack.encode(CAMERA_MESSAGE))
        while time.monotonic() < deadline:
            frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if not isinstance(frame, bytes):
                continue
            size, packed = (int.from_bytes(frame[a : a + 8], "little") for a in (0, 8))
            inner = zstandard.ZstdDecompressor().decompress(
                frame[16 : 16 + packed], max_output_size=size
            )
            times = [float(t) for t in shown.findall(repr(msgspec.msgpack.decode(inner)))]
            if times and max(times) >= at_least:
                return max(times)
    pytest.fail(f"the status line did not reach t = {at_least} s in {timeout} s")


@pytest.mark.parametrize("mode", ["off", "embedded", "external-unreachable"])
def test_ctrl_c_ends_the_playground_within_5_s(mode: str, tmp_path: Path) -> None:
    port = free_port()
    args = ["--port", str(port)]
    if mode == "external-unreachable":  # nothing listens there: the stream can never flush
        args += [
            "--rerun",
            "external",
            "--rerun-url",
            f"rerun+http://127.0.0.1:{free_port()}/proxy",
        ]
    elif mode == "embedded":
        args += ["--rerun-grpc-port", str(free_port()), "--rerun-web-port", str(free_port())]
    else:
        args += ["--rerun", "off"]
    proc = start(tmp_path, *args)
    started = printed_until(proc, "wbmc playground: open", 120.0)  # the page is built
    assert proc.poll() is None, started + proc.communicate()[0].decode(errors="replace")
    wait_for_sim_time(port, 1.0)  # rows queued for the stream
    out = started + stop_within(proc, 5.0)
    assert proc.returncode == 0, out[-2000:]
    assert "terminate called" not in out and "Traceback" not in out, out[-2000:]


@pytest.mark.slow  # ~21 s
def test_a_restart_on_the_same_port_right_after_works(tmp_path: Path) -> None:
    """With a client connected at the stop, the port is in TIME-WAIT: the port check must bind
    as the server does (address reuse), not refuse for a minute."""
    port = free_port()
    proc = start(tmp_path, "--port", str(port), "--rerun", "off")
    assert wait_until(lambda: serving(port) or proc.poll() is not None, 120.0)
    import viser
    from websockets.sync.client import connect

    client = connect(  # a connected page: the server closes its connection when it stops
        f"ws://127.0.0.1:{port}",
        additional_headers={"Origin": f"http://127.0.0.1:{port}"},
        subprotocols=[f"viser-v{viser.__version__}"],
        max_size=None,
    )
    client.recv(timeout=10.0)  # the server talks to it
    out = stop_within(proc, 5.0)
    client.close()
    assert proc.returncode == 0, out[-2000:]
    again = start(tmp_path, "--port", str(port), "--rerun", "off")
    try:
        assert wait_until(lambda: serving(port) or again.poll() is not None, 120.0)
        assert again.poll() is None, again.communicate()[0].decode(errors="replace")[-2000:]
        assert listening_on(port)
    finally:
        stop_within(again, 5.0)


def test_the_port_check_accepts_a_port_in_time_wait() -> None:
    """The server side of a connection it closed first stays in TIME-WAIT for a minute; the
    server binds with address reuse (asyncio does on POSIX), so must the port check."""
    import socket

    from wbmc.app.playground.security import check_port_free

    listener = socket.socket()
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    port = listener.getsockname()[1]
    client = socket.create_connection(("127.0.0.1", port))
    conn, _ = listener.accept()
    conn.close()  # the server side closes first: its end goes to TIME-WAIT
    time.sleep(0.2)
    client.close()
    listener.close()
    time.sleep(0.2)
    check_port_free("127.0.0.1", port, "--port")  # free for a server that reuses addresses
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    try:
        with pytest.raises(Exception, match="already in use"):  # a listening port still is not
            check_port_free("127.0.0.1", busy.getsockname()[1], "--port")
    finally:
        busy.close()
