"""A headless command stopped by a signal: SIGINT (Ctrl-C), SIGTERM (``kill``) or SIGHUP (the
terminal closed) raise :class:`Interrupted` in the main thread, so the command's own clean-up
runs (a child process stopped, unfinished files removed) before it exits with ``128 +`` the
signal's number (130, 143, 129) and one line saying so. Python's default for SIGTERM and SIGHUP
is to die on the spot, which leaves the children and the temp folders behind.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType

HANDLED = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)


class Interrupted(KeyboardInterrupt):
    """The signal that stopped the command (a ``KeyboardInterrupt``, so every ``finally`` and
    ``except KeyboardInterrupt`` runs as for Ctrl-C)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:
        """128 + the signal's number (the shell's convention)."""
        return 128 + self.signum


def exit_code(exc: KeyboardInterrupt) -> int:
    """130 for a plain ``KeyboardInterrupt``, ``128 + signum`` for :class:`Interrupted`."""
    return exc.exit_code if isinstance(exc, Interrupted) else 128 + int(signal.SIGINT)


def signal_name(exc: KeyboardInterrupt) -> str:
    return exc.name if isinstance(exc, Interrupted) else "SIGINT"


def report(command: str, exc: KeyboardInterrupt, out: Path) -> int:
    """The one line an interrupted headless command prints, and its exit code (``wbmc
    compare`` removes its unfinished files before it comes here)."""
    note = f"; its unfinished files in {out} removed" if command == "compare" else ""
    print(f"wbmc {command}: interrupted ({signal_name(exc)}){note}", file=sys.stderr)
    return exit_code(exc)


@contextmanager
def interrupt_on_signals() -> Iterator[None]:
    """Inside: the first of :data:`HANDLED` raises :class:`Interrupted`; later ones are
    ignored, so the clean-up the first one started runs to its end (it is bounded by its own
    timeouts). Outside the main thread (where no handler can be installed) it does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    first: list[int] = []

    def handle(signum: int, frame: FrameType | None) -> None:
        if not first:
            first.append(signum)
            raise Interrupted(signum)

    previous = {sig: signal.signal(sig, handle) for sig in HANDLED}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


__all__ = ["HANDLED", "Interrupted", "exit_code", "interrupt_on_signals", "report", "signal_name"]
