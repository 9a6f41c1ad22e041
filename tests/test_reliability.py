"""Nothing a client, the recorder, a signal or an odd input does stops the app.

Asserts in simulated time and counts; wall clock only as deadlines for a test to give up."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

import msgspec
import numpy as np
import psutil
import pytest
import websockets
from browser import free_port, listening_on
from helpers import CAMERA_MESSAGE, wait_until
from wbmc.app.cli import main as wbmc_main
from wbmc.app.recording import Recorder, remove_stale_tmpdirs

from wbmc.loop import SimLoop
from wbmc.measures import Measures
from wbmc.model import JOINT_NAMES
from wbmc.scene import SceneError, parse_scene_text, resolve_scene, simulation_from_scene
from wbmc.trace import Trace

REPO = Path(__file__).resolve().parent.parent
STAND = (REPO / "scenes" / "stand.toml").read_text()


def block_sends(rec: Recorder) -> threading.Event:
    """Make the recorder's Rerun stream block in every send, as a sink that never reads does
    (the sender then waits in ``send_columns`` for good). Set the event to let it go."""
    release = threading.Event()
    stream = rec.stream
    original = stream.send_columns

    def stuck(*args, **kwargs):
        release.wait()
        return original(*args, **kwargs)

    stream.send_columns = stuck  # type: ignore[method-assign]
    return release


# ----------------------------------------------------------------------------- 1. Rerun
def test_log_tick_never_waits_on_a_stuck_sink(tmp_path) -> None:
    rec = Recorder(JOINT_NAMES, ["a"], rate_hz=1000.0, max_wait_s=0.0, send_blueprint=False,
                   merge_fast=False)  # (buffers of one batch each: 4 x 250 rows)  # fmt: skip
    rec.save(tmp_path / "x.rrd")
    release = block_sends(rec)
    rec.stall_s = 0.0
    n = len(JOINT_NAMES)
    out = type(
        "Out",
        (),
        {
            "tau_attractors": {"a": np.zeros(n)},
            "tau_gc": np.zeros(n),
            "tau_total": np.zeros(n),
            "tau_cmd": np.zeros(n),
            "saturated": np.zeros(n, dtype=bool),
        },
    )()
    m = Measures(0.0, 0.0, 0.0, 0.0, np.zeros(3))
    logged = sum(bool(rec.log_tick(k * 1e-3, out, np.zeros(n), m)) for k in range(3000))
    assert logged + rec.rows_dropped == 3000  # every tick returned: logged or counted
    assert rec.rows_dropped >= 1500  # 4 buffers filled, the rest was dropped, not waited for
    assert wait_until(lambda: rec.stalled)  # the sender is stuck in a send
    closer = threading.Thread(target=rec.close, kwargs={"timeout": 0.5})
    closer.start()
    closer.join(30.0)
    assert not closer.is_alive()  # close gave up on the stuck sink instead of hanging
    release.set()


def test_playground_keeps_simulating_with_rerun_stuck(tmp_path) -> None:
    from wbmc.app.playground import Playground, PlaygroundConfig

    cfg = PlaygroundConfig(port=free_port(), rerun="off", save_rrd=tmp_path / "s.rrd")
    app = Playground(cfg)
    app.start()
    release = block_sends(app.recorder)
    app.recorder.stall_s = 0.2
    try:
        t0 = app.loop.snapshot().sim_time
        assert wait_until(lambda: app.loop.snapshot().sim_time > t0 + 3.0, 120.0)
        assert app.loop.snapshot().status.ok and app.loop.exceptions == 0
        assert app.recorder.rows_dropped > 0
        assert wait_until(lambda: "rows dropped" in app.gui.status.content)
        assert any("Rerun stream down" in n for n in app.notices)
    finally:
        release.set()
        app.stop()


# ----------------------------------------------------------------------------- 2. signals
def _playground(tmp: Path) -> tuple[subprocess.Popen, dict[str, int]]:
    ports = {"--port": free_port(), "--rerun-grpc-port": free_port()}
    ports["--rerun-web-port"] = free_port()
    args = [a for kv in ports.items() for a in (kv[0], str(kv[1]))]
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp / "xdg"), TMPDIR=str(tmp))
    proc = subprocess.Popen(
        [sys.executable, "-m", "wbmc.app.cli", "playground", *args],
        cwd=REPO,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    ok = wait_until(lambda: all(listening_on(p) for p in ports.values()), 120.0)
    assert ok, proc.stderr.read().decode() if proc.poll() is not None else "ports not open"
    return proc, ports


@pytest.fixture
def playground_process(tmp_path):
    """A real ``wbmc playground`` process; killed with its children however the test ends."""
    proc, ports = _playground(tmp_path)
    children = psutil.Process(proc.pid).children(recursive=True)
    yield proc, ports, children
    for p in (proc, *children):
        try:
            p.kill()
        except (ProcessLookupError, psutil.NoSuchProcess):
            pass
    proc.wait(30)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP", "SIGKILL"])
def test_every_child_ends_with_the_app(sig: str, tmp_path, playground_process) -> None:
    proc, ports, children = playground_process
    assert children, "the playground started no Rerun server"
    assert list(tmp_path.glob("wbmc-rerun-*"))
    proc.send_signal(getattr(signal, sig))
    proc.wait(60)
    gone, alive = psutil.wait_procs(children, timeout=30)
    assert not alive, f"left running after {sig}: {alive}"
    assert wait_until(lambda: not any(listening_on(p) for p in ports.values()))
    if sig == "SIGKILL":  # no chance to clean up: the next start does
        remove_stale_tmpdirs(tmp_path)
    else:
        assert proc.returncode == 0, proc.stderr.read().decode()
    assert not list(tmp_path.glob("wbmc-rerun-*"))
    assert b"Traceback" not in proc.stderr.read()


def test_a_taken_port_is_an_error_naming_it(capsys) -> None:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        code = wbmc_main(["playground", "--port", str(port), "--rerun", "off"])
    assert code == 2
    err = capsys.readouterr().err
    assert f"--port {port}" in err and "already in use" in err


# ----------------------------------------------------------------------------- 3. clients
def _connect(app, origin: str | None):
    import viser

    headers = {"Origin": origin} if origin else {}
    return websockets.connect(
        f"ws://127.0.0.1:{app.server.get_port()}",
        additional_headers=headers,
        subprotocols=[f"viser-v{viser.__version__}"],
        max_size=None,
    )


def test_cross_origin_websockets_are_refused(app) -> None:
    port = app.server.get_port()

    async def attempt(origin):
        try:
            async with _connect(app, origin):
                return "open"
        except websockets.InvalidStatus as exc:
            return exc.response.status_code

    for origin in ("http://evil.example", f"http://127.0.0.1:{port + 1}", "null"):
        assert asyncio.run(attempt(origin)) == 403, origin
    for origin in (f"http://127.0.0.1:{port}", f"http://localhost:{port}", None):
        assert asyncio.run(attempt(origin)) == "open", origin


def test_raw_client_cannot_load_a_file_through_the_scene_dropdown(app) -> None:
    secret = Path(tempfile.mkdtemp()) / "secret.toml"
    secret.write_text(STAND.replace('name = "stand"', 'name = "secret"'))
    uuid = app.gui.scene._impl.uuid
    n = len(app.notices)
    resets = app.loop.snapshot().resets

    camera = CAMERA_MESSAGE

    async def send(value):
        async with _connect(app, f"http://127.0.0.1:{app.server.get_port()}") as ws:
            await ws.send(msgspec.msgpack.encode(camera))
            msg = {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}}
            await ws.send(msgspec.msgpack.encode(msg))
            await asyncio.sleep(0.3)

    for value in (str(secret), "/etc/hostname", "../scenes/stand", "/dev/zero"):
        asyncio.run(send(value))
    assert wait_until(lambda: len(app.notices) >= n + 4)
    refused = [x for x in list(app.notices)[n:] if x.startswith("Scene refused")]
    assert len(refused) >= 4 and all("is not one of" in x for x in refused)
    assert app.scene_path.stem == "stand" and app.loop.snapshot().resets == resets
    assert app.gui.scene.value == "stand"


# ----------------------------------------------------------------------------- 4. divergence
def test_a_state_mujoco_resets_is_a_divergence() -> None:
    sim = simulation_from_scene(resolve_scene("stand"))
    for _ in range(100):
        sim.step()
    sim.data.xfrc_applied[sim.model.body("DWYTorso").id, 0] = 1e12  # past every bound
    steps = 0
    while sim.step() is not None and steps < 5000:
        steps += 1
    assert sim.status.diverged and not sim.status.fell, sim.status
    assert "diverged" in sim.status.message
    t = sim.time
    assert sim.step() is None and sim.time == t  # stopped stepping


def test_time_going_back_is_a_divergence() -> None:
    sim = simulation_from_scene(resolve_scene("stand"))
    for _ in range(50):
        sim.step()
    sim.data.time = 0.0  # what MuJoCo's own reset does to the clock
    assert sim.step() is None and sim.status.diverged and "time went back" in sim.status.message


def test_pushes_are_bounded_to_what_the_simulation_meets() -> None:
    push = '[[events]]\ntype = "push"\nt = 1.0\nbody = "DWYTorso"\nforce = [{f}, 0, 0]\n'
    push += "duration = {d}\n"
    with pytest.raises(SceneError) as info:
        parse_scene_text(STAND + push.format(f="1e12", d="0.1"))
    assert info.value.field == "events[0].force[0]"
    with pytest.raises(SceneError) as info:
        parse_scene_text(STAND + push.format(f="400", d="0.1").replace("0, 0]", "400, 0]"))
    assert info.value.field == "events[0].force" and "500 N" in str(info.value)
    with pytest.raises(SceneError) as info:
        parse_scene_text(STAND + push.format(f="40", d="60"))
    assert info.value.field == "events[0].duration"
    sim = simulation_from_scene(resolve_scene("stand"))
    with pytest.raises(ValueError, match="500 N"):
        sim.add_push("DWYTorso", np.array([1e12, 0, 0]), 0.1)


def test_a_diverging_run_exits_1_with_metrics(tmp_path, monkeypatch, capsys) -> None:
    import wbmc.scene.events as events
    from wbmc.scene.schema import Num

    monkeypatch.setattr(events, "_PUSH_COMPONENT", Num(None, None, unit="N"))
    monkeypatch.setattr(events, "PUSH_MAX_FORCE_N", float("inf"))
    monkeypatch.setattr("wbmc.sim.PUSH_MAX_FORCE_N", float("inf"))
    scene = tmp_path / "blow.toml"
    scene.write_text(
        STAND.replace("duration = 30.0", "duration = 2.0")
        + '[[events]]\ntype = "push"\nt = 0.5\nbody = "DWYTorso"\nforce = [1e12, 0, 0]\n'
        + "duration = 0.1\n"
    )
    code = wbmc_main(["run", str(scene), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 1, capsys.readouterr().err
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["diverged"] is True and metrics["sim_time_s"] < 0.6
    assert "diverged" in metrics["status"]


# ----------------------------------------------------------------------------- 5. wbmc run
@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["--duration", "0.0004"], "--duration"),
        (["--duration", "nan"], "--duration"),
        (["--duration", "1e9"], "--duration"),
        (["--log-rate", "1e9"], "--log-rate"),
        (["--log-rate", "0"], "--log-rate"),
    ],
)
def test_run_flags_out_of_range_exit_2(args, flag, tmp_path, capsys) -> None:
    code = wbmc_main(["run", "scenes/stand.toml", "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert code == 2 and flag in err and "Traceback" not in err, err


def test_run_out_that_is_a_file_exits_2(tmp_path, capsys) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out in (a_file, a_file / "below"):
        code = wbmc_main(["run", "scenes/stand.toml", "--out", str(out), "--duration", "0.01"])
        err = capsys.readouterr().err
        assert code == 2 and "--out" in err and "is a file" in err, err


def test_a_scene_shorter_than_a_step_exits_2(tmp_path, capsys) -> None:
    scene = tmp_path / "short.toml"
    scene.write_text(STAND.replace("duration = 30.0", "duration = 1e-6"))
    code = wbmc_main(["run", str(scene), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "duration" in err and "one timestep" in err, err
    scene.write_text(STAND.replace("duration = 30.0", "duration = 4000"))
    assert wbmc_main(["run", str(scene), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "duration" in capsys.readouterr().err


def test_scene_text_is_shown_as_plain_text(tmp_path, capsys) -> None:
    scene = tmp_path / "math.toml"
    text = STAND.replace('name = "stand"', 'name = "$\\\\frac{"')
    scene.write_text(text.replace("duration = 30.0", "duration = 0.05"))
    code = wbmc_main(["run", str(scene), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 0, capsys.readouterr().err
    assert (tmp_path / "o" / "figure.png").stat().st_size > 1000
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["scene"] == "$\\frac{"


def test_an_internal_error_is_one_line_and_exit_3(tmp_path, monkeypatch, capsys) -> None:
    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("wbmc.app.headless.run_scene", broken)
    (tmp_path / "o").mkdir()
    code = wbmc_main(["run", "scenes/stand.toml", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 3 and "internal error: ZeroDivisionError: a bug" in err
    assert "Traceback" not in err
    assert "Traceback" in (tmp_path / "o" / "wbmc-error.log").read_text()


# ----------------------------------------------------------------------------- 6. memory
def test_trace_memory_is_bounded_whatever_the_duration() -> None:
    sim = simulation_from_scene(resolve_scene("stand"))
    trace = Trace(sim.robot.joint_names, rate_hz=1000.0, max_samples=500)
    for _ in range(3000):
        trace.add(sim.step())
    assert len(trace.t) <= 500
    assert trace.t[0] == pytest.approx(0.0, abs=2e-3) and trace.t[-1] > 2.9  # the whole run
    assert all(len(v) == len(trace.t) for v in trace.tau.values())
    assert len(trace.q) == len(trace.effort) == len(trace.com) == len(trace.t)
    assert np.all(np.diff(trace.t) > 0)


def test_snapshot_memory_does_not_grow_with_sim_time() -> None:
    """The loop keeps fixed-size windows (tick timings, RTF) whatever the run's length."""
    loop = SimLoop(simulation_from_scene(resolve_scene("stand")), pacing="fast")
    loop.start()
    try:  # (a timing per loop step: one C++ call may run several ticks)
        assert wait_until(lambda: len(loop._step_ns) >= 500, 120.0)
        t_full = loop.snapshot().sim_time
        assert wait_until(lambda: loop.snapshot().sim_time > 2.0 * t_full + 1.0, 120.0)
    finally:
        loop.stop()
    assert len(loop._tick_ns) == len(loop._step_ns) == 500  # full, and no bigger
    assert len(loop.pacer.rtf_window) <= 400


