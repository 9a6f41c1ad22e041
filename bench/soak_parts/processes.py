"""Process measurements: resident memory from /proc, the browser's processes and CPU seconds."""

from __future__ import annotations

from pathlib import Path

import psutil


def rss_mb(pid: int | str = "self") -> float | None:
    """VmRSS of a process [MB] from /proc/<pid>/status (None if it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        return None
    return None


def browser_processes(exclude: set[int]) -> list[psutil.Process]:
    """Child processes of this one (playwright's driver, Chromium), without ``exclude``."""
    try:
        return [p for p in psutil.Process().children(recursive=True) if p.pid not in exclude]
    except psutil.Error:
        return []


def cpu_seconds(procs: list[psutil.Process]) -> float:
    """User + system CPU seconds of ``procs`` (those gone meanwhile count 0)."""
    total = 0.0
    for p in procs:
        try:
            t = p.cpu_times()
            total += t.user + t.system
        except psutil.Error:  # gone meanwhile
            continue
    return total
