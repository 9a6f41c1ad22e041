"""Instrumentation (observation only, nothing of the app is changed): a root log handler
counting errors, warnings and the app's refusal notices, a stderr tee counting printed
tracebacks, a thread excepthook, and the one exception total built from them."""

from __future__ import annotations

import logging
import sys
import threading
import traceback
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, TextIO

if TYPE_CHECKING:
    from wbmc.app.playground import Playground

    from .clients import Shared


class LogCounter(logging.Handler):
    """Counts log records: errors (with text), warnings, and the app's refusal notices."""

    def __init__(self) -> None:
        super().__init__(level=logging.INFO)
        self.lock_ = threading.Lock()
        self.errors: list[tuple[str, str]] = []  # (thread name, message + traceback)
        self.errors_by_thread: Counter[str] = Counter()
        self.warnings: Counter[str] = Counter()
        self.refusals: Counter[str] = Counter()  # by notice title
        self.refusals_by_thread: Counter[int] = Counter()  # by thread ident
        self.refusals_by_kind: Counter[str] = Counter()  # client / viser pool / loop / other
        self.total_refusals = 0

    def emit(self, record: logging.LogRecord) -> None:
        try:
            msg = record.getMessage()
        except Exception:  # a malformed record must not break the count
            msg = str(record.msg)
        with self.lock_:
            if record.levelno >= logging.ERROR:
                text = msg
                if record.exc_info:
                    text += "\n" + "".join(traceback.format_exception(*record.exc_info))
                self.errors.append((record.threadName or "?", text))
                self.errors_by_thread[record.threadName or "?"] += 1
                print(f"[soak] ERROR logged in {record.threadName}: {msg[:200]}", flush=True)
            elif record.levelno >= logging.WARNING:
                self.warnings[f"{record.name}: {msg[:70]}"] += 1
            elif record.name.startswith("wbmc.app.playground") and record.args:
                title = str(record.args[0])
                if title.endswith("refused"):
                    self.total_refusals += 1
                    self.refusals[title] += 1
                    self.refusals_by_thread[record.thread or 0] += 1
                    self.refusals_by_kind[thread_kind(record.threadName or "")] += 1

    def refusals_of(self, ident: int) -> int:
        with self.lock_:
            return self.refusals_by_thread[ident]

    def errors_in(self, thread: str) -> int:
        with self.lock_:
            return self.errors_by_thread[thread]

    def errors_not_in(self, thread: str) -> int:
        with self.lock_:
            return sum(n for t, n in self.errors_by_thread.items() if t != thread)


def thread_kind(name: str) -> str:
    """Who refused, by thread name: a client thread, viser's pool, the loop, other."""
    if name.startswith("soak-client"):
        return "client"
    if name.startswith("ThreadPoolExecutor"):
        return "viser pool"
    if name == "wbmc-sim":
        return "loop"
    return name or "other"


class StderrTee:
    """Passes writes through to the real stderr, counting printed tracebacks."""

    def __init__(self, real: TextIO) -> None:
        self.real = real
        self.tracebacks = 0
        self.tail: list[str] = []
        self._partial = ""
        self._lock = threading.Lock()

    def write(self, s: str) -> int:
        with self._lock:
            self._partial += s
            *lines, self._partial = self._partial.split("\n")
            for line in lines:
                if line.startswith("Traceback (most recent call last)"):
                    self.tracebacks += 1
                self.tail = (self.tail + [line])[-60:]
        return self.real.write(s)

    def flush(self) -> None:
        self.real.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.real, name)


@contextmanager
def instrumented() -> Iterator[tuple[LogCounter, StderrTee, list[str]]]:
    """Root log counter, stderr tee and a thread excepthook, removed on exit."""
    counter = LogCounter()
    root = logging.getLogger()
    root.addHandler(counter)
    app_log = logging.getLogger("wbmc.app.playground")
    old_level = app_log.level
    app_log.setLevel(logging.INFO)  # the refusal notices are INFO records
    tee = StderrTee(sys.stderr)
    sys.stderr = tee  # type: ignore[assignment]
    crashed: list[str] = []
    old_hook = threading.excepthook

    def hook(args: threading.ExceptHookArgs) -> None:
        name = args.thread.name if args.thread is not None else "?"
        crashed.append(f"{name}: {args.exc_type.__name__}: {args.exc_value}")
        old_hook(args)

    threading.excepthook = hook
    try:
        yield counter, tee, crashed
    finally:
        threading.excepthook = old_hook
        sys.stderr = tee.real
        app_log.setLevel(old_level)
        root.removeHandler(counter)


def exception_total(app: Playground, sh: Shared, tee: StderrTee, crashed: list[str]) -> int:
    """Every kind of exception, each counted once: the loop's (also logged from its thread),
    the clients' unexplained ones, other threads' ERROR records (the render thread's
    ``log.exception``), printed tracebacks (viser's thread-pool callbacks; crashed threads)."""
    loop_part = max(app.loop.exceptions, sh.logs.errors_in("wbmc-sim"))
    return (
        loop_part
        + sh.stats.counts["client_exceptions"]
        + sh.logs.errors_not_in("wbmc-sim")
        + max(tee.tracebacks, len(crashed))
    )
