"""Real-time factor of the playground with a browser connected and Rerun streaming.

Starts :class:`wbmc.app.playground.Playground` (Rerun ``embedded`` on free ports unless
``--no-rerun``), opens its page in headless Chromium (``wbmc.app.testing.browser``; skipped with
``--no-browser``; ``--rerun-page`` also opens the Rerun web viewer in a second tab, besides the
iframe the page embeds), waits for the 3D view to be drawn, then samples the loop's snapshot
every 0.5 s: sim time, real-time factor (the loop's 2 s window), median controller tick and
median full step. Baselines, measured first with the app not yet running: one ``mj_step`` and
one offline ``Simulation.step`` of the same scene.

Where the time goes: the loop thread's wall time per part of its loop (:class:`LoopProfile`:
step, Rerun logging, snapshot, requests, pacing sleep), the gaps between steps and the sim time
the loop dropped (it never catches up more than ``SimLoop.pacer.max_lag_s``: a longer stall is lost
for good, so ``1 - rtf_overall`` is about ``dropped_fraction``), and the CPU used per thread of
this process, per child process (Chromium, the rerun server) and by everything else on the
machine. ``--max-lag`` and ``--switch-interval`` try two remedies without editing the app.

With the page, the teaching views run as a user would see them (torque rings in the
"dominant" mode, contact arrows, the joint plot, MinEff's projection bars): their update rates
are counted in the render thread (``*_per_s``) and, for the projection bars, in the page itself
(``page_projection_updates_per_s``, a MutationObserver).

    python bench/playground.py [--seconds 30] [--no-browser] [--no-rerun] [--rerun-page]
        [--no-teaching] [--no-shadows] [--max-lag S] [--switch-interval S] [--compare] [--json]

``--json`` prints one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
import psutil
from timing import mj_step_us as mj_step_of  # bench/timing.py
from wbmc.app.playground import Playground, PlaygroundConfig
from wbmc.app.testing.browser import chromium_page, free_port, hide_notifications, wait_for_canvas

from wbmc.scene import load_scene, resolve_scene, simulation_from_scene
from wbmc.sim import Simulation

SAMPLE_PERIOD_S = 0.5
MACHINE = "machine"
OTHERS = "other processes"


@dataclass
class Sample:
    """One look at the loop's snapshot."""

    wall: float  # [s] since sampling started
    sim_time: float  # [s]
    rtf: float  # the loop's real-time factor over its last ~2 s
    tick_us: float  # median controller tick (state + torques) [us]
    step_us: float  # median full step incl. mj_step [us]


def mj_step_us(sim: Simulation, repeat: int = 2000) -> float:
    """Median ``mj_step`` [us] from ``sim``'s state (bench/timing.py)."""
    return mj_step_of(sim.model, sim.data, repeat)


def offline_step_us(scene: str, repeat: int = 1000) -> tuple[float, float]:
    """Median full ``Simulation.step`` and its controller tick [us] of a fresh simulation of
    ``scene`` (after 0.3 s of settling), in this thread, nothing else stepping."""
    sim = simulation_from_scene(load_scene(resolve_scene(scene)))
    for _ in range(300):
        sim.step()
    steps, ticks = np.empty(repeat), np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter_ns()
        sim.step()
        steps[i] = time.perf_counter_ns() - t0
        ticks[i] = sim.last_tick_ns
    return float(np.median(steps) / 1e3), float(np.median(ticks) / 1e3)


