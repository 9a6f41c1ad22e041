"""Live Rerun streaming of the controller's signals (torques, joints, measures, CoM, pushes).

A :class:`Recorder` owns one explicit ``rr.RecordingStream`` (never the global one). The control
loop calls :meth:`Recorder.log_tick` every tick (1 kHz); it decimates to ``rate_hz``, copies the
row into preallocated numpy buffers, and sends full buffers in batches with ``send_columns`` on
the ``sim_time`` duration timeline (by default on a background thread, so the loop only pays for
the copy).

Channels (entity paths); a multi-instance ``Scalars`` entity is one series per instance, named
by its static ``SeriesLines``, and costs one ``send_columns`` per batch however many series::

    /tau/<group>              Scalars [N m], one instance per joint; group: every attractor,
                              then gc, total (Eq. 1, before the actuator limits) and cmd
                              (clipped: what the motors get)
    /q                        Scalars [rad], one instance per joint
    /focus                    Scalars [N m], one instance per group: every group's torque on the
                              focus joint (the paper's Fig. 5a), in the groups' colours
    /measures/<name>          Scalars: effort, momentum_joint, momentum_linear, momentum_angular
    /saturation/count         Scalars: joints at their torque limit
    /world/com                Points3D [m]
    /world/pushes             Arrows3D: origin = application point [m], vector = force * scale

Sinks: :meth:`Recorder.save` (.rrd file), :meth:`Recorder.connect_grpc` (an external viewer) and
:meth:`Recorder.serve` (a web viewer on 127.0.0.1). They combine (rerun's ``set_sinks``) but must
all be attached before the first row is sent: rerun re-creates every sink when the set changes,
which would truncate the .rrd file.

Security: rerun-sdk 0.41's ``serve_grpc()`` and ``serve_web_viewer()`` listen on 0.0.0.0 with no
bind argument, so :meth:`Recorder.serve` does not use them: it spawns the bundled ``rerun`` CLI
with ``--bind <host> --serve-web`` (gRPC proxy and web viewer, both on ``host``) and streams to
it as a gRPC client.

Importing this module is cheap: rerun and pyarrow are imported when a :class:`Recorder` is built
or :func:`blueprint` is called, and no server starts before :meth:`Recorder.serve`.
"""

from __future__ import annotations

import math
import os
import queue
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple
from urllib.parse import quote

import numpy as np

if TYPE_CHECKING:
    import rerun as rr
    import rerun.blueprint as rrb

    from wbmc.controller import ControlOutput
    from wbmc.measures import Measures

SIM_TIMELINE = "sim_time"
"""The duration timeline every temporal row is logged on [s]."""

TORQUE_EXTRA_GROUPS: tuple[str, ...] = ("gc", "total", "cmd")
"""The ``/tau/<group>`` groups logged besides the attractors."""

MEASURE_NAMES: tuple[str, ...] = (
    "effort",
    "momentum_joint",
    "momentum_linear",
    "momentum_angular",
)
MEASURE_LABELS: dict[str, str] = {
    "effort": "effort E [N^2 m^2]",
    "momentum_joint": "|M v| joint momentum",
    "momentum_linear": "|h_lin| [kg m/s]",
    "momentum_angular": "|h_ang| [kg m^2/s]",
}

Q_PATH = "/q"
FOCUS_PATH = "/focus"
COM_PATH = "/world/com"
PUSHES_PATH = "/world/pushes"
SATURATION_PATH = "/saturation/count"

DEFAULT_GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"

_TIME_EPS = 1e-9  # [s] tolerance of the decimation test (sim time accumulates rounding)
_SERVER_LOG = "rerun-server.log"


def tau_path(group: str) -> str:
    """Entity path of a torque group (an attractor, ``gc``, ``total``, ``cmd``): one instance
    per joint."""
    return f"/tau/{group}"


def measure_path(name: str) -> str:
    """Entity path of one of :data:`MEASURE_NAMES`."""
    return f"/measures/{name}"


_EXTRA_COLORS = {"gc": "#000000", "total": "#444444", "cmd": "#999999"}


def group_color(group: str) -> list[int]:
    """The RGB colour of a torque group: the attractor's own colour (as in the GUI and the
    figure, from its class), GC black, total and cmd greys."""
    from wbmc.attractors import color_of

    hex_color = _EXTRA_COLORS.get(group) or color_of(group)
    return [int(hex_color[i : i + 2], 16) for i in (1, 3, 5)]


