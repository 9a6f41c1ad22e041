"""The output folder a user names (``--out``, ``--save``): one rule for every command."""

from __future__ import annotations

import os
from pathlib import Path


def output_dir(value: str | Path, flag: str = "--out", create: bool = False) -> Path:
    """An output folder the user named, for every command: a ``ValueError`` naming ``flag``
    (exit 2) when a file is in the way (the path or any folder above it) or it cannot be
    created; nothing is created unless ``create``."""
    out = Path(value)
    for part in (out, *out.parents):
        if part.exists() and not part.is_dir():
            raise ValueError(f"{flag}: {part} is a file, not a folder; name a folder")
    if create:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"{flag}: cannot create {out}: {exc.strerror or exc}") from None
    else:
        first = next((p for p in (out, *out.parents) if p.exists()), Path("."))
        if not os.access(first, os.W_OK | os.X_OK):
            raise ValueError(f"{flag}: cannot create {out}: {first} is not writable")
    return out