class CpuMeter:
    """CPU seconds of this process's threads (by Python thread name) and of its child
    processes (by executable name), between :meth:`start` and :meth:`stop`."""

    def __init__(self) -> None:
        self.proc = psutil.Process(os.getpid())
        self._t0: dict[str, float] = {}
        self._wall0 = 0.0

    def _read(self) -> dict[str, float]:
        names = {t.native_id: t.name for t in threading.enumerate()}
        machine = psutil.cpu_times()
        idle = machine.idle + getattr(machine, "iowait", 0.0)
        out: dict[str, float] = {MACHINE: sum(machine) - idle}
        for th in self.proc.threads():
            name = names.get(th.id, "other")
            if name.startswith(("Thread-", "ThreadPool", "asyncio")):
                name = "other"
            key = f"thread {name}"
            out[key] = out.get(key, 0.0) + th.user_time + th.system_time
        for child in self.proc.children(recursive=True):
            try:
                key = f"proc {child.name()}"
                t = child.cpu_times()
                out[key] = out.get(key, 0.0) + t.user + t.system
            except psutil.Error:  # gone meanwhile
                continue
        return out

    def start(self) -> None:
        self._t0 = self._read()
        self._wall0 = time.perf_counter()

    def stop(self) -> dict[str, float]:
        """Cores used per thread / process over the interval (1.0 = one core all the time).

        A child that started during the interval counts from zero; one that ended is lost.
        """
        now, wall = self._read(), time.perf_counter() - self._wall0
        used = {k: (v - self._t0.get(k, 0.0)) / wall for k, v in now.items()}
        machine = used.pop(MACHINE)
        used = dict(sorted(used.items(), key=lambda kv: -kv[1]))
        used[OTHERS] = max(0.0, machine - sum(used.values()))
        return used


