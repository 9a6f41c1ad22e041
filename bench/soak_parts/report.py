"""The figures of a run and their report: the summary, the distinct tracebacks, the table
over time."""

from __future__ import annotations

import argparse
import math
import os
from collections import Counter
from dataclasses import asdict
from typing import Any

import numpy as np
from wbmc.app.playground import Playground

from .clients import Shared
from .counters import Sample
from .instrument import LogCounter, StderrTee, exception_total
from .monitor import Monitor
from .settings import ACTIONS, ASYNC_BAD, ROW_PERIOD_S, SAMPLE_PERIOD_S, WARMUP_S


def fmt(x: float | None, digits: int = 3) -> str:
    """A number for the table ("-" for none)."""
    return "   -" if x is None else f"{x:.{digits}f}"


def summarize(
    args: argparse.Namespace,
    samples: list[Sample],
    sh: Shared,
    logs: LogCounter,
    tee: StderrTee,
    crashed: list[str],
    app: Playground,
    monitor: Monitor,
) -> dict[str, Any]:
    """The figures of the run (the brief's keys first)."""
    warm = next((s for s in samples if s.wall >= WARMUP_S), samples[-1])
    first, last = samples[0], samples[-1]
    rtf = np.array([s.rtf for s in samples if s.rtf is not None])
    rtf_loop = np.array([s.rtf_loop for s in samples[1:]])
    after = [s for s in samples if s.wall >= WARMUP_S]

    def slope(values: list[float | None]) -> float | None:
        pts = [(s.wall, v) for s, v in zip(after, values, strict=True) if v is not None]
        if len(pts) < 3:
            return None
        x, y = np.array(pts).T
        return round(float(np.polyfit(x / 60.0, y, 1)[0]), 2)

    def growth(end: float | None, start: float | None) -> float | None:
        return None if end is None or start is None else round(end - start, 1)

    st = sh.stats
    bad: dict[str, dict[str, int]] = {}
    for (kind, outcome), n in sorted(st.bad.items()):
        bad.setdefault(kind, {})[outcome] = n
    async_sent = sum(st.bad[(k, "sent")] for k in ASYNC_BAD)
    return {
        "minutes": args.minutes,
        "actions": sum(st.actions.values()),
        "exceptions": exception_total(app, sh, tee, crashed),
        "rss_start_mb": round(first.rss_mb, 1),
        "rss_warm_mb": round(warm.rss_mb, 1),
        "rss_end_mb": round(last.rss_mb, 1),
        "rss_growth_mb": growth(last.rss_mb, warm.rss_mb),
        "rss_slope_mb_per_min": slope([s.rss_mb for s in after]),
        "rerun_rss_start_mb": first.rerun_rss_mb and round(first.rerun_rss_mb, 1),
        "rerun_rss_warm_mb": warm.rerun_rss_mb and round(warm.rerun_rss_mb, 1),
        "rerun_rss_end_mb": last.rerun_rss_mb and round(last.rerun_rss_mb, 1),
        "rerun_rss_growth_mb": growth(last.rerun_rss_mb, warm.rerun_rss_mb),
        "rerun_rss_slope_mb_per_min": slope([s.rerun_rss_mb for s in after]),
        "browser_rss_warm_mb": warm.browser_rss_mb and round(warm.browser_rss_mb, 1),
        "browser_rss_end_mb": last.browser_rss_mb and round(last.browser_rss_mb, 1),
        "browser_rss_growth_mb": growth(last.browser_rss_mb, warm.browser_rss_mb),
        "rtf_mean": round(float(rtf.mean()), 3) if len(rtf) else None,
        "rtf_min": round(float(rtf.min()), 3) if len(rtf) else None,
        "rtf_p10": round(float(np.percentile(rtf, 10)), 3) if len(rtf) else None,
        "rtf_loop_mean": round(float(rtf_loop.mean()), 3) if len(rtf_loop) else None,
        "rtf_loop_p10": round(float(np.percentile(rtf_loop, 10)), 3) if len(rtf_loop) else None,
        "run_fraction_mean": round(float(np.mean([s.run_fraction for s in samples[1:]])), 3),
        "tick_us_median": round(float(np.median([s.tick_us for s in samples[1:]])), 1),
        "step_us_median": round(float(np.median([s.step_us for s in samples[1:]])), 1),
        "falls": monitor.falls,
        "diverged": monitor.diverged,
        "resets": st.counts["resets"],
        "fall_resets": st.counts["fall_resets"],
        "scene_switches": st.counts["scene_switches"],
        "loop_resets": monitor.loop_resets,
        "refused_values": logs.total_refusals,
        "refused_by_title": dict(logs.refusals.most_common()),
        "refused_by_thread": dict(logs.refusals_by_kind),
        "bad_values": bad,
        "bad_values_sent": st.actions["bad"],
        "bad_async_sent": async_sent,
        "exceptions_breakdown": {
            "loop_exceptions": app.loop.exceptions,
            "loop_error_records": logs.errors_in("wbmc-sim"),
            "client_exceptions": st.counts["client_exceptions"],
            "error_records_other_threads": logs.errors_not_in("wbmc-sim"),
            "error_records_by_thread": dict(logs.errors_by_thread),
            "printed_tracebacks": tee.tracebacks,
            "crashed_threads": len(crashed),
        },
        "dropped_updates": st.counts["dropped_updates"],
        "callbacks_from_app_writes": st.counts["callbacks_from_app_writes"],
        "stuck_pause_recoveries": st.counts["stuck_pause_recoveries"],
        "gui_messages": st.counts["gui_messages"],
        "actions_by_kind": dict(st.actions.most_common()),
        "warnings": dict(logs.warnings.most_common(8)),
        "notes": {k: f"{n}x, e.g. {st.examples[k]}" for k, n in st.notes.most_common()},
        "cpu_cores_mean": {
            k: round(float(np.mean([getattr(s, k) for s in samples[1:]])), 2)
            for k in ("cpu_self", "cpu_rerun", "cpu_browser", "cpu_others")
        },
        "fps_mean": round(float(np.mean(f)), 1)
        if (f := [s.fps for s in samples if s.fps is not None])
        else None,
        "cpus": os.cpu_count() or 0,
        "clients": args.clients,
        "browsers": args.browsers,
        "rerun": not args.no_rerun,
        "seed": args.seed,
        "skipped_bad_kinds": list(args.skip_bad),
        "action_weights": {**ACTIONS, **dict(args.action_weights)},
    }