def test_push_values_beyond_the_sliders_are_refused(app) -> None:
    """A raw client can send any slider value; a value the slider does not offer is refused
    and reverted (the push then uses the value in use), and so is a direction the buttons do
    not offer."""
    pushed: list[int] = []
    n = len(app.notices)
    app.gui.push_mag.value = 450.0  # the slider offers [0, 200] N: refused, reverted
    assert wait_until(lambda: app.gui.push_mag.value == 40.0)
    app.view("push").on_button("sideways")  # not a button of the group
    assert wait_until(lambda: len(app.notices) >= n + 2)
    notices = list(app.notices)[n:]
    assert notices[0].startswith("Value refused: force [N]") and "450" in notices[0]
    assert notices[1].startswith("Push refused") and "sideways" in notices[1]
    app.loop.submit(lambda s: pushed.append(len(s.pushes)), wait=True)
    assert pushed == [0]


# ----------------------------------------------------------------------------- 7. floods
FLOOD_CLIENT = r"""
# raw clients (hand-made frames, a thread each) flooding one slider
import base64, json, os, socket, sys, threading, time
import msgspec, viser

port, uuid, n, seconds, lo, hi = sys.argv[1:7]
port, n, seconds, lo, hi = int(port), int(n), float(seconds), float(lo), float(hi)
camera = {"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (1.0, 1.0, 1.0),
          "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 600, "image_width": 800,
          "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0)}

def frame(payload):  # a client frame: binary, masked with a zero key (RFC 6455 allows any key)
    n = len(payload)
    head = bytes([0x82, 0x80 | n]) if n < 126 else bytes([0x82, 0x80 | 126]) + n.to_bytes(2, "big")
    return head + b"\0\0\0\0" + payload

values = [lo + (hi - lo) * k / 99 for k in range(100)]
msgs = [{"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": v}} for v in values]
BLOB = b"".join(frame(msgspec.msgpack.encode(m)) for m in msgs)  # 100 frames

def connect():
    s = socket.create_connection(("127.0.0.1", port), timeout=30)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
               f"Sec-WebSocket-Protocol: viser-v{viser.__version__}\r\n"
               f"Origin: http://127.0.0.1:{port}\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(4096)
    assert head.startswith(b"HTTP/1.1 101"), head[:100]
    s.sendall(frame(msgspec.msgpack.encode(camera)))
    return s

conns = [connect() for _ in range(n)]
out = [None] * n
start = threading.Barrier(n + 1)

def flood(i):
    s, sent, cut = conns[i], 0, None
    s.settimeout(0.5)
    start.wait()
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        try:
            s.sendall(BLOB)
            sent += 100
        except TimeoutError:
            continue
        except OSError:
            cut = time.monotonic() - t0
            break
    out[i] = {"sent": sent, "cut_after_s": cut}

threads = [threading.Thread(target=flood, args=(i,)) for i in range(n)]
for t in threads:
    t.start()
print("connected", flush=True)
start.wait()
for t in threads:
    t.join()
for s in conns:
    s.close()
print(json.dumps(out), flush=True)
"""