class LoopProfile:
    """Wall time the loop thread spends in each part of its loop, by wrapping the
    :class:`~wbmc.loop.SimLoop` instance's methods (and ``time.sleep`` as ``wbmc.loop`` sees
    it); counts only between :meth:`start` and :meth:`stop`. Overhead: ~1 us per call.

    Parts: ``step`` (``Simulation.step`` and the loop's bookkeeping, without ``on_step``),
    ``on_step`` (the Rerun logging), ``publish`` (the snapshot: copies and overlay data),
    ``requests`` (draining the queue), ``sleep`` (pacing), ``rest`` (the loop body between).

    Also: the gaps between consecutive step starts, and the debt the loop dropped: when it
    falls more than ``max_lag_s`` behind wall time it moves its wall-clock origin
    (``SimLoop.pacer.wall0``) forward instead of catching up; those jumps are the sim time lost.
    """

    def __init__(self, loop: Any) -> None:
        import wbmc.loop as loop_module

        self.loop = loop
        self.module = loop_module
        self.wall = dict.fromkeys(("step", "on_step", "publish", "requests", "sleep"), 0.0)
        self.calls = dict.fromkeys(self.wall, 0)
        self.active = False
        self._t0 = 0.0
        self.dropped_s = 0.0
        self.gaps: list[float] = []
        self._last_start = 0.0
        self._last_wall0 = loop.pacer.wall0
        step = self._timed("step", loop._steps)  # (a batch of ticks: one C++ call, or one)
        drain = self._timed("requests", loop._drain_requests)

        def steps(limit: int) -> Any:
            now = time.perf_counter()
            if self.active and self._last_start:
                self.gaps.append(now - self._last_start)
            self._last_start = now
            return step(limit)

        def drain_requests() -> None:  # first thing in every iteration of the loop
            wall0 = loop.pacer.wall0
            if self.active and self._last_wall0 is not None and wall0 is not None:
                if not loop.paused and wall0 > self._last_wall0:
                    self.dropped_s += wall0 - self._last_wall0
            self._last_wall0 = wall0
            drain()

        loop._steps = steps
        loop._publish = self._timed("publish", loop._publish)
        loop._drain_requests = drain_requests
        if loop.on_step is not None:
            loop.on_step = _TimedLogger(self._timed("on_step", loop.on_step), loop.on_step)
        real_time = loop_module.time
        profile = self

        class TimedSleep:
            """``time`` as ``wbmc.loop`` uses it, with a timed ``sleep``."""

            def __getattr__(self, name: str) -> Any:
                return getattr(real_time, name)

            @staticmethod
            def sleep(seconds: float) -> None:
                profile._timed("sleep", real_time.sleep)(seconds)

        self._real_time = real_time
        loop_module.time = TimedSleep()  # type: ignore[assignment]

    def _timed(self, part: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def run(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                if self.active:
                    self.wall[part] += time.perf_counter() - t0
                    self.calls[part] += 1

        return run

    def start(self) -> None:
        self._t0 = time.perf_counter()
        self.active = True

    def stop(self) -> dict[str, float]:
        """Fraction of the wall time per part (``step`` excludes ``on_step``), and ``rest``."""
        self.active = False
        self.module.time = self._real_time  # type: ignore[assignment]
        wall = time.perf_counter() - self._t0
        frac = {k: v / wall for k, v in self.wall.items()}
        frac["step"] -= frac["on_step"]
        frac["rest"] = max(0.0, 1.0 - sum(frac.values()))
        self.rates = {k: n / wall for k, n in self.calls.items()}
        gaps = np.array(self.gaps) if self.gaps else np.zeros(1)
        self.stalls = {
            "dropped_fraction": self.dropped_s / wall,
            "step_gap_ms_median": 1e3 * float(np.median(gaps)),
            "step_gap_ms_p99": 1e3 * float(np.percentile(gaps, 99)),
            "step_gap_ms_max": 1e3 * float(gaps.max()),
            "step_gaps_over_20ms": int((gaps > 0.02).sum()),
            "step_gaps_over_50ms": int((gaps > 0.05).sum()),
        }
        return frac


class _TimedLogger:
    """A logger timed, still telling the loop when it has nothing to do (``idle_window``: the
    loop step runs those ticks in one C++ call)."""

    def __init__(self, timed: Callable[..., Any], logger: Any) -> None:
        self._timed, self._logger = timed, logger
        if hasattr(logger, "idle_window"):
            self.idle_window = logger.idle_window

    def __call__(self, *args: Any) -> Any:
        return self._timed(*args)


@contextmanager
def browser_pages(app: Playground, rerun_page: bool, width: int, height: int) -> Iterator[Any]:
    """The playground open in Chromium (and the Rerun viewer in a second tab), scene drawn."""
    with chromium_page(app.url, width=width, height=height) as page:
        hide_notifications(page)
        wait_for_canvas(page, timeout=60.0)
        if rerun_page and app.rerun_urls is not None:
            # (a page's default context belongs to the page: a new tab needs the browser)
            viewer = page.context.browser.new_page(viewport={"width": width, "height": height})
            viewer.goto(app.rerun_urls.web, wait_until="domcontentloaded")
            viewer.wait_for_function(
                "() => [...document.querySelectorAll('canvas')].some(c => c.width > 0)",
                timeout=60_000,
            )
        yield page


def watch_projection(app: Playground, page: Any) -> None:
    """Show MinEff's projection bars (as a user choosing it would) and count, in the page, how
    often their SVG changes (a MutationObserver on its container): the teaching views' update
    rate as the browser sees it."""
    app.gui.projection_of.value = "min_eff"
    page.wait_for_function(
        "() => [...document.querySelectorAll('svg')].some("
        "s => s.textContent.includes('requested w S f'))",
        timeout=60_000,
    )
    page.evaluate(
        """() => {
        const svg = [...document.querySelectorAll('svg')].find(
            s => s.textContent.includes('requested w S f'));
        window.__wbmcUpdates = 0;
        new MutationObserver(() => { window.__wbmcUpdates += 1; }).observe(
            svg.parentElement, {childList: true, subtree: true, characterData: true});
    }"""
    )


def page_updates(page: Any) -> int:
    return int(page.evaluate("() => window.__wbmcUpdates || 0"))


def page_frames(page: Any) -> int:
    """Frames the page drew (requestAnimationFrame callbacks) so far."""
    return int(page.evaluate("() => window.__wbmcFrames || 0"))


def sample(app: Playground, seconds: float) -> list[Sample]:
    """Snapshot every :data:`SAMPLE_PERIOD_S` for ``seconds``."""
    out: list[Sample] = []
    t0 = time.perf_counter()
    while (now := time.perf_counter() - t0) < seconds:
        s = app.loop.snapshot()
        out.append(Sample(now, s.sim_time, s.realtime_factor, s.tick_us, s.step_us))
        time.sleep(max(0.0, SAMPLE_PERIOD_S * len(out) - (time.perf_counter() - t0)))
    return out


def summarize(samples: list[Sample], base: dict[str, float]) -> dict[str, float]:
    """The summary figures (see the module docstring)."""
    rtf = np.array([s.rtf for s in samples])
    tick = np.array([s.tick_us for s in samples])
    step = np.array([s.step_us for s in samples])
    a, b = samples[0], samples[-1]
    fig = {
        "rtf_overall": (b.sim_time - a.sim_time) / (b.wall - a.wall),
        "rtf_mean": float(rtf.mean()),
        "rtf_min": float(rtf.min()),
        "rtf_p10": float(np.percentile(rtf, 10)),
        "tick_us_median": float(np.median(tick)),
        "step_us_median": float(np.median(step)),
        **base,
    }
    fig["tick_over_mj_step"] = fig["tick_us_median"] / fig["mj_step_us"]
    fig["step_over_mj_step"] = fig["step_us_median"] / fig["mj_step_us"]
    fig["step_over_offline_step"] = fig["step_us_median"] / fig["offline_step_us"]
    # What the loop can do at most: one step per step_us (the rest is requests, publishing,
    # sleeping and waiting for the GIL).
    fig["rtf_ceiling"] = 1e3 / fig["step_us_median"]
    return fig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="sampling time [s]")
    parser.add_argument("--scene", default="stand")
    parser.add_argument("--no-browser", action="store_true", help="no Chromium page")
    parser.add_argument("--no-rerun", action="store_true", help="rerun='off'")
    parser.add_argument(
        "--no-priority",
        action="store_true",
        help="do not raise the loop thread's priority (WBMC_LOOP_NICE=0: an ordinary user)",
    )
    parser.add_argument(
        "--rerun-page", action="store_true", help="also open the Rerun web viewer in a tab"
    )
    parser.add_argument("--warmup", type=float, default=3.0, help="before sampling [s]")
    parser.add_argument("--width", type=int, default=1400)
    parser.add_argument("--height", type=int, default=900)
    parser.add_argument(
        "--no-shadows", action="store_true", help="switch the page's shadows off (its checkbox)"
    )
    parser.add_argument(
        "--no-teaching",
        action="store_true",
        help="leave the projection bars off (they are on by default, counted in the page)",
    )
    parser.add_argument(
        "--max-lag",
        type=float,
        default=None,
        help="SimLoop.max_lag_s [s]: how far behind the loop catches up (app default 0.05)",
    )
    parser.add_argument(
        "--switch-interval",
        type=float,
        default=None,
        help="sys.setswitchinterval [s] (Python default 0.005): GIL hand-over between threads",
    )
    parser.add_argument(
        "--compare",
        action="store_true",
        help="two robots: start a comparison (robot B, a see-through copy of A) before sampling",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.no_priority:
        os.environ["WBMC_LOOP_NICE"] = "0"
    if args.switch_interval is not None:
        sys.setswitchinterval(args.switch_interval)

    cfg = PlaygroundConfig(
        port=free_port(),
        scene=args.scene,
        rerun="off" if args.no_rerun else "embedded",
        rerun_grpc_port=None,
        rerun_web_port=None,
    )
    app = Playground(cfg)
    if args.max_lag is not None:
        app.loop.pacer.max_lag_s = args.max_lag
    # Baselines first, alone on the machine (well, with whatever else runs on it).
    base = {"mj_step_us": mj_step_us(app.loop.sim)}
    base["offline_step_us"], base["offline_tick_us"] = offline_step_us(args.scene)
    variant = {
        "browser": not args.no_browser,
        "rerun": not args.no_rerun,
        "rerun_page": bool(args.rerun_page and not args.no_rerun and not args.no_browser),
        "cpus": os.cpu_count() or 0,
        "max_lag_s": app.loop.pacer.max_lag_s,
        "switch_interval_s": sys.getswitchinterval(),
        "compare": bool(args.compare),
    }
    print(
        f"scene {args.scene}: browser {variant['browser']}, rerun {variant['rerun']}, "
        f"rerun page {variant['rerun_page']}, compare {variant['compare']}, "
        f"{variant['cpus']} CPUs, "
        f"max lag {variant['max_lag_s']} s, GIL switch {variant['switch_interval_s']} s; "
        f"mj_step {base['mj_step_us']:.0f} us, offline step {base['offline_step_us']:.0f} us "
        f"(tick {base['offline_tick_us']:.0f} us)",
        flush=True,
    )
    meter = CpuMeter()
    with ExitStack() as stack:
        t_start = time.perf_counter()
        app.start()
        stack.callback(app.stop)
        page = None
        if variant["browser"]:
            page = stack.enter_context(
                browser_pages(app, variant["rerun_page"], args.width, args.height)
            )
            print(f"page drawn after {time.perf_counter() - t_start:.1f} s", flush=True)
            if not args.no_teaching:
                watch_projection(app, page)
            if args.no_shadows:
                app.gui.shadows.value = False  # as the page's checkbox does
            page.evaluate(
                "() => { window.__wbmcFrames = 0; const f = () => { window.__wbmcFrames += 1;"
                " requestAnimationFrame(f); }; requestAnimationFrame(f); }"
            )
        profile = LoopProfile(app.loop)
        if args.compare:  # robot B from the first moment: both robots stepped every tick
            app.loop.compare()
        time.sleep(args.warmup)
        meter.start()
        profile.start()
        counts0 = dict(app.page.updates)
        serial0 = app.loop.snapshot().serial
        page0 = page_updates(page) if page is not None and not args.no_teaching else 0
        frames0 = page_frames(page) if page is not None else 0
        wall0 = time.perf_counter()
        load0 = os.getloadavg()[0]
        samples = sample(app, args.seconds)
        parts = profile.stop()
        cpu = meter.stop()
        wall = time.perf_counter() - wall0
        rates = {f"{k}_per_s": (v - counts0.get(k, 0)) / wall for k, v in app.page.updates.items()}
        rates["snapshots_per_s"] = (app.loop.snapshot().serial - serial0) / wall
        if page is not None and not args.no_teaching:
            rates["page_projection_updates_per_s"] = (page_updates(page) - page0) / wall
        if page is not None:
            rates["page_frames_per_s"] = (page_frames(page) - frames0) / wall
        load1 = os.getloadavg()[0]
        status = app.loop.snapshot().status

    print(f"\n{'wall [s]':>8} {'sim t [s]':>9} {'RTF':>6} {'tick [us]':>9} {'step [us]':>9}")
    for s in samples:
        print(f"{s.wall:8.1f} {s.sim_time:9.2f} {s.rtf:6.3f} {s.tick_us:9.0f} {s.step_us:9.0f}")
    fig = summarize(samples, base)
    fig.update(rates)
    print("\nsummary")
    width = max(len(k) for k in fig)
    for k, v in fig.items():
        print(f"  {k:<{width}}  {v:9.3f}")
    if not status.ok:
        print(f"  (the robot stopped: {status.message})")
    print("\nthe loop thread's wall time (wbmc-sim)")
    for k, v in parts.items():
        rate = f"  {profile.rates[k]:7.0f} calls/s" if k in profile.rates else ""
        print(f"  {k:<10} {100 * v:5.1f} %{rate}")
    print("  " + ", ".join(f"{k} {v:.3g}" for k, v in profile.stalls.items()))
    print(
        f"  sim time dropped after stalls > {app.loop.pacer.max_lag_s * 1e3:.0f} ms: "
        f"{100 * profile.stalls['dropped_fraction']:.1f} % of the wall time "
        f"(1 - rtf_overall = {100 * (1 - fig['rtf_overall']):.1f} %)"
    )
    print(f"\nCPU [cores] while sampling (load average {load0:.1f} -> {load1:.1f})")
    for k, v in cpu.items():
        if v >= 0.005:
            print(f"  {k:<28} {v:5.2f}")
    print(f"  {'machine':<28} {sum(cpu.values()):5.2f} of {variant['cpus']}")
    if args.json:
        out: dict[str, Any] = {k: round(v, 4) for k, v in fig.items()}
        out.update(variant)
        out["n_samples"] = len(samples)
        out["sim_ok"] = status.ok
        out["loadavg_1min"] = [round(load0, 2), round(load1, 2)]
        out["loop_wall_fraction"] = {k: round(v, 4) for k, v in parts.items()}
        out.update({k: round(v, 4) for k, v in profile.stalls.items()})
        out["cpu_cores"] = {k: round(v, 3) for k, v in cpu.items() if v >= 0.005}
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
