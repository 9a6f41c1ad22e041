"""The run: the playground, its browsers, monitor and clients, sampled every 5 s."""

from __future__ import annotations

import argparse
import os
import threading
import time
from contextlib import ExitStack
from typing import Any

import psutil
from wbmc.app.playground import Playground, PlaygroundConfig
from wbmc.app.testing.browser import free_port

from .browsers import Browsers
from .checks import gui_mismatches
from .clients import Client, Shared, instrument_set_attractor, same_robot_scenes
from .counters import Sample, Stats
from .instrument import exception_total, instrumented
from .monitor import Monitor
from .processes import browser_processes, cpu_seconds, rss_mb
from .report import fmt, summarize, tracebacks
from .settings import ACTIONS, BAD_KINDS, ROW_PERIOD_S, SAMPLE_PERIOD_S


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The soak; returns the figures (and prints progress)."""
    bad_kinds = tuple(k for k in BAD_KINDS if k not in set(args.skip_bad))
    cfg = PlaygroundConfig(
        port=free_port(),
        scene=args.scene,
        rerun="off" if args.no_rerun else "embedded",
        rerun_grpc_port=None,  # free ports
        rerun_web_port=None,
    )
    stop_clients, stop_rest = threading.Event(), threading.Event()
    samples: list[Sample] = []
    with instrumented() as (logs, tee, crashed), ExitStack() as stack:
        app = Playground(cfg)
        app.start()
        stack.callback(app.stop)
        rerun_pid = app.recorder.server_pid if app.recorder is not None else None
        print(f"[soak] playground at {app.url}, Rerun server pid {rerun_pid}", flush=True)
        browsers: Browsers | None = None
        if args.browsers > 0:
            browsers = Browsers(app.url, args.browsers, stop_rest)
            browsers.start()
            stack.callback(lambda: browsers.join(60.0))
            stack.callback(stop_rest.set)
            browsers.ready.wait(180.0)
            if browsers.error:
                raise RuntimeError(f"the browser did not come up:\n{browsers.error}")
            print(f"[soak] {args.browsers} page(s) drawn after {browsers.drawn_after_s:.1f} s")
        stack.callback(stop_rest.set)
        shared = Shared(
            app=app,
            stats=Stats(),
            logs=logs,
            stop=stop_clients,
            scenes=same_robot_scenes(args.scene),
            msg_fraction=args.msg_fraction if args.browsers > 0 else 0.0,
            bad_kinds=bad_kinds,
            action_weights={**ACTIONS, **dict(args.action_weights)},
        )
        instrument_set_attractor(shared)
        monitor = Monitor(app, stop_rest)
        monitor.start()
        clients = [Client(i, args.seed + 1000 * i, shared) for i in range(args.clients)]
        me = psutil.Process()
        load0 = os.getloadavg()

        def cpu_now() -> tuple[float, float, float, float, float]:
            children = browser_processes({rerun_pid} if rerun_pid else set())
            rerun_procs = [psutil.Process(rerun_pid)] if rerun_pid and rss_mb(rerun_pid) else []
            t = psutil.cpu_times()
            busy = sum(t) - t.idle - getattr(t, "iowait", 0.0)
            return (
                time.perf_counter(),
                cpu_seconds([me]),
                cpu_seconds(rerun_procs),
                cpu_seconds(children),
                busy,
            )

        def sample(t0: float, cpu0: tuple[float, ...]) -> tuple[float, ...]:
            snap = app.loop.snapshot()
            rtf, fraction = monitor.take()
            cpu1 = cpu_now()
            dw = max(1e-6, cpu1[0] - cpu0[0])
            own, rr, br, busy = ((cpu1[i] - cpu0[i]) / dw for i in range(1, 5))
            st = shared.stats.counts
            children = browser_processes({rerun_pid} if rerun_pid else set())
            brss = [rss_mb(p.pid) for p in children]
            status = "ok" if snap.status.ok else ("fell" if snap.status.fell else "diverged")
            samples.append(
                Sample(
                    wall=time.perf_counter() - t0,
                    sim_time=snap.sim_time,
                    rtf=rtf,
                    rtf_loop=snap.realtime_factor,
                    run_fraction=fraction,
                    tick_us=snap.tick_us,
                    step_us=snap.step_us,
                    rss_mb=rss_mb() or 0.0,
                    rerun_rss_mb=rss_mb(rerun_pid) if rerun_pid else None,
                    browser_rss_mb=sum(r for r in brss if r) if children else None,
                    cpu_self=own,
                    cpu_rerun=rr,
                    cpu_browser=br,
                    cpu_others=max(0.0, busy - own - rr - br),
                    load1=os.getloadavg()[0],
                    actions=sum(shared.stats.actions.values()),
                    refused=logs.total_refusals,
                    exceptions=exception_total(app, shared, tee, crashed),
                    loop_exceptions=app.loop.exceptions,
                    falls=monitor.falls,
                    diverged=monitor.diverged,
                    resets=st["resets"],
                    scene_switches=st["scene_switches"],
                    ws_clients=len(app.server.get_clients()) if app.server else 0,
                    fps=browsers.fps if browsers is not None else None,
                    status=("paused " if snap.paused else "") + status,
                )
            )
            return cpu1

        t0 = time.perf_counter()
        cpu = cpu_now()
        monitor.take()
        sample(t0, cpu)
        for c in clients:
            c.start()
        print(f"[soak] {args.clients} clients started; running {args.minutes} min", flush=True)
        duration = 60.0 * args.minutes
        interrupted = False
        try:
            while (elapsed := time.perf_counter() - t0) < duration:
                time.sleep(max(0.0, SAMPLE_PERIOD_S * len(samples) - elapsed))
                cpu = sample(t0, cpu)
                s = samples[-1]
                if len(samples) % int(ROW_PERIOD_S / SAMPLE_PERIOD_S) == 1:
                    print(
                        f"[soak] t={s.wall:5.0f} s rtf={fmt(s.rtf)} rss={s.rss_mb:.0f} MB "
                        f"rerun={fmt(s.rerun_rss_mb, 0)} MB actions={s.actions} "
                        f"exc={s.exceptions} refused={s.refused} falls={s.falls}",
                        flush=True,
                    )
        except KeyboardInterrupt:
            interrupted = True
        stop_clients.set()
        for c in clients:
            c.join(10.0)
        wall = time.perf_counter() - t0
        # Quiet: let the render thread show the last reset, then compare GUI and simulation.
        deadline = time.monotonic() + 10.0
        while app._last_resets != app.loop.snapshot().resets and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        mismatches = gui_mismatches(app)
        stop_rest.set()
        monitor.join(2.0)
        final_snap = app.loop.snapshot()
        if browsers is not None:
            browsers.join(60.0)
        exceptions_before_stop = exception_total(app, shared, tee, crashed)
        stack.close()  # app.stop(): the loop, the render thread, the recorder, the server
        rerun_left = bool(rerun_pid and rss_mb(rerun_pid) is not None)
        load1 = os.getloadavg()
        figures = summarize(args, samples, shared, logs, tee, crashed, app, monitor)
        figures.update(
            {
                "interrupted": interrupted,
                "wall_s": round(wall, 1),
                "exceptions_during_shutdown": exception_total(app, shared, tee, crashed)
                - exceptions_before_stop,
                "gui_mismatches_at_end": mismatches,
                "final_status": final_snap.status.message or "ok",
                "rerun_server_left_running": rerun_left,
                "loadavg": [round(x, 2) for x in (*load0, *load1)],
                "browser": None
                if browsers is None
                else {
                    "pages": args.browsers,
                    "drawn_after_s": round(browsers.drawn_after_s or 0.0, 1),
                    "page_errors": len(browsers.page_errors),
                    "page_error_samples": browsers.page_errors[:5],
                    "console_errors": sum(browsers.console_errors.values()),
                    "console_error_top": browsers.console_errors.most_common(5),
                    "crashes": browsers.crashes,
                    "final_screenshot": browsers.final,
                    "thread_error": browsers.error,
                },
            }
        )
    figures["_samples"] = samples
    figures["_tracebacks"] = tracebacks(shared, logs, tee, crashed)
    return figures