def _check_names(kind: str, names: Sequence[str]) -> tuple[str, ...]:
    names = tuple(names)
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate {kind} names: {names}")
    for name in names:
        if not name or not all(c.isalnum() or c in "_-" for c in name):
            raise ValueError(f"{kind} name {name!r} must be [A-Za-z0-9_-]+ (an entity path part)")
    return names


def channels(
    joint_names: Sequence[str], attractor_names: Sequence[str], focus_joint: str | None = None
) -> list[tuple[str, int]]:
    """Every scalar entity and its instance count, in the order of the recorder's buffer
    columns (``/focus`` only with a ``focus_joint``)."""
    groups = (*attractor_names, *TORQUE_EXTRA_GROUPS)
    n = len(joint_names)
    out = [(tau_path(g), n) for g in groups]
    out.append((Q_PATH, n))
    if focus_joint is not None:
        out.append((FOCUS_PATH, len(groups)))
    out += [(measure_path(m), 1) for m in MEASURE_NAMES]
    out.append((SATURATION_PATH, 1))
    return out


def channel_paths(
    joint_names: Sequence[str], attractor_names: Sequence[str], focus_joint: str | None = None
) -> list[str]:
    """Every scalar entity path, in the order of the recorder's buffer columns."""
    return [path for path, _ in channels(joint_names, attractor_names, focus_joint)]


def blueprint(
    joint_names: Sequence[str],
    attractor_names: Sequence[str],
    focus_joint: str = "RKneeSag",
) -> rrb.Blueprint:
    """The viewer layout for studying the controller.

    Left: a tab per torque group (one TimeSeriesView per attractor, then gc, total and cmd, each
    with every joint as a series, so joints toggle in the legend), above the "paper figure" of
    ``focus_joint`` (every group's torque on that joint, ``/focus``). Right: the 3D ``/world``
    view (CoM, pushes) above tabs for the joint positions and the measures (a grid of one plot
    per measure plus the saturation count).
    """
    import rerun.blueprint as rrb

    joint_names = _check_names("joint", joint_names)
    attractor_names = _check_names("attractor", attractor_names)
    if focus_joint not in joint_names:
        raise ValueError(f"focus joint {focus_joint!r} is not one of {joint_names}")
    groups = (*attractor_names, *TORQUE_EXTRA_GROUPS)

    torque_tabs = rrb.Tabs(
        *[rrb.TimeSeriesView(origin=f"/tau/{g}", name=f"tau {g} [N m]") for g in groups],
        name="torques per group",
    )
    focus = rrb.TimeSeriesView(origin=FOCUS_PATH, name=f"{focus_joint}: torque contributions [N m]")
    measures = rrb.Grid(
        *[
            rrb.TimeSeriesView(origin=measure_path(m), name=MEASURE_LABELS[m])
            for m in MEASURE_NAMES
        ],
        rrb.TimeSeriesView(origin=SATURATION_PATH, name="saturated joints"),
        name="measures",
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(torque_tabs, focus, name="torques"),
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="world"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="/q", name="q [rad]"),
                    measures,
                    active_tab=1,
                ),
                row_shares=[1.0, 1.2],
            ),
            column_shares=[1.4, 1.0],
        ),
        collapse_panels=False,
    )


class ServeUrls(NamedTuple):
    """Where :meth:`Recorder.serve` serves: open ``web`` in a browser."""

    web: str
    grpc: str


@dataclass
class _Batch:
    """Preallocated rows waiting to be sent; ``values`` is (capacity, n_channels)."""

    times: np.ndarray
    values: np.ndarray
    com: np.ndarray
    pushes: list[tuple[np.ndarray, np.ndarray] | None]
    layout: list[tuple[str, slice, int]]  # each entity's columns and width (its layout)
    free: queue.Queue[_Batch]  # where it goes back once sent
    n: int = 0
    wall_start: float = 0.0


class _ArrowBatch:
    """A ready pyarrow array posing as a component batch (``rr.ComponentColumn`` input)."""

    __slots__ = ("_array",)

    def __init__(self, array: Any) -> None:
        self._array = array

    def as_arrow_array(self) -> Any:
        return self._array