def tracebacks(sh: Shared, logs: LogCounter, tee: StderrTee, crashed: list[str]) -> list[str]:
    """One text per distinct exception (first occurrence), with its count."""
    seen: Counter[str] = Counter()
    first: dict[str, str] = {}
    texts = [t for t in sh.stats.client_errors] + [f"[{th}] {t}" for th, t in logs.errors]
    texts += [f"[crashed thread] {c}" for c in crashed]
    for text in texts:
        key = text.splitlines()[0][:160]
        seen[key] += 1
        first.setdefault(key, text)
    out = [f"({seen[k]}x) {first[k]}" for k in seen]
    if tee.tracebacks:
        out.append(
            f"{tee.tracebacks} traceback(s) printed to stderr; its last lines:\n"
            + "\n".join(tee.tail[-40:])
        )
    return out


def table(samples: list[Sample]) -> str:
    """One row per :data:`ROW_PERIOD_S` (RTF: mean and min of the 5 s values in the row)."""
    head = (
        f"{'t [s]':>6} {'sim t':>6} {'RTF':>6} {'min':>6} {'loop':>6} {'run':>5} {'tick':>5} "
        f"{'step':>5} {'RSS':>6} {'rerun':>6} {'brows':>6} {'cpu':>4} {'rr':>4} {'br':>4} "
        f"{'oth':>4} {'load':>5} {'acts':>6} {'refus':>5} {'exc':>4} {'falls':>5} "
        f"{'reset':>5} {'scene':>5} {'fps':>5} status"
    )
    units = (
        f"{'':>6} {'[s]':>6} {'':>6} {'':>6} {'':>6} {'':>5} {'[us]':>5} {'[us]':>5} "
        f"{'[MB]':>6} {'[MB]':>6} {'[MB]':>6} {'[cores]':>19}"
    )
    rows = [head, units]
    groups: dict[int, list[Sample]] = {}
    for s in samples:
        k = round(s.wall / SAMPLE_PERIOD_S)  # the sample's index (its time drifts a little)
        groups.setdefault(math.ceil(k * SAMPLE_PERIOD_S / ROW_PERIOD_S), []).append(s)
    for _, group in sorted(groups.items()):
        s = group[-1]
        rtfs = [g.rtf for g in group if g.rtf is not None]

        def mean(name: str, group: list[Sample] = group) -> float:
            return float(np.mean([getattr(g, name) for g in group]))

        rows.append(
            f"{s.wall:6.0f} {s.sim_time:6.1f} {fmt(float(np.mean(rtfs)) if rtfs else None):>6} "
            f"{fmt(min(rtfs) if rtfs else None):>6} {mean('rtf_loop'):6.3f} "
            f"{mean('run_fraction'):5.2f} {s.tick_us:5.0f} {s.step_us:5.0f} {s.rss_mb:6.0f} "
            f"{fmt(s.rerun_rss_mb, 0):>6} {fmt(s.browser_rss_mb, 0):>6} "
            f"{mean('cpu_self'):4.2f} {mean('cpu_rerun'):4.2f} {mean('cpu_browser'):4.2f} "
            f"{mean('cpu_others'):4.2f} {s.load1:5.2f} {s.actions:6d} {s.refused:5d} "
            f"{s.exceptions:4d} {s.falls:5d} {s.resets:5d} {s.scene_switches:5d} "
            f"{fmt(s.fps, 1):>5} {s.status}"
        )
    return "\n".join(rows)


def report(fig: dict[str, Any]) -> None:
    """The table, the summary and the tracebacks, on stdout."""
    samples: list[Sample] = fig.pop("_samples")
    texts: list[str] = fig.pop("_tracebacks")
    print("\nover time (RTF: sim s per wall s while running; loop: the loop's 2 s window;")
    print("run: fraction of time running; cpu/rr/br/oth: cores used by this process, the")
    print("Rerun server, the browser, everything else on the machine)")
    print(table(samples))
    print("\nsummary")
    for k, v in fig.items():
        if isinstance(v, dict | list) and v:
            print(f"  {k}:")
            items = v.items() if isinstance(v, dict) else enumerate(v)
            for kk, vv in items:
                print(f"      {kk}: {vv}")
        else:
            print(f"  {k}: {v}")
    goals = [
        ("exceptions == 0", fig["exceptions"] == 0),
        ("rss growth < 50 MB", (fig["rss_growth_mb"] or 0.0) < 50.0),
    ]
    print("\ngoals: " + ", ".join(f"{g}: {'met' if ok else 'NOT met'}" for g, ok in goals))
    if texts:
        print(f"\nexceptions ({len(texts)} distinct):")
        for text in texts:
            print("-" * 100)
            print(text.rstrip())
    fig["_samples_table"] = [asdict(s) for s in samples]
