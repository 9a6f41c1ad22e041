"""What the web app defends: taken ports, other pages' websockets, who may connect, and what a
connected client may send.

- :func:`check_port_free`: a taken port is an error naming the option (viser would otherwise
  move to the next free port and the user would open the wrong page).
- :func:`serve_viser`: the viser server behind a gate at the websocket handshake (HTTP 403):

  * **Origin.** A browser page of another origin may not connect (any page open in the user's
    browser could otherwise drive the robot: cross-site websocket hijacking). Accepted: no
    ``Origin`` (not a browser page), the page's own origins on the bound host and port, the
    ``allowed_origins`` (like Jupyter's ``allow_origin``), and, when a token is required, an
    ``Origin`` whose host:port is the request's ``Host`` (the page the browser opened, e.g. by
    IP address; a DNS-rebinding page passes this but has no token).
  * **Tokens, as Jupyter does it** (:class:`Access`). Beyond loopback a token is required from
    every request (the page, under any spelling of its path, and every websocket), loopback
    clients included: given in the query (``?token=``) or in the cookie ``wbmc_token_<port>``
    the page request ``/?token=...`` sets (viser's page opens its websocket without the
    page's query). Compared with :func:`hmac.compare_digest`. The view
    token's clients see everything and change nothing.
  * **One value per header.** A request naming ``Host``, ``Origin``, ``Cookie`` (or another of
    :data:`SINGLE_HEADERS`) twice is refused (HTTP 400), as is any other header read as one
    value and given twice.

- :class:`ClientInput` (every websocket's reader, in viser's event loop): each client's input
  is bounded. Frames are read at most ``READ_RATE_HZ`` (beyond it the client waits: TCP
  back-pressure, no CPU or memory spent); a client held at that ceiling for ``FLOOD_CLOSE_S``
  (never ``QUIET_S`` without frames waiting to be read) is cut off. What is read reaches the
  app at most ``DISPATCH_RATE_HZ`` (burst ``DISPATCH_BURST``): GUI values, the camera and
  gizmo drags coalesce per element (the latest value wins, delivered every
  ``FLUSH_PERIOD_S``), anything else over the rate is dropped with one notice. Malformed input
  (a text frame, undecodable bytes, a GUI update of anything but a value, a value the control
  cannot take) is one log line per client and kind, never a traceback. A view-only client's
  changes are dropped (one notice; a moved control shows the value in use again). No client
  may ask for viser's public share link.

The viser internals this needs (its websocket reader, the connection behind it, GUI handles by
uuid) are reached through :mod:`wbmc.app.viser_internals` only, checked before the server starts.
"""

from __future__ import annotations

import asyncio
import http
import logging
import os
import re
import secrets
import socket
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from http.cookies import CookieError, SimpleCookie
from typing import Any
from urllib.parse import parse_qs, urlsplit

import viser
import websockets.asyncio.server as ws_server
from wbmc.app.playground.access import FULL, VIEW, Access, check_token, is_loopback  # noqa: F401
from wbmc.app.viser_internals import (
    check_installed,
    check_server,
    connection_parts,
    gui_input_handles,
    install_message_consumer,
    is_button,
    message_consumer,
)
from websockets.datastructures import MultipleValuesError

log = logging.getLogger(__name__)

_PATCH_LOCK = threading.Lock()
_ROLE_ATTR = "_wbmc_role"  # set on a websockets ServerConnection by the gate
_GATE_ATTR = "_wbmc_gate"
_BROWSER_ATTR = "_wbmc_browser"  # the browser's cookie id (a classroom's seats), or None
_BROWSER_ID_RE = re.compile(r"[A-Za-z0-9_-]{16,64}")

READ_RATE_HZ = 500.0  # frames read per client and second (beyond: TCP back-pressure)
READ_BURST = 500.0
FLOOD_CLOSE_S = 5.0  # a client held at the read ceiling this long is cut off
QUIET_S = 0.5  # ... unless it had nothing waiting to be read for this long in between
DISPATCH_RATE_HZ = 200.0  # messages handed to the app per client and second
DISPATCH_BURST = 400.0
FLUSH_PERIOD_S = 0.02  # coalesced values reach the app at most this often (50 Hz)
MAX_PENDING = 64  # coalesced elements waiting per client (more: dropped)
# what a view-only client may send: its own camera and answers to the server's requests
VIEW_ALLOWED = frozenset(
    {
        "ViewerCameraMessage",
        "GetRenderResponseMessage",
        "LocalStorageGetItemResponseMessage",
        "FileTransferPartAck",
    }
)
# never from any client: the app offers no public share link (a tunnel to viser's servers)
REFUSED = frozenset({"ShareUrlRequest", "ShareUrlDisconnect"})
# a request giving one of these twice is refused (HTTP 400): which one the gate checked and
# which one the server then used could differ
SINGLE_HEADERS = ("Host", "Origin", "Cookie", "Upgrade", "Sec-WebSocket-Key", "Accept-Encoding")