def _fmt_host(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def _free_port(host: str) -> int:
    """A currently free TCP port on ``host`` (the OS picks; a small race is accepted)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _port_open(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.2):
            return True
    except OSError:
        return False


def rerun_cli_path() -> str:
    """The bundled ``rerun`` executable (the binary itself, not the Python wrapper script)."""
    import importlib.util

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        exe = Path(spec.origin).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
        if exe.exists():
            return str(exe)
    found = shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("the rerun CLI was not found (is rerun-sdk installed?)")
    return found


def rerun_cli_env(config_home: str | os.PathLike[str]) -> dict[str, str]:
    """Environment for the rerun CLI with a private config dir, analytics disabled there.

    A first run of the CLI prints (and may wait on) an analytics notice; a private
    ``XDG_CONFIG_HOME`` in which ``rerun analytics disable`` already ran avoids it and leaves the
    user's own rerun config alone.
    """
    env = dict(os.environ)
    env["XDG_CONFIG_HOME"] = str(config_home)
    config = Path(config_home) / "rerun" / "analytics.json"
    if not config.exists():
        subprocess.run(
            [rerun_cli_path(), "analytics", "disable"],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=30,
            check=False,
        )
    return env


def _stop_process(proc: subprocess.Popen[bytes], timeout: float = 5.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=timeout)


_TMP_PREFIX = "wbmc-rerun-"


def _prctl() -> Any:
    """libc's prctl, looked up in the parent (the child between fork and exec only calls it)."""
    import ctypes

    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _prctl() if sys.platform.startswith("linux") else None
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the rerun child, before exec (Linux): SIGTERM when the parent dies, even by SIGKILL."""
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, 15, 0, 0, 0)  # 15 = SIGTERM


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_tmpdirs(root: str | os.PathLike[str] | None = None) -> list[Path]:
    """Remove the temp folders of rerun servers whose app is gone (killed with SIGKILL, which
    leaves no chance to clean up); returns the folders removed."""
    removed = []
    for path in Path(root or tempfile.gettempdir()).glob(f"{_TMP_PREFIX}*"):
        pid_text = path.name[len(_TMP_PREFIX) :].split("-", 1)[0]
        if path.is_dir() and pid_text.isdigit() and not _pid_alive(int(pid_text)):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def _call_with_timeout(fn: Callable[[], object], timeout: float) -> bool:
    """Run ``fn`` on a daemon thread; whether it returned within ``timeout`` s (a Rerun call
    stuck on a dead sink must not hold up the caller)."""
    done = threading.Event()
    error: list[BaseException] = []

    def run() -> None:
        try:
            fn()
        except BaseException as exc:  # reported below
            error.append(exc)
        finally:
            done.set()

    threading.Thread(target=run, name="wbmc-rerun-call", daemon=True).start()
    finished = done.wait(timeout)
    if error:
        raise error[0]
    return finished


def _cleanup(proc_box: list[subprocess.Popen[bytes]], tmpdir: str | None) -> None:
    """Finalizer: stop the server child this recorder started and remove its temp dir."""
    for proc in proc_box:
        _stop_process(proc)
    proc_box.clear()
    if tmpdir is not None:
        shutil.rmtree(tmpdir, ignore_errors=True)


class Recorder:
    """Streams the controller's signals to Rerun, decimated and batched.

    Args:
        joint_names: the actuated joints, in the order of the controller's (n,) arrays.
        attractor_names: the attractors whose weighted torques ``out.tau_attractors`` holds.
        application_id: rerun application id (the viewer keys blueprints by it).
        recording_id: rerun recording id; ``None`` makes a fresh one.
        rate_hz: logging rate [Hz]: a tick is logged when ``sim_time`` advanced by at least
            ``1 / rate_hz`` since the last logged one (or went backwards: a reset).
        flush_every: rows are sent in batches covering this much sim time [s].
        max_wall_latency: also send a partial batch once its first row is this old in wall-clock
            seconds (keeps slow or stepped runs live); ``None`` disables.
        push_scale: arrow length per unit force [m/N].
        background: send batches on a worker thread (the loop only copies rows); ``False`` sends
            synchronously inside :meth:`log_tick`.
        focus_joint: the joint of the blueprint's "paper figure" view.
        send_blueprint: send :func:`blueprint` whenever sinks are attached.
        max_wait_s: how long :meth:`log_tick` may wait for a free buffer when every one waits
            on a slow sink, before it drops the row (counted in :attr:`rows_dropped`). 0: never
            wait (a real-time loop); the default suits offline runs, which record every row
            unless the sink is stuck.
    """

    def __init__(
        self,
        joint_names: Sequence[str],
        attractor_names: Sequence[str],
        *,
        application_id: str = "wbmc",
        recording_id: str | None = None,
        rate_hz: float = 100.0,
        flush_every: float = 0.25,
        max_wall_latency: float | None = 0.5,
        push_scale: float = 0.01,
        background: bool = True,
        focus_joint: str = "RKneeSag",
        send_blueprint: bool = True,
        max_wait_s: float = 10.0,
    ) -> None:
        import pyarrow as pa
        import rerun as rr

        if not rate_hz > 0.0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        if not flush_every > 0.0:
            raise ValueError(f"flush_every must be > 0, got {flush_every}")
        self.joint_names = _check_names("joint", joint_names)
        self.attractor_names = _check_names("attractor", attractor_names)
        clash = set(self.attractor_names) & set(TORQUE_EXTRA_GROUPS)
        if clash:
            raise ValueError(f"attractor names clash with the torque groups: {sorted(clash)}")
        if send_blueprint and focus_joint not in self.joint_names:
            raise ValueError(f"focus joint {focus_joint!r} is not a joint")
        self._rr = rr
        self._pa = pa
        self.rate_hz = float(rate_hz)
        self.push_scale = float(push_scale)
        self.focus_joint = focus_joint
        self._send_blueprint = send_blueprint
        self._max_wall_latency = max_wall_latency
        self.max_wait_s = float(max_wait_s)

        self.stream: rr.RecordingStream = rr.RecordingStream(
            application_id, recording_id=recording_id
        )
        self._sinks: list[Any] = []
        self._urls: ServeUrls | None = None
        self._proc_box: list[subprocess.Popen[bytes]] = []
        self._tmpdir: str | None = None
        self._finalizer = weakref.finalize(self, _cleanup, self._proc_box, None)

        self._period = 1.0 / self.rate_hz
        self._last_time = -math.inf
        self._capacity = max(1, math.ceil(flush_every * self.rate_hz - 1e-9))
        self._rows_sent = 0
        self._closed = False
        self._error: BaseException | None = None
        self._descriptor = rr.Scalars.descriptor_scalars()
        self._n_batches = 4 if background else 1
        self._batch: _Batch | None = None
        self._stats_lock = threading.Lock()
        self._rows_dropped = 0
        self._send_started: float | None = None  # when the sender's current send began
        self.stall_s = 2.0  # a send running longer than this: the stream is down or behind
        self._set_layout(self.attractor_names)
        self._full: queue.Queue[_Batch | Callable[[], None] | None] | None = None
        self._worker: threading.Thread | None = None
        if background:
            self._full = queue.Queue()
            self._worker = threading.Thread(
                target=self._work, name="wbmc-rerun-recorder", daemon=True
            )
            self._worker.start()

    def _set_layout(self, attractor_names: tuple[str, ...]) -> None:
        """The buffer's column layout (see :func:`channels`) and fresh batches for it."""
        n = len(self.joint_names)
        self.attractor_names = attractor_names
        focus = self.focus_joint if self.focus_joint in self.joint_names else None
        self.channels = channels(self.joint_names, attractor_names, focus)
        self.paths = [path for path, _ in self.channels]
        layout, start = [], 0
        for path, width in self.channels:
            layout.append((path, slice(start, start + width), width))
            start += width
        self._layout = layout
        n_groups = len(attractor_names) + len(TORQUE_EXTRA_GROUPS)
        slices = [sl for _, sl, _ in layout]
        self._attr_slices = list(zip(attractor_names, slices, strict=False))
        k = len(attractor_names)
        self._gc, self._total, self._cmd, self._q = slices[k : k + 4]
        # /focus copies the focus joint's column of every group
        self._focus: slice | None = None
        self._focus_src = np.zeros(0, dtype=np.intp)
        if focus is not None:
            self._focus = slices[n_groups + 1]
            j = self.joint_names.index(focus)
            self._focus_src = np.array([g * n + j for g in range(n_groups)], dtype=np.intp)
        self._meas = slice(slices[-len(MEASURE_NAMES) - 1].start, start)
        self._free: queue.Queue[_Batch] = queue.Queue()
        for _ in range(self._n_batches):
            self._free.put(
                _Batch(
                    times=np.zeros(self._capacity),
                    values=np.zeros((self._capacity, start)),
                    com=np.zeros((self._capacity, 3)),
                    pushes=[None] * self._capacity,
                    layout=layout,
                    free=self._free,
                )
            )

    def set_attractors(
        self, attractor_names: Sequence[str], joint_names: Sequence[str] | None = None
    ) -> None:
        """Switch to another attractor set, or robot (a scene switch): the rows logged so far
        are sent, the channels of the new set get their series names and colours, and the
        blueprint shows them (its studied joint: the same, or the new robot's first). Call it
        from the thread that calls :meth:`log_tick`."""
        names = _check_names("attractor", attractor_names)
        clash = set(names) & set(TORQUE_EXTRA_GROUPS)
        if clash:
            raise ValueError(f"attractor names clash with the torque groups: {sorted(clash)}")
        joints = self.joint_names if joint_names is None else _check_names("joint", joint_names)
        if names == self.attractor_names and joints == self.joint_names:
            return
        self._dispatch()
        if joints != self.joint_names:
            self.joint_names = joints
            if self.focus_joint not in joints:
                self.focus_joint = joints[0]
        self._set_layout(names)
        if self._sinks:
            self._run_on_sender(self._send_static)

    def _run_on_sender(self, job: Callable[[], None]) -> None:
        """Run ``job`` (rerun calls) on the sender thread, so the caller never waits on Rerun."""
        if self._full is not None:
            self._full.put(job)
        else:
            job()

    @property
    def rows_dropped(self) -> int:
        """Rows not recorded because every buffer was waiting on a slow or stuck sink."""
        with self._stats_lock:
            return self._rows_dropped

    @property
    def stalled(self) -> bool:
        """Whether a send has been blocked for more than ``stall_s`` (Rerun down or behind)."""
        with self._stats_lock:
            started = self._send_started
        return started is not None and time.monotonic() - started > self.stall_s

    # ---------------------------------------------------------------- sinks

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Also stream to an .rrd file (overwritten). Returns the path."""
        path = Path(path)
        self._add_sink(self._rr.FileSink(str(path)))
        return path

    def connect_grpc(self, url: str = DEFAULT_GRPC_URL) -> str:
        """Also stream to a running viewer or gRPC proxy (e.g. ``rerun --serve-grpc``)."""
        self._add_sink(self._rr.GrpcSink(url))
        return url

    def serve(
        self,
        host: str = "127.0.0.1",
        grpc_port: int | None = 9876,
        web_port: int | None = 9090,
        *,
        server_memory_limit: str = "1GiB",
        open_browser: bool = False,
        timeout: float = 20.0,
    ) -> ServeUrls:
        """Serve the recording to a web viewer; both servers listen on ``host`` only.

        Spawns the bundled ``rerun`` CLI as ``rerun --bind <host> --serve-web --port <grpc_port>
        --web-viewer-port <web_port>`` (a gRPC proxy that buffers up to
        ``server_memory_limit`` for late viewers, plus the web viewer's HTTP server) with a
        private config dir, waits until both ports accept connections, and streams to it. The
        server stops in :meth:`close`. A port of ``None`` or 0 picks a free one.

        Returns:
            the URLs: ``web`` (open it in a browser) and ``grpc`` (for a native viewer:
            ``rerun <grpc>``).
        """
        if self._urls is not None:
            return self._urls
        self._check_can_attach()
        grpc_port = grpc_port or _free_port(host)
        web_port = web_port or _free_port(host)
        if grpc_port == web_port:
            raise ValueError("grpc_port and web_port must differ")
        for port in (grpc_port, web_port):
            if _port_open(host, port):
                raise OSError(f"port {port} on {host} is already in use")
        if self._tmpdir is None:
            remove_stale_tmpdirs()
            self._tmpdir = tempfile.mkdtemp(prefix=f"{_TMP_PREFIX}{os.getpid()}-")
            self._finalizer.detach()
            self._finalizer = weakref.finalize(self, _cleanup, self._proc_box, self._tmpdir)
        env = rerun_cli_env(Path(self._tmpdir) / "config")
        cmd = [
            rerun_cli_path(),
            "--bind",
            host,
            "--serve-web",
            "--port",
            str(grpc_port),
            "--web-viewer-port",
            str(web_port),
            "--server-memory-limit",
            server_memory_limit,
        ]
        log_path = Path(self._tmpdir) / _SERVER_LOG
        with open(log_path, "wb") as log:
            proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                preexec_fn=_die_with_parent if _PRCTL is not None else None,
                start_new_session=True,  # a Ctrl-C in the terminal goes to the app, which stops it
            )
        self._proc_box.append(proc)
        deadline = time.monotonic() + timeout
        while not (_port_open(host, grpc_port) and _port_open(host, web_port)):
            if proc.poll() is not None or time.monotonic() > deadline:
                _stop_process(proc)
                self._proc_box.remove(proc)
                tail = log_path.read_text(errors="replace")[-2000:]
                raise RuntimeError(f"the rerun server did not start ({cmd}):\n{tail}")
            time.sleep(0.05)
        h = _fmt_host(host)
        grpc_url = f"rerun+http://{h}:{grpc_port}/proxy"
        web_url = f"http://{h}:{web_port}/?url={quote(grpc_url, safe='')}"
        self._add_sink(self._rr.GrpcSink(grpc_url))
        self._urls = ServeUrls(web=web_url, grpc=grpc_url)
        if open_browser:
            import webbrowser

            webbrowser.open(web_url)
        return self._urls

    @property
    def server_pid(self) -> int | None:
        """PID of the rerun server :meth:`serve` started (``None`` if none is running)."""
        return self._proc_box[0].pid if self._proc_box else None

    @property
    def urls(self) -> ServeUrls | None:
        """What :meth:`serve` returned, if it ran."""
        return self._urls

    def _check_can_attach(self) -> None:
        if self._closed:
            raise RuntimeError("the recorder is closed")
        if self._sinks and (self._rows_sent or (self._batch is not None and self._batch.n)):
            raise RuntimeError(
                "attach every sink before logging: rerun re-creates all sinks when the set "
                "changes (the .rrd file would be truncated)"
            )

    def _add_sink(self, sink: Any) -> None:
        self._check_can_attach()
        if not self._sinks and self._batch is not None:
            self._batch.n = 0  # rows logged before any sink are not recorded
        self._sinks.append(sink)
        self.stream.set_sinks(*self._sinks)
        self._send_static()

    def _send_static(self) -> None:
        """Series names, styles and the blueprint (sent again to every new set of sinks)."""
        rr, stream = self._rr, self.stream
        stream.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        groups = (*self.attractor_names, *TORQUE_EXTRA_GROUPS)
        joints = list(self.joint_names)
        for group in groups:
            stream.log(tau_path(group), rr.SeriesLines(names=joints), static=True)
        stream.log(Q_PATH, rr.SeriesLines(names=joints), static=True)
        if self._focus is not None:
            colors = [group_color(g) for g in groups]
            stream.log(FOCUS_PATH, rr.SeriesLines(names=list(groups), colors=colors), static=True)
        for m in MEASURE_NAMES:
            stream.log(measure_path(m), rr.SeriesLines(names=MEASURE_LABELS[m]), static=True)
        stream.log(SATURATION_PATH, rr.SeriesLines(names="saturated joints"), static=True)
        stream.log(COM_PATH, rr.Points3D.from_fields(radii=0.03, colors=[255, 170, 0]), static=True)
        stream.log(PUSHES_PATH, rr.Arrows3D.from_fields(colors=[230, 40, 40]), static=True)
        if self._send_blueprint:
            stream.send_blueprint(
                blueprint(self.joint_names, self.attractor_names, self.focus_joint)
            )

    # ---------------------------------------------------------------- logging

    def wants(self, sim_time: float) -> bool:
        """Whether :meth:`log_tick` would log at ``sim_time`` (lets callers skip computing the
        tick's measures when it would not)."""
        last = self._last_time
        return not (last <= sim_time < last + self._period - _TIME_EPS)

    def log_tick(
        self,
        sim_time: float,
        out: ControlOutput,
        q_joints: np.ndarray,
        measures: Measures,
        pushes: Sequence[tuple[np.ndarray, np.ndarray]] = (),
    ) -> bool:
        """Record one control tick if ``1 / rate_hz`` of sim time passed since the last row.

        Args:
            sim_time: simulation time [s].
            out: this tick's controller output.
            q_joints: (n,) joint positions [rad].
            measures: this tick's measures.
            pushes: active external pushes as (application point [m], force [N]) pairs, world
                frame; an empty sequence clears the arrows.

        Returns:
            whether the tick was logged.
        """
        last = self._last_time
        if last <= sim_time < last + self._period - _TIME_EPS:
            return False
        if self._error is not None:
            self._raise_worker_error()
        if self._closed:
            raise RuntimeError("the recorder is closed")
        tau = out.tau_attractors
        if len(tau) > len(self._attr_slices):
            extra = sorted(set(tau) - set(self.attractor_names))
            if extra:
                raise ValueError(f"attractors {extra} are not in the recorder's channels")
        batch = self._batch
        if batch is not None and sim_time < last:  # time went back (a reset): new batch
            self._dispatch()
            batch = None
        if batch is None:
            try:
                if self.max_wait_s > 0:
                    batch = self._free.get(timeout=self.max_wait_s)
                else:
                    batch = self._free.get_nowait()
            except queue.Empty:  # every buffer waits on the sender: drop the row
                self._last_time = sim_time
                with self._stats_lock:
                    self._rows_dropped += 1
                return False
            self._batch = batch
            batch.n = 0
            batch.wall_start = time.perf_counter()
        self._last_time = sim_time

        k = batch.n
        batch.times[k] = sim_time
        row = batch.values[k]
        for name, sl in self._attr_slices:
            t = tau.get(name)
            if t is None:
                row[sl] = np.nan
            else:
                row[sl] = t
        row[self._gc] = out.tau_gc
        row[self._total] = out.tau_total
        row[self._cmd] = out.tau_cmd
        row[self._q] = q_joints
        if self._focus is not None:
            row[self._focus] = row[self._focus_src]
        row[self._meas] = (
            measures.effort,
            measures.momentum_joint,
            measures.momentum_linear,
            measures.momentum_angular,
            np.count_nonzero(out.saturated),
        )
        batch.com[k] = measures.com_world
        if pushes:
            points = np.array([p for p, _ in pushes], dtype=float).reshape(-1, 3)
            forces = np.array([f for _, f in pushes], dtype=float).reshape(-1, 3)
            batch.pushes[k] = (points, forces * self.push_scale)
        else:
            batch.pushes[k] = None
        batch.n = k + 1

        if batch.n >= self._capacity or (
            self._max_wall_latency is not None
            and time.perf_counter() - batch.wall_start >= self._max_wall_latency
        ):
            self._dispatch()
        return True

    def _dispatch(self) -> None:
        """Hand the current batch to the worker (or send it now when synchronous)."""
        batch = self._batch
        if batch is None:
            return
        self._batch = None
        if batch.n == 0 or not self._sinks:  # without a sink rerun would buffer forever
            batch.free.put(batch)
            return
        self._rows_sent += batch.n
        if self._full is not None:
            self._full.put(batch)
        else:
            try:
                self._send(batch)
            finally:
                batch.free.put(batch)

    def _work(self) -> None:
        assert self._full is not None
        while True:
            job = self._full.get()
            try:
                if job is None:
                    return
                if self._error is None:
                    with self._stats_lock:
                        self._send_started = time.monotonic()
                    if isinstance(job, _Batch):
                        self._send(job)
                    else:
                        job()
            except BaseException as exc:  # surfaced in the caller's thread
                self._error = exc
            finally:
                with self._stats_lock:
                    self._send_started = None
                if isinstance(job, _Batch):
                    job.free.put(job)
                self._full.task_done()

    def _raise_worker_error(self) -> None:
        err, self._error = self._error, None
        if err is not None:
            raise RuntimeError("sending to rerun failed on the recorder's thread") from err

    def _send(self, batch: _Batch) -> None:
        """Send a batch: one ``send_columns`` per scalar entity (all its instances), then the
        CoM and the pushes."""
        rr, pa, stream = self._rr, self._pa, self.stream
        n = batch.n
        nanos = np.rint(batch.times[:n] * 1e9).astype(np.int64)
        index = [rr.TimeColumn(SIM_TIMELINE, duration=nanos.astype("timedelta64[ns]"))]
        # Channel-major copy: channel c's rows are values[c * n : (c + 1) * n].
        values = batch.values[:n]
        desc = self._descriptor
        yield_gil = self._worker is not None
        for c, (path, columns, width) in enumerate(batch.layout):
            flat = pa.array(np.ascontiguousarray(values[:, columns]).reshape(-1))
            offsets = np.arange(0, (n + 1) * width, width, dtype=np.int32)
            column = rr.ComponentColumn(desc, _ArrowBatch(flat), offsets=offsets)
            stream.send_columns(path, indexes=index, columns=[column])
            if yield_gil and c % 4 == 3:
                time.sleep(0)  # let the control thread take the GIL (the worker holds it)
        stream.send_columns(
            COM_PATH, indexes=index, columns=rr.Points3D.columns(positions=batch.com[:n])
        )
        rows = batch.pushes[:n]
        lengths = [0 if r is None else len(r[0]) for r in rows]
        present = [r for r in rows if r is not None]
        if present:
            origins = np.concatenate([r[0] for r in present])
            vectors = np.concatenate([r[1] for r in present])
        else:
            origins = vectors = np.zeros((0, 3))
        stream.send_columns(
            PUSHES_PATH,
            indexes=index,
            columns=rr.Arrows3D.columns(origins=origins, vectors=vectors).partition(lengths),
        )

    def flush(self, timeout: float = 10.0) -> bool:
        """Send the buffered rows and wait up to ``timeout`` s until the sinks took them.

        Returns whether everything was sent in time (False: the sink is slow or down; the rows
        are still queued)."""
        if self._closed:
            return True
        deadline = time.monotonic() + timeout
        self._dispatch()
        if self._full is not None:
            while self._full.unfinished_tasks:
                if time.monotonic() > deadline:
                    return False
                time.sleep(0.005)
        self._raise_worker_error()
        return _call_with_timeout(
            lambda: self.stream.flush(timeout_sec=max(0.0, deadline - time.monotonic())),
            max(0.0, deadline - time.monotonic()),
        )

    def close(self, timeout: float = 10.0) -> bool:
        """Flush, stop the worker, disconnect the sinks and stop the server :meth:`serve` started.

        Idempotent, and never waits longer than about ``timeout`` s: with a stuck sink the
        rows still queued are dropped (returns False). The .rrd file is complete after a
        True."""
        if self._closed:
            return True
        deadline = time.monotonic() + timeout
        ok = False
        try:
            ok = self.flush(timeout=timeout)
        finally:
            self._closed = True
            if self._worker is not None and self._full is not None:
                self._full.put(None)
                self._worker.join(timeout=max(0.0, deadline - time.monotonic()))
                ok = ok and not self._worker.is_alive()
            try:
                left = max(0.5, deadline - time.monotonic())
                ok = _call_with_timeout(self.stream.disconnect, left) and ok
            finally:
                self._finalizer()
        return ok

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_rrd(path: str | os.PathLike[str]) -> tuple[dict[str, dict[str, list]], set[str], list]:
    """Temporal rows per entity (``{path: {column: values}}``, sorted by sim_time), the static
    entity paths, and the file's blueprint stores."""
    import pyarrow as pa
    from rerun.chunk import RrdReader

    path = Path(path)

    reader = RrdReader(path)
    temporal: dict[str, dict[str, list]] = {}
    static: set[str] = set()
    for chunk in reader.stream().to_chunks():
        if chunk.is_static:
            static.add(chunk.entity_path)
            continue
        batch = chunk.to_record_batch()
        cols = temporal.setdefault(chunk.entity_path, {})
        for field in batch.schema:
            if field.name.startswith("rerun.controls"):
                continue
            column = batch.column(field.name)
            if pa.types.is_duration(field.type):  # exact integer nanoseconds
                column = column.cast(pa.int64())
            cols.setdefault(field.name, []).extend(column.to_pylist())
    for cols in temporal.values():
        order = np.argsort(cols[SIM_TIMELINE], kind="stable")
        for name in cols:
            cols[name] = [cols[name][i] for i in order]
    return temporal, static, reader.blueprints()


def read_static(path: str | os.PathLike[str]) -> dict[str, dict[str, list]]:
    """The static rows of an .rrd per entity (``{path: {column: values}}``): series names,
    colours, styles."""
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, list]] = {}
    for chunk in RrdReader(Path(path)).stream().to_chunks():
        if not chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        cols = out.setdefault(chunk.entity_path, {})
        for field in batch.schema:
            cols[field.name] = batch.column(field.name).to_pylist()
    return out


def scalar_series(
    temporal: dict[str, dict[str, list]], path: str, instance: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time [s], values) of one series from :func:`read_rrd`'s temporal rows: instance
    ``instance`` of entity ``path`` (e.g. a joint's index in ``/tau/<group>`` or ``/q``)."""
    cols = temporal[path]
    t = np.array(cols[SIM_TIMELINE], dtype=np.int64) / 1e9
    return t, np.array([v[instance] for v in cols["Scalars:scalars"]], dtype=float)


def scalar_rows(temporal: dict[str, dict[str, list]], path: str) -> tuple[np.ndarray, np.ndarray]:
    """(sim_time [s] (m,), values (m, instances)) of a multi-instance scalar entity."""
    cols = temporal[path]
    t = np.array(cols[SIM_TIMELINE], dtype=np.int64) / 1e9
    return t, np.array(cols["Scalars:scalars"], dtype=float)
