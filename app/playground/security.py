"""What a loopback web app still has to defend: taken ports and other pages' websockets.

- :func:`check_port_free`: a taken port is an error naming the option (viser would otherwise
  move to the next free port and the user would open the wrong page).
- :func:`serve_viser`: the viser server, refusing websocket handshakes whose ``Origin`` is not
  the page's own (any page open in the user's browser could otherwise connect to the loopback
  server and drive the robot: cross-site websocket hijacking). The page's own origin on the
  bound host and port is allowed, as are clients that send no ``Origin`` (not a browser page);
  ``allowed_origins`` adds more, like Jupyter's ``allow_origin`` and Bokeh's
  ``--allow-websocket-origin``. The check is websockets' own ``origins`` option (a 403 at the
  handshake), passed to the server viser starts.
"""

from __future__ import annotations

import re
import socket
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import viser
import websockets.asyncio.server as ws_server

_PATCH_LOCK = threading.Lock()


class PortInUse(OSError):
    """A port the app must listen on is taken (by another program or an earlier run)."""


def check_port_free(host: str, port: int | None, option: str) -> None:
    """Raise :class:`PortInUse` naming ``option`` if ``host:port`` cannot be bound now."""
    if not port:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, int(port)))
        except OSError as exc:
            raise PortInUse(
                f"{option} {port}: {host}:{port} is already in use ({exc.strerror}); "
                f"stop the program using it or pass another {option}"
            ) from None


def page_origins(host: str, port: int) -> list[str | re.Pattern[str] | None]:
    """The origins of the playground's own page: its host and port under the names a browser
    may use for it (loopback: 127.0.0.1, localhost, [::1]); None: no Origin header."""
    names = {host}
    if host in ("127.0.0.1", "localhost", "::1", "0.0.0.0", "::"):
        names |= {"127.0.0.1", "localhost", "::1"}
    if host in ("0.0.0.0", "::"):  # exposed on purpose: the machine's own names too
        names |= {socket.gethostname(), socket.getfqdn()}
    out: list[str | re.Pattern[str] | None] = [None]
    for name in sorted(names):
        shown = f"[{name}]" if ":" in name else name
        out += [f"http://{shown}:{port}", f"https://{shown}:{port}"]
    return out


@contextmanager
def _origins_for_new_servers(origins: Sequence[str | re.Pattern[str] | None]) -> Iterator[None]:
    """While inside, websockets servers started by this process check ``origins``."""
    original = ws_server.serve

    def serve(*args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("origins", list(origins))
        return original(*args, **kwargs)

    with _PATCH_LOCK:
        ws_server.serve = serve  # type: ignore[misc, assignment]
        try:
            yield
        finally:
            ws_server.serve = original  # type: ignore[misc]


def serve_viser(
    host: str, port: int, allowed_origins: Sequence[str] = (), verbose: bool = False
) -> viser.ViserServer:
    """A viser server on exactly ``host:port`` that refuses cross-origin websockets.

    Raises:
        PortInUse: the port was taken (viser moved to another one: it is stopped again).
    """
    origins = [*page_origins(host, port), *allowed_origins]
    with _origins_for_new_servers(origins):
        server = viser.ViserServer(host=host, port=port, verbose=verbose)  # starts serving
    if port and server.get_port() != port:
        server.stop()
        raise PortInUse(f"--port {port}: {host}:{port} is already in use; pass another --port")
    return server