class PortInUse(OSError):
    """A port the app must listen on is taken (by another program or an earlier run)."""


def check_port_free(host: str, port: int | None, option: str) -> None:
    """Raise :class:`PortInUse` naming ``option`` if ``host:port`` cannot be bound now."""
    if not port:
        return
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        if os.name == "posix":  # as the server binds (asyncio): a port in TIME-WAIT is free
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, int(port)))
        except OSError as exc:
            raise PortInUse(
                f"{option} {port}: {host}:{port} is already in use ({exc.strerror}); "
                f"stop the program using it or pass another {option}"
            ) from None


def is_wildcard(host: str) -> bool:
    """True for an every-interface bind address (``0.0.0.0``, ``::``)."""
    return host.strip("[]") in ("0.0.0.0", "::", "")


def page_origins(host: str, port: int) -> list[str | re.Pattern[str] | None]:
    """The origins of the playground's own page: its host and port under the names a browser
    may use for it (loopback: 127.0.0.1, localhost, [::1]); None: no Origin header."""
    names = {host}
    if is_loopback(host) or is_wildcard(host):
        names |= {"127.0.0.1", "localhost", "::1"}
    if is_wildcard(host):  # exposed on purpose: the machine's own names too
        names |= {socket.gethostname(), socket.getfqdn()}
    out: list[str | re.Pattern[str] | None] = [None]
    for name in sorted(names):
        shown = f"[{name}]" if ":" in name else name
        out += [f"http://{shown}:{port}", f"https://{shown}:{port}"]
    return out


def _cookie(header: str | None, name: str) -> str | None:
    """The value of cookie ``name`` in a ``Cookie`` header (None: absent or unreadable)."""
    cookies: SimpleCookie = SimpleCookie()
    try:
        cookies.load(header or "")
    except CookieError:
        return None
    morsel = cookies.get(name)
    return morsel.value if morsel is not None else None


# ------------------------------------------------------------------------------- the gate
class Gate:
    """The handshake check (viser's ``process_request``, wrapped) and the server's clients'
    shared state (the viser server, set once it runs)."""

    def __init__(
        self,
        host: str,
        port: int,
        access: Access,
        allowed: Sequence[str],
        browser_cookie: bool = False,
    ) -> None:
        self.access = access
        self.cookie = f"wbmc_token_{port}"
        # with ``browser_cookie`` the page sets this cookie (a random id) in each browser: a
        # reload's websocket says which browser it is (a classroom gives it its robot back)
        self.browser_cookie = f"wbmc_browser_{port}" if browser_cookie else None
        self.origins = {o for o in page_origins(host, port) if isinstance(o, str)} | set(allowed)
        self.viser: viser.ViserServer | None = None
        self.view_only_clients: set[int] = set()  # full-token clients made view-only (by id)

    def presented(self, path: str, cookie_header: str | None) -> str | None:
        """The token a request carries: ``?token=`` first, else the cookie."""
        query = parse_qs(urlsplit(path).query).get("token")
        if query:
            return query[-1]
        return _cookie(cookie_header, self.cookie)

    def browser(self, cookie_header: str | None) -> str | None:
        """The browser id a request's cookie carries (None: none, or not one this gate set)."""
        if self.browser_cookie is None:
            return None
        value = _cookie(cookie_header, self.browser_cookie)
        return value if value is not None and _BROWSER_ID_RE.fullmatch(value) else None

    def origin_ok(self, origin: str | None, host_header: str | None) -> bool:
        if origin is None or origin in self.origins:
            return True
        if self.access.token is None or not host_header:
            return False
        return urlsplit(origin).netloc.lower() == host_header.lower()  # the page's own origin

    def wrap(self, inner: Callable[..., Any] | None) -> Callable[..., Any]:
        def process_request(connection: Any, request: Any) -> Any:
            twice = [n for n in SINGLE_HEADERS if len(request.headers.get_all(n)) > 1]
            if twice:  # which one counts is ambiguous (and reading it raised: HTTP 500)
                return connection.respond(
                    http.HTTPStatus.BAD_REQUEST, f"Header given twice: {', '.join(twice)}\n"
                )
            try:
                return gated(connection, request)
            except MultipleValuesError as exc:  # any other header read as one value
                return connection.respond(
                    http.HTTPStatus.BAD_REQUEST, f"Header given twice: {exc}\n"
                )

        def gated(connection: Any, request: Any) -> Any:
            headers = request.headers
            presented = self.presented(request.path, headers.get("Cookie"))
            role = self.access.role(presented)
            if headers.get("Upgrade", "").lower() == "websocket":
                if not self.origin_ok(headers.get("Origin"), headers.get("Host")):
                    return connection.respond(http.HTTPStatus.FORBIDDEN, "Forbidden origin\n")
                if role is None:
                    return connection.respond(
                        http.HTTPStatus.FORBIDDEN,
                        "A token is required: open the link wbmc playground printed\n",
                    )
                setattr(connection, _ROLE_ATTR, role)
                setattr(connection, _GATE_ATTR, self)
                setattr(connection, _BROWSER_ATTR, self.browser(headers.get("Cookie")))
                return inner(connection, request) if inner is not None else None
            if role is None:  # nothing is served without the token, whatever the path says
                return connection.respond(
                    http.HTTPStatus.FORBIDDEN,
                    "This playground needs its token: open the link wbmc playground printed "
                    "(http://HOST:PORT/?token=...)\n",
                )
            response = inner(connection, request) if inner is not None else None
            in_query = parse_qs(urlsplit(request.path).query).get("token")
            if response is not None and self.access.token is not None and role and in_query:
                response.headers["Set-Cookie"] = (
                    f"{self.cookie}={presented}; Path=/; HttpOnly; SameSite=Strict"
                )
            if response is not None and self.browser_cookie is not None:
                if self.browser(headers.get("Cookie")) is None:  # this browser's id, once
                    response.headers["Set-Cookie"] = (
                        f"{self.browser_cookie}={secrets.token_urlsafe(18)}; Path=/; HttpOnly; "
                        "SameSite=Strict"
                    )
            return response

        return process_request


