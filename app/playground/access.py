"""Who may connect: the tokens, as Jupyter does it (see :mod:`wbmc.app.playground.security`)."""

from __future__ import annotations

import hmac
import ipaddress
import re
import secrets
from dataclasses import dataclass

FULL, VIEW = "full", "view"
_TOKEN_RE = re.compile(r"[A-Za-z0-9_.~-]{8,256}")


def is_loopback(host: str) -> bool:
    """True for a loopback name or address (``localhost``, 127.x, ``::1``)."""
    host = host.strip("[]").lower()
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_token(value: str, option: str) -> str:
    """``value`` if it can be a token (8 to 256 URL-safe characters), else a ValueError naming
    ``option`` (the value itself is not echoed: it is a secret)."""
    if not _TOKEN_RE.fullmatch(value):
        raise ValueError(
            f"{option}: a token is 8 to 256 characters among letters, digits and -_.~ "
            f"(got {len(value)} characters)"
        )
    return value


@dataclass(frozen=True)
class Access:
    """Who may connect. ``token`` None: everyone (loopback, as before tokens); else a client
    must present ``token`` (may change things) or ``view_token`` (may only look)."""

    token: str | None = None
    view_token: str | None = None

    @classmethod
    def resolve(cls, host: str, token: str | None, view_token: str | None) -> Access:
        """The tokens for a server bound to ``host``: ``--token`` / ``--view-token`` as given
        (checked), a token generated beyond loopback (or when only a view token is given), and
        a view token generated whenever a token is in use."""
        if token is not None:
            check_token(token, "--token")
        if view_token is not None:
            check_token(view_token, "--view-token")
        if token is None and (view_token is not None or not is_loopback(host)):
            token = secrets.token_urlsafe(24)
        if token is not None and view_token is None:
            view_token = secrets.token_urlsafe(24)
        if token is not None and view_token is not None and _same(token, view_token):
            raise ValueError("--view-token: must differ from --token")
        return cls(token, view_token)

    def role(self, presented: str | None) -> str | None:
        """FULL, VIEW, or None (refused) for a client presenting ``presented``."""
        if self.token is None:
            return FULL
        if presented is None:
            return None
        if _same(presented, self.token):
            return FULL
        if self.view_token is not None and _same(presented, self.view_token):
            return VIEW
        return None


def _same(a: str, b: str) -> bool:
    return hmac.compare_digest(a.encode(), b.encode())
