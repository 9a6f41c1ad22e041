"""A classroom's real-time factors: N robots, one per browser.

Starts :class:`wbmc.app.playground.Playground` with ``classroom=N`` (Rerun off unless ``--rerun``),
connects N-1 raw websocket clients (each a browser with its own id cookie: a robot each) that
move sliders and push, as students do, and one headless Chromium page (the Nth robot, drawn
in SwiftShader; ``--no-browser`` leaves it out and connects N raw clients). Then, for
``--seconds``, samples each robot's sim time every 0.5 s: its real-time factor over the run
(sim time gained / wall time) and over each 0.5 s window. Prints per robot
``rtf``, the robots' ``rtf_min`` and ``rtf_median``, the worst window (``window_rtf_min``),
and this process's CPU (user + system over wall, in cores: the loops, the render threads,
viser; the raw clients' readers too) and resident memory. Chromium is another process:
its CPU is reported apart.

    python bench/classroom.py [--robots 8] [--seconds 60] [--scene stand] [--no-browser]
        [--rerun] [--json]

``--json`` prints one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import sys
import threading
import time
from typing import Any

import psutil
from wbmc.app.playground import Playground, PlaygroundConfig
from wbmc.app.testing.browser import RawBrowser, chromium_page, free_port, wait_for_canvas

SAMPLE_PERIOD_S = 0.5


def seated(app: Playground, client_id: int, timeout: float = 120.0) -> Any:
    """The seat of a connected client once its page is built."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = app.classroom.seat_of(client_id)
        if found is not None and any(k == client_id for k, _, _ in found[0].pages()):
            return found[0]
        time.sleep(0.05)
    raise TimeoutError(f"client {client_id} was not given a robot in {timeout} s")


def student(browser: RawBrowser, page: Any, stop: threading.Event, seed: int) -> None:
    """What a student does: a weight every 0.5 s (within 0.5-1.5x of the scene's), a 20-40 N
    push every 3 s (random direction): the robot keeps standing, so its loop keeps
    stepping (a fallen robot stops its clock)."""
    rng = random.Random(seed)
    gui = page.gui
    weights = [(h, h.value) for h in gui.weight.values()]
    directions = ("front", "back", "left", "right")
    k = 0
    while not stop.wait(0.5):
        k += 1
        try:
            handle, start = rng.choice(weights)
            value = min(max(start * rng.uniform(0.5, 1.5), handle.min), handle.max)
            browser.set(handle, round(value, 2))
            if k % 6 == 0:
                browser.set(gui.push_mag, float(rng.choice((20, 30, 40))))
                browser.set(gui.push, rng.choice(directions))
        except Exception:  # the connection closed at the end
            return


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--scene", default="stand")
    parser.add_argument("--no-browser", action="store_true")
    parser.add_argument("--rerun", action="store_true", help="stream the first robot to Rerun")
    parser.add_argument(
        "--switch-interval", type=float, default=None, help="sys.setswitchinterval [s] to try"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.switch_interval is not None:
        sys.setswitchinterval(args.switch_interval)
    if args.robots < 1:
        parser.error("--robots: at least 1")

    cfg = PlaygroundConfig(
        port=free_port(),
        scene=args.scene,
        rerun="embedded" if args.rerun else "off",
        rerun_grpc_port=free_port() if args.rerun else None,
        rerun_web_port=free_port() if args.rerun else None,
        classroom=args.robots,
    )
    app = Playground(cfg)
    app.start()
    stop = threading.Event()
    browsers: list[RawBrowser] = []
    threads: list[threading.Thread] = []
    proc = psutil.Process(os.getpid())
    fig: dict[str, Any] = {"robots": args.robots, "seconds": args.seconds, "scene": args.scene}
    fig["switch_interval_s"] = sys.getswitchinterval()
    try:
        with chromium_page(app.url, width=1400, height=900) if not args.no_browser else (
            _nothing()
        ) as page:  # fmt: skip
            seats = []
            if page is not None:
                wait_for_canvas(page, timeout=120.0)
                seats.append(seated(app, max(app.server.get_clients())))
            for i in range(args.robots - len(seats)):
                b = RawBrowser(app, f"student{i:02d}" + "x" * 10)
                browsers.append(b)
                seat = seated(app, b.client_id)
                seats.append(seat)
                page_b = next(p for k, p, _ in seat.pages() if k == b.client_id)
                t = threading.Thread(target=student, args=(b, page_b, stop, i), daemon=True)
                threads.append(t)
            assert len({id(s) for s in seats}) == args.robots, "a robot each"
            for t in threads:
                t.start()
            time.sleep(2.0)  # settle: every page built, every loop running
            chromium = [
                p for p in psutil.process_iter(["name"]) if "chrom" in (p.info["name"] or "")
            ]
            cpu0 = proc.cpu_times()
            chrome0 = sum(_cpu(p) for p in chromium)
            wall0 = time.perf_counter()
            first = [s.loop.snapshot().sim_time for s in seats]
            prev, windows = list(first), [[] for _ in seats]
            next_sample = wall0 + SAMPLE_PERIOD_S
            while (now := time.perf_counter()) - wall0 < args.seconds:
                time.sleep(max(0.0, next_sample - now))
                next_sample += SAMPLE_PERIOD_S
                for i, s in enumerate(seats):
                    t_sim = s.loop.snapshot().sim_time
                    windows[i].append((t_sim - prev[i]) / SAMPLE_PERIOD_S)
                    prev[i] = t_sim
            wall = time.perf_counter() - wall0
            cpu1 = proc.cpu_times()
            chrome1 = sum(_cpu(p) for p in chromium)
            last = [s.loop.snapshot().sim_time for s in seats]
            standing = [s.loop.snapshot().status.ok for s in seats]
            in_cpp = [s.loop.sim.loop_step_ticks / max(1, s.loop.steps) for s in seats]
            reasons = sorted({s.loop.sim.loop_step_reason for s in seats} - {""})
            rtf = [(b - a) / wall for a, b, ok in zip(first, last, standing, strict=True) if ok]
    finally:
        stop.set()
        for b in browsers:
            b.close()
        app.stop()
    if not rtf:
        print("every robot fell: no real-time factor to report", file=sys.stderr)
        return 1
    fig["rtf"] = [round(r, 3) for r in rtf]
    fig["rtf_min"] = round(min(rtf), 3)
    fig["rtf_median"] = round(statistics.median(rtf), 3)
    fig["window_rtf_min"] = round(
        min(min(w) for w, ok in zip(windows, standing, strict=True) if ok and w), 3
    )
    fig["server_cpu_cores"] = round((cpu1.user + cpu1.system - cpu0.user - cpu0.system) / wall, 3)
    fig["chromium_cpu_cores"] = round((chrome1 - chrome0) / wall, 3)
    fig["server_rss_mb"] = round(proc.memory_info().rss / 1e6, 1)
    fig["machine_cores"] = psutil.cpu_count()
    fig["robots_fallen"] = standing.count(False)  # (left out of the rtf figures)
    fig["loop_step_share_min"] = round(min(in_cpp), 3)  # ticks run in the one C++ call
    fig["python_tick_reasons"] = reasons  # why the last tick of a robot ran in Python
    print(f"classroom of {args.robots} on {args.scene}, {wall:.1f} s")
    for k, v in fig.items():
        print(f"  {k:<20} {v}")
    if args.json:
        print(json.dumps(fig))
    return 0


def _cpu(p: psutil.Process) -> float:
    try:
        t = p.cpu_times()
        return t.user + t.system
    except psutil.Error:
        return 0.0


class _nothing:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


if __name__ == "__main__":
    raise SystemExit(main())
