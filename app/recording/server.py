"""The Rerun server process: the bundled ``rerun`` CLI as a child serving gRPC and a web viewer.

Security: rerun-sdk 0.41's ``serve_grpc()`` and ``serve_web_viewer()`` listen on 0.0.0.0 with no
bind argument, so :class:`RerunServer` does not use them: it spawns the bundled ``rerun`` CLI
with ``--bind <host> --serve-web`` (gRPC proxy and web viewer, both on ``host``); the recorder
streams to it as a gRPC client. The child gets a private config dir in a temp folder, dies with
its parent on Linux (``PR_SET_PDEATHSIG``), and is stopped (its folder removed) by
:meth:`RerunServer.stop` or when the server object is garbage collected or the interpreter exits.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import weakref
from pathlib import Path
from typing import Any, NamedTuple
from urllib.parse import quote, urlsplit

_SERVER_LOG = "rerun-server.log"
_TMP_PREFIX = "wbmc-rerun-"


class ServeUrls(NamedTuple):
    """Where :meth:`Recorder.serve` serves: open ``web`` in a browser."""

    web: str
    grpc: str

    def at(self, host: str) -> ServeUrls:
        """The same servers under another host name (the one a browser used for the page)."""
        grpc_port = urlsplit(self.grpc).port
        web_port = urlsplit(self.web).port
        assert grpc_port is not None and web_port is not None
        return serve_urls(host, grpc_port, web_port)


def serve_urls(host: str, grpc_port: int, web_port: int) -> ServeUrls:
    """The URLs of a server on ``host`` (a wildcard bind address: this machine's loopback)."""
    h = _fmt_host(connect_host(host))
    grpc_url = f"rerun+http://{h}:{grpc_port}/proxy"
    return ServeUrls(web=f"http://{h}:{web_port}/?url={quote(grpc_url, safe='')}", grpc=grpc_url)


def connect_host(host: str) -> str:
    """Where to connect to a server bound to ``host``: a wildcard (every interface) is reached
    on loopback, anything else as is."""
    bare = host.strip("[]")
    if bare in ("0.0.0.0", ""):
        return "127.0.0.1"
    return "::1" if bare == "::" else host


def _fmt_host(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def _free_port(host: str) -> int:
    """A currently free TCP port on ``host`` (the OS picks; a small race is accepted)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _port_open(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.2):
            return True
    except OSError:
        return False


def rerun_cli_path() -> str:
    """The bundled ``rerun`` executable (the binary itself, not the Python wrapper script)."""
    import importlib.util

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        exe = Path(spec.origin).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
        if exe.exists():
            return str(exe)
    found = shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("the rerun CLI was not found (is rerun-sdk installed?)")
    return found


def rerun_cli_env(config_home: str | os.PathLike[str]) -> dict[str, str]:
    """Environment for the rerun CLI with a private config dir, analytics disabled there.

    A first run of the CLI prints (and may wait on) an analytics notice; a private
    ``XDG_CONFIG_HOME`` in which ``rerun analytics disable`` already ran avoids it and leaves the
    user's own rerun config alone.
    """
    env = dict(os.environ)
    env["XDG_CONFIG_HOME"] = str(config_home)
    config = Path(config_home) / "rerun" / "analytics.json"
    if not config.exists():
        subprocess.run(
            [rerun_cli_path(), "analytics", "disable"],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=30,
            check=False,
        )
    return env


def stop_process(proc: subprocess.Popen[bytes], timeout: float = 5.0) -> None:
    """SIGTERM, then SIGKILL after ``timeout`` s; returns once the child is reaped."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=timeout)


def _prctl() -> Any:
    """libc's prctl, looked up in the parent (the child between fork and exec only calls it)."""
    import ctypes

    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _prctl() if sys.platform.startswith("linux") else None
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the rerun child, before exec (Linux): SIGTERM when the parent dies, even by SIGKILL."""
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, 15, 0, 0, 0)  # 15 = SIGTERM


def die_with_parent_preexec() -> Any:
    """The ``preexec_fn`` for a child that must not outlive this process (``None`` where the
    platform has no parent-death signal)."""
    return _die_with_parent if _PRCTL is not None else None


def tmpdir_prefix() -> str:
    """The prefix of this process's temp folders, ``wbmc-rerun-<pid>-``: the one
    :func:`remove_stale_tmpdirs` matches once the process is gone."""
    return f"{_TMP_PREFIX}{os.getpid()}-"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_tmpdirs(
    root: str | os.PathLike[str] | None = None, prefix: str = _TMP_PREFIX
) -> list[Path]:
    """Remove the temp folders ``<prefix><pid>-...`` (rerun servers' by default) whose process
    is gone (killed with SIGKILL, which leaves no chance to clean up); returns those removed."""
    removed = []
    for path in Path(root or tempfile.gettempdir()).glob(f"{prefix}*"):
        pid_text = path.name[len(prefix) :].split("-", 1)[0]
        if path.is_dir() and pid_text.isdigit() and not _pid_alive(int(pid_text)):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def _cleanup(proc_box: list[subprocess.Popen[bytes]], tmpdir: str | None) -> None:
    """Finalizer: stop the server child and remove its temp dir."""
    for proc in proc_box:
        stop_process(proc)
    proc_box.clear()
    if tmpdir is not None:
        shutil.rmtree(tmpdir, ignore_errors=True)


class RerunServer:
    """One ``rerun --serve-web`` child listening on one host only; nothing runs until
    :meth:`start`."""

    def __init__(self) -> None:
        self._proc_box: list[subprocess.Popen[bytes]] = []
        self._tmpdir: str | None = None
        self._finalizer = weakref.finalize(self, _cleanup, self._proc_box, None)

    @property
    def pid(self) -> int | None:
        """PID of the running child (``None`` if none is running)."""
        return self._proc_box[0].pid if self._proc_box else None

    def start(
        self,
        host: str = "127.0.0.1",
        grpc_port: int | None = 9876,
        web_port: int | None = 9090,
        *,
        server_memory_limit: str = "1GiB",
        timeout: float = 20.0,
    ) -> ServeUrls:
        """Spawn ``rerun --bind <host> --serve-web --port <grpc_port> --web-viewer-port
        <web_port>`` (a gRPC proxy that buffers up to ``server_memory_limit`` for late viewers,
        plus the web viewer's HTTP server) and wait up to ``timeout`` s until both ports accept
        connections. A port of ``None`` or 0 picks a free one.

        Returns:
            the URLs: ``web`` (open it in a browser) and ``grpc`` (for a native viewer:
            ``rerun <grpc>``, and what the recorder streams to).
        """
        grpc_port = grpc_port or _free_port(host)
        web_port = web_port or _free_port(host)
        if grpc_port == web_port:
            raise ValueError("grpc_port and web_port must differ")
        reach = connect_host(host)
        for port in (grpc_port, web_port):
            if _port_open(reach, port):
                raise OSError(f"port {port} on {host} is already in use")
        if self._tmpdir is None:
            remove_stale_tmpdirs()
            self._tmpdir = tempfile.mkdtemp(prefix=tmpdir_prefix())
            self._finalizer.detach()
            self._finalizer = weakref.finalize(self, _cleanup, self._proc_box, self._tmpdir)
        env = rerun_cli_env(Path(self._tmpdir) / "config")
        cmd = [
            rerun_cli_path(),
            "--bind",
            host,
            "--serve-web",
            "--port",
            str(grpc_port),
            "--web-viewer-port",
            str(web_port),
            "--server-memory-limit",
            server_memory_limit,
        ]
        log_path = Path(self._tmpdir) / _SERVER_LOG
        with open(log_path, "wb") as log:
            proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                preexec_fn=die_with_parent_preexec(),
                start_new_session=True,  # a Ctrl-C in the terminal goes to the app, which stops it
            )
        self._proc_box.append(proc)
        deadline = time.monotonic() + timeout
        while not (_port_open(reach, grpc_port) and _port_open(reach, web_port)):
            if proc.poll() is not None or time.monotonic() > deadline:
                stop_process(proc)
                self._proc_box.remove(proc)
                tail = log_path.read_text(errors="replace")[-2000:]
                raise RuntimeError(f"the rerun server did not start ({cmd}):\n{tail}")
            time.sleep(0.05)
        return serve_urls(host, grpc_port, web_port)

    def stop(self) -> None:
        """Stop the child (SIGTERM, then SIGKILL after 5 s) and remove its temp folder.
        Idempotent; :meth:`start` may run again after it."""
        self._finalizer()
        self._tmpdir = None
        self._finalizer = weakref.finalize(self, _cleanup, self._proc_box, None)
