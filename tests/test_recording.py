"""The Rerun recorder: channels, decimation and values read back from an .rrd; loopback serving."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import pytest
from helpers import wait_until
from wbmc.app.recording import (
    COM_PATH,
    FOCUS_PATH,
    MEASURE_NAMES,
    PUSHES_PATH,
    Q_PATH,
    SATURATION_PATH,
    SIM_TIMELINE,
    TORQUE_EXTRA_GROUPS,
    Recorder,
    RerunServer,
    Sender,
    TickLogger,
    blueprint,
    channel_paths,
    channels,
    group_color,
    measure_path,
    read_rrd,
    read_static,
    scalar_rows,
    tau_path,
)

from wbmc.controller import ControlOutput
from wbmc.measures import Measures
from wbmc.model import JOINT_NAMES

ATTRACTORS = (
    "min_eff",
    "mom_j",
    "lin_mom_com",
    "ang_mom_com",
    "jlim",
    "ee_l_wrist",
    "ee_r_wrist",
)
GROUPS = (*ATTRACTORS, *TORQUE_EXTRA_GROUPS)
FOCUS = "RKneeSag"  # COMAN's studied joint, passed to the recorder as the app does
N = len(JOINT_NAMES)
J = np.arange(N, dtype=float)
CONTROL_HZ = 1000
DURATION = 2.0  # [s]
RATE_HZ = 100.0
PUSH_SCALE = 0.01  # [m/N]
FLUSH_EVERY = 0.25  # [s] of sim time per batch sent


@pytest.fixture(autouse=True)
def _private_rerun_config(tmp_path_factory: pytest.TempPathFactory, monkeypatch) -> None:
    """Anything that runs the rerun CLI sees a throwaway config dir (no analytics notice)."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path_factory.mktemp("xdg_config")))


# ------------------------------------------------------------------ synthetic run


def group_value(g: int, t: float) -> np.ndarray:
    """Synthetic torque of group ``g`` (index into GROUPS) at time t: 1000 (g + 1) + j + t."""
    return 1000.0 * (g + 1) + J + t


def n_saturated(k: int) -> int:
    return k % 5


def pushes_at(t: float) -> list[tuple[np.ndarray, np.ndarray]]:
    if 0.5 <= t < 0.7:
        return [(np.array([0.1, 0.0, 1.0]), np.array([50.0, -20.0, 0.0]))]
    if 1.2 <= t < 1.3:
        return [
            (np.array([0.0, 0.1, 0.8]), np.array([0.0, 30.0, 0.0])),
            (np.array([0.0, -0.1, 0.8]), np.array([0.0, -30.0, 10.0])),
        ]
    return []


def tick_inputs(k: int) -> tuple[float, ControlOutput, np.ndarray, Measures, list]:
    t = k / CONTROL_HZ
    saturated = np.zeros(N, dtype=bool)
    saturated[: n_saturated(k)] = True
    out = ControlOutput(
        tau_gc=group_value(GROUPS.index("gc"), t),
        tau_attractors={a: group_value(i, t) for i, a in enumerate(ATTRACTORS)},
        tau_total=group_value(GROUPS.index("total"), t),
        tau_cmd=group_value(GROUPS.index("cmd"), t),
        saturated=saturated,
    )
    q = 0.01 * J + t
    meas = Measures(
        effort=10.0 + t,
        momentum_joint=20.0 + t,
        momentum_linear=30.0 + t,
        momentum_angular=40.0 + t,
        com_world=np.array([t, 2.0 * t, 1.0]),
    )
    return t, out, q, meas, pushes_at(t)


def record(path: Path, *, background: bool) -> int:
    """Log DURATION s of ticks at CONTROL_HZ into ``path``; returns how many were logged."""
    logged = 0
    with Recorder(
        JOINT_NAMES,
        ATTRACTORS,
        rate_hz=RATE_HZ,
        push_scale=PUSH_SCALE,
        background=background,
        focus_joint=FOCUS,
    ) as rec:
        rec.save(path)
        for k in range(int(DURATION * CONTROL_HZ)):
            logged += rec.log_tick(*tick_inputs(k))
    return logged


