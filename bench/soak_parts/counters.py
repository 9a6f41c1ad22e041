"""Bookkeeping: one look at the running playground (:class:`Sample`) and the clients'
thread-safe counters (:class:`Stats`)."""

from __future__ import annotations

import threading
from collections import Counter
from dataclasses import dataclass


@dataclass
class Sample:
    """One look at the running playground (cumulative counters since the clients started)."""

    wall: float  # [s] since the clients started
    sim_time: float  # [s] the loop's (restarts at every reset)
    rtf: float | None  # sim s per wall s while running, over the last 5 s (None: hardly ran)
    rtf_loop: float  # the loop's own real-time factor (its ~2 s window)
    run_fraction: float  # fraction of the last 5 s the robot was running
    tick_us: float  # median controller tick [us]
    step_us: float  # median full step [us]
    rss_mb: float  # this process
    rerun_rss_mb: float | None  # the Rerun server
    browser_rss_mb: float | None  # sum over the playwright driver and Chromium processes
    cpu_self: float  # cores used by this process over the last 5 s
    cpu_rerun: float
    cpu_browser: float
    cpu_others: float  # the rest of the machine
    load1: float
    actions: int
    refused: int
    exceptions: int
    loop_exceptions: int
    falls: int
    diverged: int
    resets: int
    scene_switches: int
    ws_clients: int
    fps: float | None  # browser animation frames per second (first page)
    status: str


class Stats:
    """Thread-safe counters and collected tracebacks."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.counts: Counter[str] = Counter()
        self.actions: Counter[str] = Counter()
        self.bad: Counter[tuple[str, str]] = Counter()
        self.client_errors: list[str] = []
        self.notes: Counter[str] = Counter()  # what happened, by kind
        self.examples: dict[str, str] = {}  # the first example of each note

    def add(self, key: str, n: int = 1) -> None:
        with self.lock:
            self.counts[key] += n

    def action(self, kind: str) -> None:
        with self.lock:
            self.actions[kind] += 1

    def bad_outcome(self, kind: str, outcome: str) -> None:
        with self.lock:
            self.bad[(kind, outcome)] += 1

    def client_error(self, text: str) -> None:
        with self.lock:
            self.counts["client_exceptions"] += 1
            self.client_errors.append(text)

    def note(self, key: str, example: str) -> None:
        with self.lock:
            self.notes[key] += 1
            self.examples.setdefault(key, example)