@contextmanager
def _gate_new_servers(gate: Gate) -> Iterator[None]:
    """While inside, websockets servers started by this process check the handshake with
    ``gate`` (around viser's own page server)."""
    original = ws_server.serve

    def serve(*args: Any, **kwargs: Any) -> Any:
        kwargs["process_request"] = gate.wrap(kwargs.get("process_request"))
        return original(*args, **kwargs)

    with _PATCH_LOCK:
        ws_server.serve = serve  # type: ignore[misc, assignment]
        try:
            yield
        finally:
            ws_server.serve = original  # type: ignore[misc]


def serve_viser(
    host: str,
    port: int,
    allowed_origins: Sequence[str] = (),
    verbose: bool = False,
    access: Access | None = None,
    browser_cookie: bool = False,
) -> viser.ViserServer:
    """A viser server on exactly ``host:port`` behind the gate (origins, ``access``), whose
    clients' input is bounded (:class:`ClientInput`); with ``browser_cookie`` each browser
    gets an id cookie (:func:`browser_id`).

    Raises:
        PortInUse: the port was taken (viser moved to another one: it is stopped again).
        ViserInternalsChanged: the installed viser lacks a private part the app relies on
            (:mod:`wbmc.app.viser_internals`).
    """
    check_installed()
    _install_consumer()
    gate = Gate(host, port, access or Access(), allowed_origins, browser_cookie)
    with _gate_new_servers(gate):
        server = viser.ViserServer(host=host, port=port, verbose=verbose)  # starts serving
    try:
        check_server(server)
    except BaseException:
        server.stop()
        raise
    gate.viser = server
    server._wbmc_gate = gate  # type: ignore[attr-defined]  # (gate_of)
    if port and server.get_port() != port:
        server.stop()
        raise PortInUse(f"--port {port}: {host}:{port} is already in use; pass another --port")
    return server


# -------------------------------------------------------------------------- client input
class TokenBucket:
    """``rate_hz`` tokens a second, at most ``burst`` saved up (starts full)."""

    def __init__(self, rate_hz: float, burst: float) -> None:
        self.rate_hz, self.burst = rate_hz, burst
        self.level, self._t = burst, time.monotonic()

    def _refill(self) -> None:
        now = time.monotonic()
        self.level = min(self.burst, self.level + (now - self._t) * self.rate_hz)
        self._t = now

    def take(self) -> bool:
        self._refill()
        if self.level < 1.0:
            return False
        self.level -= 1.0
        return True

    def wait_s(self) -> float:
        """Seconds until a token is there (0: now)."""
        self._refill()
        return 0.0 if self.level >= 1.0 else (1.0 - self.level) / self.rate_hz


