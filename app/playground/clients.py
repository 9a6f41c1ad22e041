"""What the server knows of a connected browser, read from its websocket (viser keeps the
connections, :func:`wbmc.app.viser_internals.live_connection`; the gate of
:mod:`wbmc.app.playground.security` marked each at its handshake)."""

from __future__ import annotations

from urllib.parse import urlsplit

import viser
from wbmc.app.playground.security import _BROWSER_ATTR, _ROLE_ATTR, Gate
from wbmc.app.viser_internals import live_connection


def browser_id(server: viser.ViserServer, client_id: int) -> str | None:
    """The id the page's cookie gives the browser of ``client_id`` (a server started with
    ``browser_cookie``; None otherwise, or for a first visit without cookies)."""
    conn = live_connection(server, client_id)
    return getattr(conn, _BROWSER_ATTR, None) if conn is not None else None


def gate_of(server: viser.ViserServer) -> Gate | None:
    """The gate :func:`serve_viser` put in front of ``server`` (None: another server)."""
    return getattr(server, "_wbmc_gate", None)


def client_role(server: viser.ViserServer, client_id: int) -> str | None:
    """FULL or VIEW: what the token of ``client_id``'s websocket allows (None: unknown)."""
    conn = live_connection(server, client_id)
    return getattr(conn, _ROLE_ATTR, None) if conn is not None else None


def browser_host(server: viser.ViserServer, client_id: int) -> str | None:
    """The host name the browser of ``client_id`` used for the page (its websocket's ``Host``
    header, without the port), or None if unknown."""
    conn = live_connection(server, client_id)
    host_header = conn.request.headers.get("Host") if conn and conn.request else None
    return urlsplit(f"//{host_header}").hostname if host_header else None
