"""The timeline in the page, without a browser: the timeline slider follows the kept span and
scrubs (a refused value changes nothing), Resume from here branches, the plots keep their samples
and show a cursor in the past, and a comparison puts robot B's series in the joint plot."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import as_a_browser, wait_until
from wbmc.app.playground.plots import TimedRows, plot_window, with_cursor
from wbmc.app.playground.views.timeline import slider_range


# --- the pure parts -------------------------------------------------------------------
def test_timed_rows_keep_the_past_and_drop_a_branchs_old_future() -> None:
    rows = TimedRows(maxlen=100)
    for i in range(10):
        assert rows.admit(i * 0.1, in_past=False)
        rows.add(i * 0.1, i)
    assert not rows.admit(0.9, in_past=False)  # the same tick again
    assert not rows.admit(0.35, in_past=True)  # the past on show: nothing added or dropped
    assert len(rows) == 10
    assert rows.admit(0.4, in_past=False)  # stepping on from 0.35: rows from 0.4 on go
    rows.add(0.4, "branch")
    assert rows.rows() == [0, 1, 2, 3, "branch"] and rows.newest == 0.4
    assert not rows.admit(0.4, in_past=True)
    assert rows.admit(0.4, in_past=False)  # after the past, the same time is the branch's
    assert len(rows) == 4
    assert rows.admit(0.0, in_past=False)  # a reset: everything goes
    assert len(rows) == 0


def test_the_cursor_is_a_vertical_line_over_the_plotted_range() -> None:
    t = np.linspace(0.0, 2.0, 21)
    y1, y2 = np.sin(t), 3.0 * t - 1.0
    y2[4] = np.nan  # a gap elsewhere is ignored
    out = with_cursor((t, y1, y2), 1.234)
    assert len(out) == 4 and all(len(a) == len(t) + 2 for a in out)
    x, c = out[0], out[3]
    assert np.all(np.diff(x) >= 0)  # uPlot's x stays sorted
    k = np.flatnonzero(np.isfinite(c))
    assert len(k) == 2 and k[1] == k[0] + 1
    assert x[k[0]] == 1.234 and x[k[1]] - 1.234 < 1e-5
    values = np.concatenate([y1, y2[np.isfinite(y2)]])
    assert c[k[0]] == values.min() and c[k[1]] == values.max()
    i = int(np.searchsorted(t, 1.234))  # the other series: linear between their neighbours
    w = (1.234 - t[i - 1]) / (t[i] - t[i - 1])
    assert out[1][k[0]] == pytest.approx((1 - w) * y1[i - 1] + w * y1[i], rel=1e-12)
    outside = with_cursor((t, y1), 5.0)
    assert len(outside[0]) == len(t) and np.isnan(outside[2]).all()


def test_the_plot_window_centres_on_the_cursor() -> None:
    t = np.arange(0.0, 30.0, 0.5)
    live = plot_window(t, None)
    assert t[live][0] == 19.5 and t[live][-1] == 29.5
    around = t[plot_window(t, 12.0)]
    assert around[0] == 7.0 and around[-1] == 17.0
    start = t[plot_window(t, 1.0)]  # near an end: still 10 s of data
    assert start[0] == 0.0 and start[-1] == 10.0
    assert slider_range((0.0, 12.3456)) == (0.0, 12.34)
    assert slider_range((3.001, 3.001)) == (3.01, 3.02)


# --- the page ---------------------------------------------------------------------------
def drawn(app, n: int = 3) -> None:
    """Wait until the render thread has handled ``n`` more snapshots (counted)."""
    serial = app.loop.snapshot().serial
    assert wait_until(lambda: app._last_serial >= serial + n)


def settle_paused(app) -> None:
    app.gui.pause.value = True  # a click
    assert wait_until(lambda: app.loop.snapshot().paused)
    drawn(app)


def send_value(app, handle, value) -> None:
    """A raw client (the page's own origin) sends ``value`` for ``handle``."""
    as_a_browser(app, [([(handle, value)], 0.3)])


def scrub_to(app, back_s: float) -> float:
    """Move the slider ``back_s`` [s] before the newest kept moment (a browser's drag) and wait
    until the loop shows it; the time asked for."""
    if app.loop.snapshot().history_span[1] <= back_s + 0.5:
        app.loop.resume()  # run until enough is kept
        assert wait_until(lambda: app.loop.snapshot().history_span[1] > back_s + 0.5)
    target = round(app.loop.snapshot().history_span[1] - back_s, 2)
    app.gui.timeline.value = target
    assert wait_until(
        lambda: (s := app.loop.snapshot()).in_past and abs(s.sim_time - target) < 5e-4
    )
    return target


def sim_time(app) -> float:
    """The loop's sim time after every request queued so far."""
    return app.loop.submit(lambda sim: sim.time, wait=True, robots="a")


def test_the_slider_follows_the_kept_span(app) -> None:
    slider = app.gui.timeline
    assert "timeline" in slider.label and slider.step == pytest.approx(0.01)
    assert wait_until(lambda: app.loop.snapshot().sim_time > 1.5)
    settle_paused(app)
    snap = app.loop.snapshot()
    lo, hi = slider_range(snap.history_span)
    t0, t1 = snap.history_span  # a moment kept every 10 ticks
    assert t0 == 0.0 and snap.sim_time - 0.01 < t1 <= snap.sim_time
    assert wait_until(lambda: (slider.min, slider.max) == (lo, hi))
    assert wait_until(lambda: slider.value == pytest.approx(min(round(snap.sim_time, 2), hi)))
    assert app.gui.timeline_readout.content.startswith("live: t = ")
    assert app.gui.resume_here.disabled


def test_moving_the_slider_scrubs_and_the_plots_keep_their_samples(app) -> None:
    settle_paused(app)
    renderer = app.view("joint_plot")
    n_rows, newest = len(renderer.history), renderer.history.newest
    t1 = app.loop.snapshot().history_span[1]
    target = round(t1 - 0.8, 2)
    app.gui.timeline.value = target  # what a browser's drag does
    snap = wait_until(lambda: (s := app.loop.snapshot()).in_past and s)
    assert snap.paused and snap.sim_time == pytest.approx(target, abs=5e-4)
    assert sim_time(app) == pytest.approx(target, abs=5e-4)
    drawn(app, 5)
    assert len(renderer.history) == n_rows and renderer.history.newest == newest  # kept
    assert wait_until(lambda: renderer.plot.series[-1]["label"] == "cursor")
    assert wait_until(lambda: np.isfinite(renderer.plot.data[-1]).sum() == 2)
    x, cursor = renderer.plot.data[0], renderer.plot.data[-1]
    assert all(np.isfinite(a[0]) for a in renderer.plot.data[:-1])  # uPlot's y range needs it
    assert np.allclose(x[np.isfinite(cursor)], app.loop.snapshot().last.time, atol=1e-5)
    assert x[-1] == pytest.approx(newest)  # the samples after the cursor still shown
    assert wait_until(lambda: app.gui.measures_plot.series[-1]["label"] == "cursor")
    assert wait_until(lambda: np.isfinite(app.gui.measures_plot.data[-1]).sum() == 2)
    assert wait_until(lambda: app.gui.timeline_readout.content.startswith("showing t = "))
    assert "Resume from here branches" in app.gui.timeline_readout.content
    assert wait_until(lambda: "rewound to t = " in app.gui.status.content)
    assert wait_until(lambda: not app.gui.resume_here.disabled)


def test_a_value_outside_the_span_or_nan_is_refused_and_changes_nothing(app) -> None:
    scrub_to(app, 0.4)
    snap = app.loop.snapshot()
    shown = sim_time(app)
    for bad, how in ((snap.history_span[1] + 5.0, "server"), (math.nan, "client")):
        n = len(app.notices)
        if how == "server":
            app.gui.timeline.value = bad
        else:
            send_value(app, app.gui.timeline, bad)
        assert wait_until(lambda n=n: len(app.notices) > n)
        notice = list(app.notices)[n]
        assert notice.startswith("Timeline refused") and "timeline [s]" in notice
        assert sim_time(app) == shown and app.loop.snapshot().in_past
        assert app.gui.timeline.value == pytest.approx(round(shown, 2))  # shown again


def test_stepping_on_from_the_past_drops_only_the_old_future(app) -> None:
    renderer = app.view("joint_plot")
    measures = app.view("measures_plot")
    target = scrub_to(app, 0.5)
    drawn(app)
    before = [h.times() for h in (renderer.history, measures.history)]
    app.gui.step.value = True  # Step 10 ms: a branch
    assert wait_until(lambda: not app.loop.snapshot().in_past)
    branch = sim_time(app)
    assert branch == pytest.approx(target + 0.01, abs=5e-4)
    drawn(app, 5)
    for history, t_old in zip((renderer.history, measures.history), before, strict=True):
        t = history.times()
        assert t[-1] == app.loop.snapshot().last.time and np.all(np.diff(t) > 0)
        assert t_old[-1] > target + 0.3  # the old future was there ...
        kept = t_old[t_old < target - 0.002]  # ... the samples before the branch stay
        assert np.array_equal(t[: len(kept)], kept) and t[len(kept)] >= target - 0.002
    assert wait_until(lambda: renderer.plot.series[-1]["label"] != "cursor")  # live: none


def test_resume_from_here_resumes(app) -> None:
    assert app.view("timeline").resume_here() is False  # live: nothing to do
    t1 = app.loop.snapshot().history_span[1]
    scrub_to(app, 0.3)
    drawn(app)
    app.gui.resume_here.value = True  # a click
    snap = wait_until(lambda: (s := app.loop.snapshot()).sim_time > t1 and not s.paused and s)
    assert not snap.in_past
    assert wait_until(lambda: app.gui.timeline_readout.content.startswith("live"))


def test_a_comparison_puts_robot_b_in_the_joint_plot(app) -> None:
    renderer = app.view("joint_plot")
    app.loop.resume()
    app.loop.compare()
    fork = wait_until(lambda: (s := app.loop.snapshot()).b is not None and s.b.sim_time)
    assert wait_until(lambda: "B: total" in [s["label"] for s in renderer.plot.series])
    labels = [s["label"] for s in renderer.plot.series]
    assert "B: GC" in labels and "A (solid) and B (dashed)" in renderer.plot.title
    assert all("dash" in s for s in renderer.plot.series if s["label"].startswith("B: "))
    assert wait_until(lambda: app.gui.angle_plot is not None)
    assert wait_until(lambda: "B: E/100" in [s["label"] for s in app.gui.measures_plot.series])
    total, b_total = labels.index("total"), labels.index("B: total")
    assert wait_until(lambda: (renderer.plot.data[0] > fork).sum() >= 5)
    settle_paused(app)
    data = renderer.plot.data
    assert all(np.isfinite(a[0]) for a in data)  # (uPlot's y range breaks on a leading NaN)
    after = data[0] > fork
    assert np.array_equal(data[total][after], data[b_total][after])  # same settings: identical
    angle_plot = app.gui.angle_plot
    assert angle_plot.visible and angle_plot.series[2]["label"] == "B: angle"
    t, q_a, q_b = angle_plot.data
    assert np.array_equal(q_a[t > fork], q_b[t > fork])
    i = app.joint_names.index(app.gui.joint.value)
    q_now = app.loop.snapshot().last.q_joints[i]
    assert wait_until(lambda: app.gui.angle_plot.data[1][-1] == q_now)  # the robot's own angle
    # B without MomJ: its own torques now, apart from A's
    app.loop.edit("b")
    app.loop.submit(lambda sim: sim.attractor("mom_j").update(enabled=False))
    t_edit = sim_time(app)
    app.gui.step.value = True  # 10 ms
    assert wait_until(lambda: sim_time(app) >= t_edit + 0.0095)
    drawn(app, 5)
    snap = app.loop.snapshot()

    def shows_b() -> bool:
        d = renderer.plot.data
        return d[0][-1] == snap.last.time and d[b_total][-1] == snap.b.last.tau_total[i]

    assert wait_until(shows_b)
    assert renderer.plot.data[total][-1] == snap.last.tau_total[i] != snap.b.last.tau_total[i]
    app.loop.end_compare("a")
    assert wait_until(lambda: app.loop.snapshot().b is None)
    assert wait_until(lambda: "B: total" not in [s["label"] for s in renderer.plot.series])
    assert wait_until(lambda: app.gui.angle_plot is None) and not angle_plot.visible
    app.gui.resume.value = True


def test_a_change_in_the_past_waits_for_resume_from_here(app) -> None:
    def gain() -> float:
        return app.loop.snapshot().attractor("mom_j").values["gain"]

    g0 = gain()
    target = scrub_to(app, 1.0)
    t_end = app.loop.snapshot().history_span[1]
    send_value(app, app.gui.params[("mom_j", "gain")], 3.0)  # a browser edits A
    assert wait_until(lambda: gain() == 3.0)
    snap = app.loop.snapshot()
    assert snap.in_past and snap.settings_pending and snap.history_span[1] == t_end
    assert wait_until(lambda: "changed settings wait" in app.gui.timeline_readout.content)
    assert wait_until(lambda: "changed settings wait" in app.gui.status.content)
    assert wait_until(lambda: not app.gui.resume_here.disabled)
    later = round(t_end - 0.2, 2)  # the future is still there to scrub to
    send_value(app, app.gui.timeline, later)
    assert wait_until(lambda: abs(app.loop.snapshot().sim_time - later) < 5e-4)
    assert gain() == g0 and not app.loop.snapshot().settings_pending  # that moment's settings
    send_value(app, app.gui.timeline, target)
    assert wait_until(lambda: abs(app.loop.snapshot().sim_time - target) < 5e-4)
    send_value(app, app.gui.params[("mom_j", "gain")], 3.0)
    assert wait_until(lambda: app.loop.snapshot().settings_pending)
    drawn(app)
    assert app.view("timeline").resume_here()  # Resume from here: the branch, with it
    snap = wait_until(lambda: (s := app.loop.snapshot()).sim_time > target and not s.paused and s)
    assert not snap.in_past and gain() == 3.0
    assert snap.history_span[1] <= snap.sim_time  # the old future dropped
    app.set_attractor("mom_j", "gain", g0)
    assert wait_until(lambda: gain() == g0)


def test_a_refusal_goes_to_the_browser_that_sent_the_value_only(app, monkeypatch) -> None:
    import threading

    import viser

    got: list[tuple[int, str]] = []  # (client id, title) of each notice sent
    send = viser.ClientHandle.add_notification

    def recorded(self, title, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        got.append((self.client_id, title))
        return send(self, title, *args, **kwargs)

    monkeypatch.setattr(viser.ClientHandle, "add_notification", recorded)
    before = set(app.server.get_clients())
    stop = threading.Event()
    observer = threading.Thread(target=as_a_browser, args=(app, [([], stop.is_set)]))
    observer.start()
    try:
        assert wait_until(lambda: len(set(app.server.get_clients()) - before) == 1)
        (watcher,) = set(app.server.get_clients()) - before
        refused = lambda: [c for c, t in got if t == "Timeline refused"]  # noqa: E731
        as_a_browser(app, [([(app.gui.timeline, math.nan)], refused)])
        assert refused() and watcher not in refused()  # the sender's only
    finally:
        stop.set()
        observer.join()