@pytest.fixture(scope="module", params=[True, False], ids=["background", "synchronous"])
def recording(request, tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    logged = record(path, background=request.param)
    return logged, *read_rrd(path)


def seconds(cols: dict[str, list]) -> np.ndarray:
    """The rows' sim_time [s] (stored as integer nanoseconds)."""
    return np.array(cols[SIM_TIMELINE], dtype=np.int64) / 1e9


def scalars(cols: dict[str, list]) -> np.ndarray:
    values = cols["Scalars:scalars"]
    assert all(len(v) == 1 for v in values)
    return np.array([v[0] for v in values])


# ------------------------------------------------------------------ tests on the .rrd


def test_every_channel_is_recorded(recording) -> None:
    logged, temporal, static, blueprints = recording
    expected = {tau_path(g) for g in GROUPS} | {Q_PATH, FOCUS_PATH}
    expected |= {measure_path(m) for m in MEASURE_NAMES}
    expected |= {SATURATION_PATH, COM_PATH, PUSHES_PATH}
    assert expected == set(channel_paths(JOINT_NAMES, ATTRACTORS, FOCUS)) | {COM_PATH, PUSHES_PATH}
    assert expected <= set(temporal), sorted(expected - set(temporal))
    # one entity per group, one instance per joint (one send per batch, not one per joint)
    for path, width in channels(JOINT_NAMES, ATTRACTORS, FOCUS):
        assert {len(v) for v in temporal[path]["Scalars:scalars"]} == {width}, path
    assert dict(channels(JOINT_NAMES, ATTRACTORS, FOCUS))[FOCUS_PATH] == len(GROUPS)
    # Series names / styles are static; the blueprint travels with the recording.
    assert tau_path("min_eff") in static and COM_PATH in static
    assert len(blueprints) == 1


def test_series_are_named_and_the_focus_coloured(tmp_path: Path) -> None:
    """Each instance of a multi-instance entity is a series the legend names: joints in the
    torque groups and /q, groups (in the attractors' colours) in /focus."""
    record(tmp_path / "r.rrd", background=False)
    static = read_static(tmp_path / "r.rrd")
    for path in (tau_path("min_eff"), tau_path("cmd"), Q_PATH):
        assert static[path]["SeriesLines:names"] == [list(JOINT_NAMES)], path
    focus = static[FOCUS_PATH]
    assert focus["SeriesLines:names"] == [list(GROUPS)]
    colors = [int(c) for c in focus["SeriesLines:colors"][0]]
    expected = [(r << 24) | (g << 16) | (b << 8) | 0xFF for r, g, b in map(group_color, GROUPS)]
    assert colors == expected


def test_decimation_and_timeline(recording) -> None:
    logged, temporal, _, _ = recording
    n_rows = round(DURATION * RATE_HZ)
    assert abs(logged - n_rows) <= 1
    for path in (tau_path("min_eff"), Q_PATH, FOCUS_PATH, SATURATION_PATH, COM_PATH):
        cols = temporal[path]
        assert SIM_TIMELINE in cols
        assert abs(len(cols[SIM_TIMELINE]) - n_rows) <= 1
        assert len(cols[SIM_TIMELINE]) == logged
    t = seconds(temporal[tau_path("min_eff")])
    np.testing.assert_allclose(t, np.arange(logged) / RATE_HZ, rtol=0, atol=1e-12)


def test_values_match_what_was_logged(recording) -> None:
    _, temporal, _, _ = recording
    knee = JOINT_NAMES.index(FOCUS)
    t_focus, focus = scalar_rows(temporal, FOCUS_PATH)
    for g, group in enumerate(GROUPS):
        t, rows = scalar_rows(temporal, tau_path(group))
        np.testing.assert_array_equal(rows, group_value(g, 0.0)[None, :] + t[:, None])
        np.testing.assert_array_equal(t_focus, t)
        np.testing.assert_array_equal(focus[:, g], rows[:, knee])  # the paper figure's column
    t, rows = scalar_rows(temporal, tau_path("min_eff"))
    i = int(np.searchsorted(t, 1.23))
    assert t[i] == pytest.approx(1.23)
    assert rows[i, knee] == 1000.0 + knee + 1.23
    t, q = scalar_rows(temporal, Q_PATH)
    np.testing.assert_allclose(q, 0.01 * J[None, :] + t[:, None], rtol=0, atol=1e-12)
    for m, offset in zip(MEASURE_NAMES, (10.0, 20.0, 30.0, 40.0), strict=True):
        cols = temporal[measure_path(m)]
        np.testing.assert_array_equal(scalars(cols), offset + seconds(cols))
    cols = temporal[SATURATION_PATH]
    ticks = np.rint(seconds(cols) * CONTROL_HZ).astype(int)
    np.testing.assert_array_equal(scalars(cols), [n_saturated(k) for k in ticks])


def test_com_and_pushes(recording) -> None:
    _, temporal, _, _ = recording
    cols = temporal[COM_PATH]
    t = seconds(cols)
    com = np.array([p[0] for p in cols["Points3D:positions"]])
    expected = np.stack([t, 2.0 * t, np.ones_like(t)], axis=1)
    np.testing.assert_allclose(com, expected, rtol=1e-6, atol=1e-7)  # rerun stores float32

    cols = temporal[PUSHES_PATH]
    t = seconds(cols)
    assert len(t) == len(temporal[COM_PATH][SIM_TIMELINE])
    for ti, origins, vectors in zip(
        t, cols["Arrows3D:origins"], cols["Arrows3D:vectors"], strict=True
    ):
        expected = pushes_at(ti)
        assert len(origins) == len(vectors) == len(expected)  # empty set: the arrows vanish
        for (point, force), o, v in zip(expected, origins, vectors, strict=True):
            np.testing.assert_allclose(o, point, rtol=1e-6, atol=1e-7)
            np.testing.assert_allclose(v, force * PUSH_SCALE, rtol=1e-6, atol=1e-7)
    counts = np.array([len(v) for v in cols["Arrows3D:vectors"]])
    assert counts.sum() == 20 * 1 + 10 * 2


# ------------------------------------------------------------------ behaviour


def test_import_is_cheap_and_starts_nothing() -> None:
    code = (
        "import sys, threading, wbmc.app.recording\n"
        "assert 'rerun' not in sys.modules and 'pyarrow' not in sys.modules\n"
        "assert threading.active_count() == 1\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


def test_decimation_reset_and_flush(tmp_path: Path) -> None:
    rec = Recorder(JOINT_NAMES, ATTRACTORS, rate_hz=100.0, background=False)
    try:
        rec.save(tmp_path / "r.rrd")
        flags = [rec.log_tick(*tick_inputs(k)) for k in range(35)]
        assert [k for k, f in enumerate(flags) if f] == [0, 10, 20, 30]
        assert rec.log_tick(*tick_inputs(3))  # time went back (a reset): logged at once
        assert not rec.log_tick(*tick_inputs(4))
        rec.flush()
        with pytest.raises(RuntimeError, match="before logging"):
            rec.save(tmp_path / "late.rrd")
    finally:
        rec.close()
    rec.close()  # idempotent
    temporal, _, _ = read_rrd(tmp_path / "r.rrd")
    t = sorted(seconds(temporal[tau_path("gc")]))
    np.testing.assert_allclose(t, [0.0, 0.003, 0.01, 0.02, 0.03])


def test_without_sinks_rows_are_dropped_until_one_is_attached(tmp_path: Path) -> None:
    rec = Recorder(JOINT_NAMES, ATTRACTORS, rate_hz=100.0, background=False, flush_every=0.05)
    try:
        for k in range(100):  # 10 rows, two batches: dropped, not buffered by rerun
            rec.log_tick(*tick_inputs(k))
        rec.save(tmp_path / "late.rrd")
        for k in range(100, 200):
            rec.log_tick(*tick_inputs(k))
    finally:
        rec.close()
    temporal, _, _ = read_rrd(tmp_path / "late.rrd")
    t = seconds(temporal[SATURATION_PATH])
    np.testing.assert_allclose(t, np.arange(10, 20) / RATE_HZ)


def test_rejects_bad_names_and_unknown_attractors() -> None:
    with pytest.raises(ValueError, match="clash"):
        Recorder(JOINT_NAMES, ("min_eff", "gc"))
    with pytest.raises(ValueError, match="entity path part"):
        Recorder(JOINT_NAMES, ("min eff",))
    with pytest.raises(ValueError, match="focus joint"):
        blueprint(JOINT_NAMES, ATTRACTORS, focus_joint="Nope")
    rec = Recorder(JOINT_NAMES, ATTRACTORS[:2], background=False)
    try:
        with pytest.raises(ValueError, match="not in the recorder"):
            rec.log_tick(*tick_inputs(0))
    finally:
        rec.close()


def test_blueprint_builds() -> None:
    import rerun.blueprint as rrb

    bp = blueprint(JOINT_NAMES, ATTRACTORS)
    assert isinstance(bp, rrb.Blueprint)


# ------------------------------------------------------------------ serving on loopback


def _listen_sockets(pid: int) -> list[tuple[str, int]]:
    """(local address hex, port) of every TCP socket in LISTEN state that ``pid`` owns."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not Path(table).exists():
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            addr_hex, port_hex = fields[1].split(":")
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: TCP_LISTEN
                found.append((addr_hex, int(port_hex, 16)))
    return found


def _non_loopback_ipv4() -> list[str]:
    """This host's IPv4 addresses outside 127/8 (the outbound one and the hostname's)."""
    addrs = set()
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("192.0.2.1", 9))  # UDP connect: picks a route, sends nothing
            addrs.add(s.getsockname()[0])
    except OSError:
        pass
    try:
        addrs.update(socket.gethostbyname_ex(socket.gethostname())[2])
    except OSError:
        pass
    return sorted(a for a in addrs if not a.startswith("127."))


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_serve_binds_loopback_only(tmp_path: Path) -> None:
    grpc_port, web_port = _free_port(), _free_port()
    rec = Recorder(JOINT_NAMES, ATTRACTORS)
    try:
        rec.save(tmp_path / "served.rrd")  # file + gRPC sinks together
        urls = rec.serve(grpc_port=grpc_port, web_port=web_port)
        assert urls.grpc == f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        assert urls.web.startswith(f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp")
        pid = rec.server_pid
        assert pid is not None

        listening = _listen_sockets(pid)
        assert {port for _, port in listening} == {grpc_port, web_port}
        assert all(addr == "0100007F" for addr, _ in listening), listening  # 127.0.0.1 only

        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=5) as resp:
            assert resp.status == 200
            assert b"rerun" in resp.read().lower()
        for ip in _non_loopback_ipv4():
            for port in (grpc_port, web_port):
                with pytest.raises(OSError):
                    socket.create_connection((ip, port), timeout=1.0).close()

        for k in range(300):
            rec.log_tick(*tick_inputs(k))
    finally:
        rec.close()
    deadline = time.monotonic() + 5.0
    while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text()
    temporal, _, _ = read_rrd(tmp_path / "served.rrd")
    assert len(temporal[SATURATION_PATH][SIM_TIMELINE]) == 30


# ------------------------------------------------------------------ batching (counted)


@pytest.mark.parametrize("background", [False, True], ids=["synchronous", "background"])
def test_log_tick_sends_whole_batches_not_ticks(tmp_path: Path, background: bool) -> None:
    """log_tick copies a row; rerun is called once per channel per batch of ``flush_every`` of
    sim time, never per tick: synchronously in the tick that fills a batch, in the background
    never in the ticking thread. (What a tick costs: bench/recorder.py.)"""
    ticks = int(DURATION * CONTROL_HZ)
    rows = round(DURATION * RATE_HZ)
    rows_per_batch = round(FLUSH_EVERY * RATE_HZ)
    batches = rows // rows_per_batch
    assert batches * rows_per_batch == rows and batches > 1
    rec = Recorder(
        JOINT_NAMES,
        ATTRACTORS,
        rate_hz=RATE_HZ,
        flush_every=FLUSH_EVERY,
        max_wall_latency=None,  # batches close on sim time only
        merge_fast=False,  # (logged far faster than real time: else fewer, bigger batches)
        background=background,
    )
    calls: list[tuple[int, str, int]] = []  # (tick being logged, entity path, thread)
    tick = -1

    def counted(method):
        def call(*args, **kwargs):
            path = args[0] if args else kwargs.get("entity_path")
            calls.append((tick, path, threading.get_ident()))
            return method(*args, **kwargs)

        return call

    try:
        rec.save(tmp_path / "batched.rrd")  # (static series names and the blueprint: not counted)
        rec.stream.send_columns = counted(rec.stream.send_columns)
        rec.stream.log = counted(rec.stream.log)
        for tick in range(ticks):
            rec.log_tick(*tick_inputs(tick))
        tick = ticks
        rec.flush()
    finally:
        rec.close()

    channels = {*channel_paths(JOINT_NAMES, ATTRACTORS, FOCUS), COM_PATH, PUSHES_PATH}
    assert len(channels) == len(GROUPS) + 9  # q, focus, 4 measures, saturation, CoM, pushes
    per_path: dict[str, int] = {}
    for _, path, _ in calls:
        per_path[path] = per_path.get(path, 0) + 1
    assert per_path == dict.fromkeys(channels, batches)  # every channel, once per batch
    assert len(calls) == batches * len(channels)  # not once per tick or per row
    ticker = threading.get_ident()
    if background:
        assert all(thread != ticker for _, _, thread in calls)
    else:
        ticks_per_row = CONTROL_HZ // round(RATE_HZ)
        filling = {(b + 1) * rows_per_batch * ticks_per_row - ticks_per_row for b in range(batches)}
        assert {t for t, _, _ in calls} == filling  # only the tick that fills a batch sends
        assert all(thread == ticker for _, _, thread in calls)
    temporal, _, _ = read_rrd(tmp_path / "batched.rrd")
    assert len(temporal[SATURATION_PATH][SIM_TIMELINE]) == rows


def test_switching_to_another_robot_records_its_joints(tmp_path: Path) -> None:
    """A scene switch to another robot (the 1-link): the channels follow its joints, the
    studied joint becomes its first, and rows of both robots are in the file."""
    rec = Recorder(JOINT_NAMES, ATTRACTORS, rate_hz=100.0, background=False, flush_every=0.05)
    try:
        rec.save(tmp_path / "r.rrd")
        for k in range(100):
            rec.log_tick(*tick_inputs(k))
        rec.set_attractors(("min_eff",), ("shoulder",))
        assert rec.joint_names == ("shoulder",) and rec.focus_joint == "shoulder"
        for k in range(100, 200):
            t = k / CONTROL_HZ
            out = ControlOutput(
                tau_gc=np.array([1.0 + t]),
                tau_attractors={"min_eff": np.array([2.0 + t])},
                tau_total=np.array([3.0 + t]),
                tau_cmd=np.array([3.0 + t]),
                saturated=np.zeros(1, dtype=bool),
            )
            meas = Measures(1.0, 2.0, 3.0, 4.0, np.zeros(3))
            rec.log_tick(t, out, np.array([0.5 + t]), meas)
        rec.flush()
    finally:
        rec.close()
    temporal, _, _ = read_rrd(tmp_path / "r.rrd")
    cols = temporal[tau_path("min_eff")]
    t = seconds(cols)
    widths = [len(r) for r in cols["Scalars:scalars"]]
    assert set(widths) == {N, 1}  # COMAN's rows, then the 1-link's
    late = [(ti, r) for ti, r in zip(t, cols["Scalars:scalars"], strict=True) if ti >= 0.1 - 1e-9]
    assert late and all(len(r) == 1 for _, r in late)
    np.testing.assert_allclose([r[0] for _, r in late], [2.0 + ti for ti, _ in late])


# ------------------------------------------------------------------ the studied joint is data


def test_focus_joint_defaults_to_the_first_joint(tmp_path: Path) -> None:
    """No COMAN default: without ``focus_joint`` the paper-figure view studies the first joint,
    and a robot whose joints are not COMAN's needs no focus argument."""
    import rerun.blueprint as rrb

    first = JOINT_NAMES[0]
    assert first != FOCUS
    with Recorder(JOINT_NAMES, ATTRACTORS, background=False) as rec:
        assert rec.focus_joint == first
        rec.save(tmp_path / "r.rrd")
        for k in range(50):
            rec.log_tick(*tick_inputs(k))
    temporal, _, _ = read_rrd(tmp_path / "r.rrd")
    _, focus = scalar_rows(temporal, FOCUS_PATH)
    for g, group in enumerate(GROUPS):
        _, rows = scalar_rows(temporal, tau_path(group))
        np.testing.assert_array_equal(focus[:, g], rows[:, 0])

    def view_names(node) -> list[str]:
        if hasattr(node, "origin"):
            return [str(node.name)]
        return [n for child in node.contents for n in view_names(child)]

    names = view_names(blueprint(JOINT_NAMES, ATTRACTORS).root_container)
    assert f"{first}: torque contributions [N m]" in names
    names = view_names(blueprint(JOINT_NAMES, ATTRACTORS, FOCUS).root_container)
    assert f"{FOCUS}: torque contributions [N m]" in names
    assert isinstance(blueprint(("shoulder",), ("min_eff",)), rrb.Blueprint)
    Recorder(("shoulder",), ("min_eff",), background=False).close()
    with pytest.raises(ValueError, match="focus joint 'Nope' is not one of"):
        Recorder(("shoulder",), ("min_eff",), focus_joint="Nope")


# ------------------------------------------------------------------ each part alone


def test_sender_drops_rows_when_every_buffer_waits_and_counts_them() -> None:
    """The sender with plain callables (no Rerun): two buffers held by a stuck send, further
    rows are dropped and counted, the stall shows, flush and stop give up in time, and once the
    sink lets go everything is sent in order and the buffers come back."""
    release = threading.Event()
    sent: list[str] = []
    flushed: list[float] = []
    disconnected: list[bool] = []

    def stuck_send(buffer: str) -> None:
        release.wait()
        sent.append(buffer)

    sender: Sender[str] = Sender(
        flushed.append, lambda: disconnected.append(True), background=True, n_buffers=2
    )
    sender.start()
    sender.new_pool(["a", "b"])
    sender.stall_s = 0.0
    try:
        for _ in range(2):
            buffer = sender.acquire(0.0)
            assert buffer is not None
            sender.send(stuck_send, buffer)
        assert sender.acquire(0.0) is None  # both buffers wait on the sink
        assert sender.acquire(0.01) is None
        assert sender.rows_dropped == 2
        assert wait_until(lambda: sender.stalled)
        assert not sender.flush(timeout=0.05)  # the sink is stuck: flush gives up
        assert flushed == []
    finally:
        release.set()
    assert sender.flush(timeout=30.0)
    assert sent == ["a", "b"] and len(flushed) == 1
    assert not sender.stalled
    assert {sender.acquire(0.0), sender.acquire(0.0)} == {"a", "b"}  # back in the pool
    assert sender.rows_dropped == 2
    assert sender.stop(time.monotonic() + 30.0)
    assert disconnected == [True]


def test_sender_reports_a_failed_send_and_stops_in_time() -> None:
    def failing(buffer: int) -> None:
        raise OSError(f"sink gone ({buffer})")

    sender: Sender[int] = Sender(lambda _: None, lambda: None, background=True, n_buffers=1)
    sender.start()
    sender.new_pool([7])
    sender.send(failing, sender.acquire(0.0))
    with pytest.raises(RuntimeError, match="recorder's thread") as err:
        sender.flush(timeout=30.0)
    assert isinstance(err.value.__cause__, OSError)
    assert sender.acquire(0.0) == 7  # the buffer came back though the send failed

    release = threading.Event()
    sender.run(release.wait)  # a job stuck on the worker
    assert not sender.stop(time.monotonic() + 0.1)  # gave up waiting for the worker
    release.set()

    inline: Sender[int] = Sender(lambda _: None, lambda: None, background=False)
    assert inline.n_buffers == 1
    inline.new_pool([1])
    ran_in: list[int] = []
    inline.send(lambda b: ran_in.append(threading.get_ident()), inline.acquire(0.0))
    assert ran_in == [threading.get_ident()]  # inline: in the caller
    assert inline.acquire(0.0) == 1


class _CapturingSender(Sender):
    """An inline sender that keeps a copy of every batch's rows instead of sending them."""

    def __init__(self) -> None:
        super().__init__(lambda _: None, lambda: None, background=False, n_buffers=2)
        self.batches: list[tuple[np.ndarray, np.ndarray, list]] = []

    def send(self, send, batch) -> None:  # noqa: ANN001
        n = batch.n
        self.batches.append((batch.times[:n].copy(), batch.values[:n].copy(), batch.layout))
        self.release(batch)


def _lone_logger(sender: _CapturingSender, merge_fast: bool) -> TickLogger:
    """A tick logger on ``sender`` without a stream (nothing is sent, no static rows), batches
    closed on sim time (and with ``merge_fast`` on the wall clock's age)."""
    logger = TickLogger(
        None,  # type: ignore[arg-type]
        sender,
        JOINT_NAMES,
        ATTRACTORS,
        rate_hz=RATE_HZ,
        flush_every=FLUSH_EVERY,
        max_wall_latency=None,
        focus_joint=FOCUS,
        merge_fast=merge_fast,
    )
    logger.sinks_attached = True
    return logger


@pytest.mark.parametrize(
    ("wall_per_row", "merge_fast", "sizes"),
    [
        (0.0, True, [200, 200, 200]),  # far faster than real time: 8 batches' rows a send
        (0.002, True, [64] * 9 + [24]),  # 5x real time: sent once 0.125 s old (64 rows)
        (1.0 / RATE_HZ, True, [25] * 24),  # real time: every batch at flush_every, as before
        (0.0, False, [25] * 24),  # merging off
    ],
    ids=["frozen", "5x", "real_time", "off"],
)
def test_a_loop_faster_than_real_time_sends_fewer_bigger_batches(
    wall_per_row: float, merge_fast: bool, sizes: list[int]
) -> None:
    """6 s of rows at 100 Hz (600), the wall clock a counter advanced by ``wall_per_row``
    per row: a full batch (25 rows) younger than flush_every / 2 in wall time takes more rows,
    up to 8 batches' worth; every row recorded once, in order."""
    sender = _CapturingSender()
    logger = _lone_logger(sender, merge_fast)
    now = [0.0]
    logger.clock = lambda: now[0]
    for row in range(600):
        t, out, q, meas, pushes = tick_inputs(row * 10)  # (a tick at each row's time)
        assert logger.log_tick(t, out, q, meas, pushes)
        now[0] += wall_per_row
    logger.dispatch()
    assert [len(b[0]) for b in sender.batches] == sizes
    times = np.concatenate([b[0] for b in sender.batches])
    np.testing.assert_allclose(times, np.arange(600) / RATE_HZ, atol=1e-12)


def test_tick_logger_alone_decimates_and_lays_out_rows() -> None:
    """The per-tick logger without a stream or a thread: rows decimated to rate_hz, batched by
    flush_every, each entity's columns holding what was logged (a missing attractor: NaN)."""
    sender = _CapturingSender()
    logger = _lone_logger(sender, merge_fast=False)
    ticks = 600  # 0.6 s: 60 rows, two full batches of 25 and 10 pending
    for k in range(ticks):
        t, out, q, meas, pushes = tick_inputs(k)
        if k >= 300:  # an attractor the scene no longer has: its columns go NaN
            del out.tau_attractors["jlim"]
        assert logger.wants(t) == logger.log_tick(t, out, q, meas, pushes)
    assert [len(b[0]) for b in sender.batches] == [25, 25]
    assert logger.has_rows
    logger.dispatch()
    times = np.concatenate([b[0] for b in sender.batches])
    values = np.concatenate([b[1] for b in sender.batches])
    np.testing.assert_allclose(times, np.arange(60) / RATE_HZ, atol=1e-12)
    layout = {path: cols for path, cols, _ in sender.batches[0][2]}
    knee = JOINT_NAMES.index(FOCUS)
    jlim = GROUPS.index("jlim")
    for g, group in enumerate(GROUPS):
        expected = group_value(g, 0.0)[None, :] + times[:, None]
        if group == "jlim":
            expected[times >= 0.3 - 1e-12] = np.nan
        np.testing.assert_array_equal(values[:, layout[tau_path(group)]], expected)
    focus = values[:, layout[FOCUS_PATH]]
    assert focus.shape == (60, len(GROUPS))
    np.testing.assert_array_equal(focus[:, 0], 1000.0 + knee + times)
    assert np.isnan(focus[times >= 0.3 - 1e-12, jlim]).all()
    np.testing.assert_allclose(values[:, layout[Q_PATH]], 0.01 * J[None, :] + times[:, None])
    np.testing.assert_array_equal(values[:, layout[measure_path("effort")]][:, 0], 10.0 + times)
    ticks_logged = np.rint(times * CONTROL_HZ).astype(int)
    np.testing.assert_array_equal(
        values[:, layout[SATURATION_PATH]][:, 0], [n_saturated(k) for k in ticks_logged]
    )


def test_rerun_server_alone_serves_on_loopback_and_cleans_up() -> None:
    server = RerunServer()
    with pytest.raises(ValueError, match="must differ"):
        server.start(grpc_port=5555, web_port=5555)
    assert server.pid is None
    ours = f"wbmc-rerun-{os.getpid()}-*"
    before = set(Path(tempfile.gettempdir()).glob(ours))
    urls = server.start(grpc_port=None, web_port=None)  # free ports
    pid = server.pid
    try:
        assert pid is not None
        grpc, web = urlsplit(urls.grpc), urlsplit(urls.web)
        assert grpc.hostname == web.hostname == "127.0.0.1"
        listening = _listen_sockets(pid)
        assert {port for _, port in listening} == {grpc.port, web.port}
        assert all(addr == "0100007F" for addr, _ in listening), listening
        tmpdirs = set(Path(tempfile.gettempdir()).glob(ours)) - before
        assert len(tmpdirs) == 1 and (next(iter(tmpdirs)) / "config").is_dir()
    finally:
        server.stop()
    assert server.pid is None
    deadline = time.monotonic() + 5.0
    while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text()
    assert not any(p.exists() for p in tmpdirs)
    server.stop()  # idempotent
