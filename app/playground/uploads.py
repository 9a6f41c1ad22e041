"""What a browser may upload: scene files of at most 64 KiB, refused as soon as they pass it,
under names of a safe set of characters.

viser buffers a whole upload before the upload button's callback runs (every part of every
transfer, whatever size the client declared): a 400 MB upload in 1 MB parts took the server
from 379 to 1187 MB before the scene loader could refuse it. :func:`guard_uploads` wraps
viser's two handlers of the upload messages (``FileTransferStartUpload``,
``FileTransferPart``) on the server's websocket interface:

- a transfer that declares more than the limit (or more parts than bytes) is never started:
  viser keeps no state for it and drops all of its parts;
- a transfer whose parts add up to more than the limit, or to more than it declared (a client
  that lies about the size), is dropped at the first part past it, buffer released;
- a client has at most 2 transfers in flight, the server 16 (each at most the limit).

Each refusal calls ``on_refused(file name, what)`` once (the playground's notice). viser's
internals the guard needs (:func:`wbmc.app.viser_internals.upload_internals`) are checked when
it is applied: if a viser release renames them, :class:`UploadGuardError` says which
(tests/test_uploads.py and tests/test_viser_internals.py fail on it).
"""

from __future__ import annotations

import dataclasses
import re
import time
from collections.abc import Callable
from typing import Any

from wbmc.app.viser_internals import ViserInternalsChanged, upload_internals

from wbmc.scene import too_large

UPLOAD_MAX_BYTES = 64 * 1024  # an uploaded scene file larger than this is refused
MAX_UPLOADED_SCENES = 20  # uploaded scenes kept in the dropdown (oldest dropped)
NAME_MAX_CHARS = 40  # an uploaded scene's name in the dropdown and the saved file's name
MAX_TRANSFERS_PER_CLIENT = 2
MAX_TRANSFERS = 16
NOTICE_EVERY_S = 2.0  # a client's refused uploads: one notice per this long (the rest counted)
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")

Refused = Callable[[str, str], None]  # (file name as shown, what is wrong)


def safe_name(text: Any, max_chars: int = NAME_MAX_CHARS) -> str:
    """``text`` in the safe set ``[A-Za-z0-9_.-]``: every other character (``/``, spaces,
    newlines, zero-width and other invisible ones) replaced by ``_``, at most ``max_chars``
    characters (``"scene"`` when nothing is left): ``"stand\\u200b"`` -> ``"stand_"``."""
    name = _UNSAFE.sub("_", str(text))[:max_chars].strip(".")
    return name or "scene"


class UploadGuardError(ViserInternalsChanged):
    """viser's internals the upload guard relies on are not there (a changed viser)."""


@dataclasses.dataclass
class _Guard:
    states: dict[str, Any]  # viser's in-flight transfers, by transfer id
    start: Callable[[Any, Any], Any]
    part: Callable[[Any, Any], Any]
    max_bytes: int
    on_refused: Refused
    received: dict[str, int] = dataclasses.field(default_factory=dict)  # bytes per transfer
    quiet: dict[Any, tuple[float, int]] = dataclasses.field(default_factory=dict)

    def refuse(self, client_id: Any, filename: Any, what: str) -> None:
        """Tell ``on_refused``, at most once per :data:`NOTICE_EVERY_S` per client (a flood of
        refused uploads is one notice, then a count)."""
        now = time.monotonic()
        until, skipped = self.quiet.get(client_id, (0.0, 0))
        if now < until:
            self.quiet[client_id] = (until, skipped + 1)
            return
        if len(self.quiet) > 256:
            self.quiet.clear()
        self.quiet[client_id] = (now + NOTICE_EVERY_S, 0)
        more = f" ({skipped} more uploads refused before it)" if skipped else ""
        self.on_refused(safe_name(filename, 60), what + more)

    def on_start(self, client_id: Any, message: Any) -> Any:
        size, parts = message.size_bytes, message.part_count
        if not (isinstance(size, int) and isinstance(parts, int)) or size < 0 or parts < 0:
            return self.refuse(client_id, message.filename, "a malformed upload")
        if size > self.max_bytes:
            return self.refuse(client_id, message.filename, too_large(size, self.max_bytes))
        if parts > max(size, 1):  # every part but a zero-byte file's carries a byte
            return self.refuse(client_id, message.filename, f"{parts} parts for {size} bytes")
        for uuid in [u for u in self.received if u not in self.states]:  # finished or dropped
            del self.received[uuid]
        mine = sum(1 for s in self.states.values() if s.get("client_id") == client_id)
        if mine >= MAX_TRANSFERS_PER_CLIENT or len(self.states) >= MAX_TRANSFERS:
            return self.refuse(client_id, message.filename, "too many uploads at once; try again")
        self.received[message.transfer_uuid] = 0
        return self.start(client_id, message)

    def on_part(self, client_id: Any, message: Any) -> Any:
        uuid = message.transfer_uuid
        state = self.states.get(uuid)
        if state is None:  # never started (refused) or dropped: nothing is kept
            return None
        got = self.received.get(uuid, 0) + len(message.content)
        declared = state.get("total_bytes", self.max_bytes)
        if got > self.max_bytes or got > declared:
            self.states.pop(uuid, None)  # viser's buffer of its parts goes with it
            self.received.pop(uuid, None)
            what = too_large(got, self.max_bytes) if got > self.max_bytes else "more bytes "
            if got <= self.max_bytes:
                what += f"than the {declared} it declared"
            return self.refuse(client_id, state.get("filename", "?"), what)
        self.received[uuid] = got
        out = self.part(client_id, message)
        if uuid not in self.states:  # complete
            self.received.pop(uuid, None)
        return out


def guard_uploads(server: Any, on_refused: Refused, max_bytes: int = UPLOAD_MAX_BYTES) -> None:
    """Refuse every upload to ``server`` (a ``viser.ViserServer``) past ``max_bytes`` as soon
    as it passes (see the module docstring); ``on_refused(file name, what)`` for each.

    Raises:
        UploadGuardError: viser's upload handling is not what the guard expects.
    """
    try:
        found = upload_internals(server)
    except ViserInternalsChanged as exc:
        raise UploadGuardError(f"{exc.what}: the upload guard needs updating") from None
    handlers = found.handlers
    guard = _Guard(found.states, found.start, found.part, max_bytes, on_refused)
    for cls, original, wrapped in (
        (found.start_cls, found.start, guard.on_start),
        (found.part_cls, found.part, guard.on_part),
    ):
        registered = handlers.get(cls, [])
        if original not in registered:
            raise UploadGuardError(f"viser registers no {original.__name__} for {cls.__name__}")
        registered[registered.index(original)] = wrapped