def _coalesce_key(message: Any) -> tuple[str, ...] | None:
    """Messages of which only the latest per key matters (a value, a pose), else None."""
    kind = type(message).__name__
    if kind == "GuiUpdateMessage":
        return (kind, message.uuid)
    if kind == "ViewerCameraMessage":
        return (kind,)
    if kind == "TransformControlsUpdateMessage":
        return (kind, str(message.name), str(message.owner))
    return None


def _clip(exc: Exception) -> str:
    """An exception's text for one log line: escaped (a client's bytes never start a line of
    their own) and short."""
    text = f"{type(exc).__name__}: {exc}"
    return text.encode("unicode_escape").decode("ascii")[:160]


class ClientInput:
    """One websocket's reader (in place of viser's own): read within the
    rate, refuse what the client may not send, coalesce, hand the rest to viser's handlers."""

    def __init__(self, websocket: Any, handle_message: Callable[[Any], None], cls: Any) -> None:
        self.ws, self._cls = websocket, cls
        self._parts = connection_parts(handle_message)  # (a changed viser: a clear error)
        self._conn = self._parts.connection
        self.client_id = self._parts.client_id
        self.gate: Gate = getattr(websocket, _GATE_ATTR)
        self._view_token = getattr(websocket, _ROLE_ATTR, FULL) == VIEW
        self.reads = TokenBucket(READ_RATE_HZ, READ_BURST)
        self.dispatches = TokenBucket(DISPATCH_RATE_HZ, DISPATCH_BURST)
        self.pending: dict[tuple[str, ...], Any] = {}
        self.dropped = 0
        self._logged: set[str] = set()
        self._noticed: set[str] = set()
        self._ceiling_since: float | None = None
        self._quiet_since: float | None = None
        self._next_flush = 0.0
        peer = getattr(websocket, "remote_address", None)
        self._who = f"client {self.client_id} ({peer[0] if peer else '?'})"

    async def run(self) -> None:
        while True:
            wait = self.reads.wait_s()
            if wait > 0.0:  # at the ceiling: leave the rest in the socket (back-pressure)
                now = time.monotonic()
                self._ceiling_since = self._ceiling_since or now
                if now - self._ceiling_since >= FLOOD_CLOSE_S:
                    self._close_flooder()
                    await self.ws.recv()  # raises ConnectionClosed, which viser expects
                await self._flush_due()
                await asyncio.sleep(max(wait, 0.005))
                continue
            self._note_quiet()
            timeout = max(0.0, self._next_flush - time.monotonic()) if self.pending else None
            try:
                async with asyncio.timeout(timeout):
                    raw = await self.ws.recv()
            except TimeoutError:
                await self._flush_due()
                continue
            self.reads.take()
            message = self._decode(raw)
            if message is not None:
                await self._accept(message)
            await self._flush_due()

    @property
    def view_only(self) -> bool:
        """A view-only link's client, or one the app made view-only (a classroom's copy)."""
        return self._view_token or self.client_id in self.gate.view_only_clients

    def _note_quiet(self) -> None:
        """A client with nothing waiting to be read for ``QUIET_S`` is not flooding (any
        more): its time at the ceiling starts again."""
        now = time.monotonic()
        if self._client_ahead():
            self._quiet_since = None
        elif self._quiet_since is None:
            self._quiet_since = now
        elif now - self._quiet_since >= QUIET_S:
            self._ceiling_since = None

    def _client_ahead(self) -> bool:
        """Whether frames the client sent wait to be read (it sends faster than it is read);
        without websockets' queue to look at: whether the burst has not refilled."""
        queued = getattr(getattr(self.ws, "recv_messages", None), "frames", None)
        if queued is None:
            return self.reads.level < READ_BURST - 1.0
        return len(queued) > 0

    def _decode(self, raw: Any) -> Any:
        if not isinstance(raw, bytes):
            self._once("text frame", "sent a text frame (the page sends binary frames only)")
            return None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")  # viser warns on a wrong tuple length
                return self._cls.deserialize(raw)
        except Exception as exc:
            kind = f"undecodable {type(exc).__name__}"
            self._once(kind, f"sent an undecodable frame: {_clip(exc)}")
            return None

    async def _accept(self, message: Any) -> None:
        kind = type(message).__name__
        if kind in REFUSED:
            self._once(kind, f"sent {kind}, refused (this app offers no share link)")
            return
        if self.view_only and kind not in VIEW_ALLOWED:
            self._refuse_view(message)
            return
        if kind == "GuiUpdateMessage" and not (
            isinstance(message.uuid, str)
            and isinstance(message.updates, dict)
            and set(message.updates) == {"value"}
        ):
            self._once("gui fields", "sent a GUI update of something other than a value")
            return
        key = _coalesce_key(message)
        if key is not None and (key in self.pending or len(self.pending) < MAX_PENDING):
            self.pending[key] = message  # the latest value wins
            return
        if key is None:
            await self._flush_due(now=True)  # what came before it first
            if not self.pending and self.dispatches.take():
                await self._dispatch(message)
                return
        self.dropped += 1
        self._once("rate", f"over {DISPATCH_RATE_HZ:.0f} messages/s: the excess is dropped")
        self._notify(
            "rate",
            "Too many messages",
            f"this browser sends over {DISPATCH_RATE_HZ:.0f} messages/s; the excess is dropped",
        )

    async def _flush_due(self, now: bool = False) -> None:
        """Dispatch the coalesced messages (each element's latest) when ``FLUSH_PERIOD_S`` has
        passed since the last flush (or ``now``), as far as the rate allows."""
        if not self.pending or (not now and time.monotonic() < self._next_flush):
            return
        self._next_flush = time.monotonic() + FLUSH_PERIOD_S
        while self.pending and self.dispatches.take():
            await self._dispatch(self.pending.pop(next(iter(self.pending))))

    async def _dispatch(self, message: Any) -> None:
        """viser's handlers for ``message`` (the server's, then the connection's), awaited
        here: one client's messages are handled in order, never piling up as tasks."""
        try:
            await self._parts.dispatch(message)
        except Exception as exc:
            kind = type(message).__name__
            self._once(f"bad {kind} {type(exc).__name__}", f"sent a {kind} refused: {_clip(exc)}")

    def _refuse_view(self, message: Any) -> None:
        self._once("view-only", "view-only: its changes are refused")
        self._notify(
            "view-only", "View-only link", "this link shows the playground; changes are not applied"
        )
        if type(message).__name__ != "GuiUpdateMessage":
            return
        server = self.gate.viser
        handle = gui_input_handles(server.gui).get(message.uuid) if server else None
        client = server.get_clients().get(self.client_id) if server else None
        if handle is None and client is not None:  # a control of this browser's own page
            handle = gui_input_handles(client.gui).get(message.uuid)
        if handle is None or is_button(handle):
            return
        shown = type(message)(uuid=message.uuid, updates={"value": handle.value})
        try:  # this browser shows the value in use again
            self._conn.queue_message(shown)
        except Exception as exc:  # a client that just left
            log.debug("revert for %s: %s", self._who, exc)

    def _close_flooder(self) -> None:
        """Drop the connection at once (a closing handshake would keep reading the flood)."""
        self._once("flood", f"over {READ_RATE_HZ:.0f} frames/s for {FLOOD_CLOSE_S:.0f} s: cut off")
        self.ws.transport.abort()

    def _once(self, kind: str, text: str) -> None:
        """One log line per client and kind of problem."""
        if kind not in self._logged and len(self._logged) < 32:
            self._logged.add(kind)
            log.warning("%s %s; further ones are not logged", self._who, text)

    def _notify(self, kind: str, title: str, body: str) -> None:
        """One notice per kind to this client's browser."""
        server = self.gate.viser
        client = server.get_clients().get(self.client_id) if server is not None else None
        if client is None or kind in self._noticed:
            return
        self._noticed.add(kind)
        try:
            client.add_notification(title, body, auto_close_seconds=8.0, color="yellow")
        except Exception as exc:  # a client that just left
            log.debug("notice for %s: %s", self._who, exc)


_ORIGINAL_CONSUMER = message_consumer()  # viser's own (before any install)


async def _guarded_consumer(websocket: Any, handle_message: Any, message_class: Any) -> None:
    if getattr(websocket, _GATE_ATTR, None) is None:  # a server serve_viser did not start
        await _ORIGINAL_CONSUMER(websocket, handle_message, message_class)
        return
    await ClientInput(websocket, handle_message, message_class).run()


def _install_consumer() -> None:
    """Every viser websocket of this process is read by :class:`ClientInput` (connections
    the gate did not see keep viser's reader)."""
    with _PATCH_LOCK:
        install_message_consumer(_guarded_consumer)