CAMERA = CAMERA_MESSAGE


def _count_updates(handle) -> tuple[list[float], object]:
    """Every value viser hands the app for ``handle`` (a callback of the test's own)."""
    seen: list[float] = []

    def cb(_event) -> None:
        seen.append(float(handle.value))

    handle.on_update(cb)
    return seen, cb


def test_a_flood_of_slider_changes_leaves_the_app_running(app) -> None:
    """5 raw clients flooding valid slider changes (another process, as fast as the socket
    takes them: ~44k/s like the issue's):
    the loop keeps stepping, memory stays bounded, the status line and new handshakes go
    on, the app gets each client's values at most at the dispatch rate, and the flooders are
    cut off after a sustained flood, leaving no backlog: once they are gone no flooded value
    reaches the app any more and a new client's value arrives at once. (Counts, not timings:
    on this machine the loop ran at 0.38-0.47 of real time during the flood, before 0.29 and
    a backlog worked through for 22 s afterwards.)"""
    from wbmc.app.playground.security import DISPATCH_BURST, DISPATCH_RATE_HZ, FLOOD_CLOSE_S

    handle, n, flood_s = app.gui.weight["mom_j"], 5, FLOOD_CLOSE_S + 2.0
    seen, cb = _count_updates(handle)
    proc = psutil.Process()
    args = [str(app.server.get_port()), handle._impl.uuid, str(n), str(flood_s)]
    flood = subprocess.Popen(
        [sys.executable, "-c", FLOOD_CLIENT, *args, str(handle.min), str(handle.max)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert flood.stdout is not None and flood.stdout.readline() == "connected\n"
    rss0, sim0, wall0 = proc.memory_info().rss, app.loop.snapshot().sim_time, time.monotonic()
    statuses, peak, opened = set(), rss0, []

    def handshake() -> None:  # a new client in the middle of the flood (its values arriving)
        assert wait_until(lambda: len(seen) > 0, 60.0)

        async def once() -> None:
            async with _connect(app, None) as ws:
                await ws.send(msgspec.msgpack.encode(CAMERA))
                opened.append(True)

        asyncio.run(once())

    newcomer = threading.Thread(target=handshake)
    newcomer.start()
    try:
        while flood.poll() is None:  # until every flooder is cut off (or its time is up)
            statuses.add(app.gui.status.content)
            peak = max(peak, proc.memory_info().rss)
            time.sleep(0.1)  # the sampling period of the status line and RSS
        wall_s, sim_s = time.monotonic() - wall0, app.loop.snapshot().sim_time - sim0
        out = json.loads(flood.communicate(timeout=60.0)[0])
        newcomer.join(60.0)
        # no backlog: after the flood no flooded value is applied, and a new client's value
        # (one the flood never sent) is applied next
        after_flood = len(seen)
        fresh = handle.min + (handle.max - handle.min) * 0.505

        async def one_value() -> None:
            async with _connect(app, None) as ws:
                await ws.send(msgspec.msgpack.encode(CAMERA))
                await ws.send(msgspec.msgpack.encode(
                    {"type": "GuiUpdateMessage", "uuid": handle._impl.uuid,
                     "updates": {"value": fresh}}))  # fmt: skip
                for _ in range(600):  # connected until it arrived (at most 30 s)
                    if any(abs(v - fresh) < 1e-9 for v in seen[after_flood:]):
                        return
                    await asyncio.sleep(0.05)

        asyncio.run(one_value())
        assert [v for v in seen[after_flood:]] == [pytest.approx(fresh)], seen[after_flood:][:5]
    finally:
        flood.kill()
        handle._impl.update_cb.remove(cb)
    sent = sum(c["sent"] for c in out)
    print(f"flood: {sent} sent, {len(seen)} applied; sim {sim_s:.2f} s in {wall_s:.2f} s wall")
    print(f"RSS {rss0 / 1e6:.0f} -> peak {peak / 1e6:.0f} MB")
    assert sim_s >= 1.0, sim_s  # the loop kept stepping through the flood (7 s of it)
    # and goes on after it (a generous bound on a loaded machine: 1 s of sim)
    sim1 = app.loop.snapshot().sim_time
    assert wait_until(lambda: app.loop.snapshot().sim_time > sim1 + 1.0, 30.0)
    assert peak - rss0 < 100e6
    assert len(statuses) >= 5  # the status line kept updating
    assert opened == [True]
    assert all(c["cut_after_s"] is not None for c in out), out  # sustained flood: cut off
    assert sent > len(seen)  # coalesced: not every value reached the app
    assert len(seen) <= n * (DISPATCH_BURST + DISPATCH_RATE_HZ * wall_s)
    assert app.loop.exceptions == 0 and app.loop.snapshot().status.ok


def test_the_latest_value_of_a_control_wins(app) -> None:
    """Many queued values for one control: the app gets far fewer, and the last one."""
    handle = app.gui.weight["mom_j"]
    seen, cb = _count_updates(handle)
    values = [handle.min + (handle.max - handle.min) * k / 1499 for k in range(1500)]
    uuid = handle._impl.uuid

    async def send() -> None:
        async with _connect(app, None) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA))
            for v in values:
                msg = {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": v}}
                await ws.send(msgspec.msgpack.encode(msg))
            assert wait_until(lambda: seen and seen[-1] == values[-1], 30.0)

    try:
        asyncio.run(send())
    finally:
        handle._impl.update_cb.remove(cb)
    assert handle.value == values[-1]
    assert len(seen) < len(values) / 3, len(seen)  # coalesced: not every queued value applied


MALFORMED: dict[str, object] = {
    "text frame": "hello",
    "not msgpack": b"\xc1\xff\x00garbage",
    "a list": msgspec.msgpack.encode([1, 2, 3]),
    "no type": msgspec.msgpack.encode({"uuid": "x"}),
    "unknown type": msgspec.msgpack.encode({"type": "NoSuchMessage"}),
    "missing fields": msgspec.msgpack.encode({"type": "GuiUpdateMessage"}),
    "camera, short tuple": msgspec.msgpack.encode({**CAMERA, "wxyz": (1.0, 0.0)}),
    "share link": msgspec.msgpack.encode({"type": "ShareUrlRequest"}),
}


def test_malformed_frames_are_a_line_per_client_and_kind(app, caplog, capfd) -> None:
    """A mixed flood of malformed frames from 3 clients: at most one log line per client and
    kind of problem, no traceback anywhere, and the app still takes a valid change."""
    import logging

    handle = app.gui.weight["mom_j"]
    uuid = handle._impl.uuid
    frames = dict(MALFORMED)
    frames["other field"] = msgspec.msgpack.encode(
        {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"update_cb": []}}
    )
    frames["uncastable value"] = msgspec.msgpack.encode(
        {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": {"a": 1}}}
    )
    frames["uuid not text"] = msgspec.msgpack.encode(
        {"type": "GuiUpdateMessage", "uuid": 7, "updates": {"value": 1.0}}
    )
    caplog.set_level(logging.INFO)
    exceptions0 = app.loop.exceptions

    async def client() -> None:
        async with _connect(app, None) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA))
            for _ in range(60):
                for frame in frames.values():
                    await ws.send(frame)
            await ws.send(msgspec.msgpack.encode(CAMERA))
            await ws.ping()  # everything before it was read
            await asyncio.sleep(0.5)

    async def three() -> None:
        await asyncio.gather(client(), client(), client())

    asyncio.run(three())
    ours = [r for r in caplog.records if r.name == "wbmc.app.playground.security"]
    err = capfd.readouterr().err
    print("\n".join(r.getMessage() for r in ours))
    assert "Traceback" not in err and "Traceback" not in caplog.text
    assert not any(r.exc_info for r in caplog.records)
    assert "Task exception" not in caplog.text
    by_client = Counter(r.getMessage().split(" (")[0] for r in ours)
    assert len(by_client) == 3 and all(k <= len(frames) for k in by_client.values()), by_client
    assert all(k >= 3 for k in by_client.values())  # each client's problems were logged
    target = float(handle.min + 0.37 * (handle.max - handle.min))

    async def valid() -> None:
        async with _connect(app, None) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA))
            msg = {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": target}}
            await ws.send(msgspec.msgpack.encode(msg))
            assert wait_until(lambda: handle.value == target, 10.0)

    asyncio.run(valid())
    assert app.loop.exceptions == exceptions0
