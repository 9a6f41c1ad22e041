"""The :class:`Recorder` facade: one Rerun stream, its sinks, and the parts that feed it.

It composes a :class:`~wbmc.app.recording.tick_logger.TickLogger` (rows and columns), a
:class:`~wbmc.app.recording.sender.Sender` (the thread and the buffer pool) and, for :meth:`serve`,
a :class:`~wbmc.app.recording.server.RerunServer` (the ``rerun`` child).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from wbmc.app.recording.sender import Sender
from wbmc.app.recording.server import RerunServer, ServeUrls
from wbmc.app.recording.tick_logger import Batch, TickLogger

if TYPE_CHECKING:
    import numpy as np
    import rerun as rr

    from wbmc.controller import ControlOutput
    from wbmc.measures import Measures

DEFAULT_GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"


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
        merge_fast: a loop faster than real time sends fewer, bigger batches: a full batch less
            than ``flush_every / 2`` old in wall time takes more rows, up to 8 batches' worth
            (in real time every batch is sent at ``flush_every``); ``False``: every batch is sent
            at ``flush_every`` of sim time.
        max_wall_latency: also send a partial batch once its first row is this old in wall-clock
            seconds (keeps slow or stepped runs live); ``None`` disables.
        push_scale: arrow length per unit force [m/N].
        background: send batches on a worker thread (the loop only copies rows); ``False`` sends
            synchronously inside :meth:`log_tick`.
        focus_joint: the joint of the blueprint's "paper figure" view (the robot's studied
            joint); ``None``: the first of ``joint_names``.
        send_blueprint: send :func:`~wbmc.app.recording.blueprint` whenever sinks are attached.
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
        merge_fast: bool = True,
        push_scale: float = 0.01,
        background: bool = True,
        focus_joint: str | None = None,
        send_blueprint: bool = True,
        max_wait_s: float = 10.0,
    ) -> None:
        import rerun as rr

        self._rr = rr
        self.stream: rr.RecordingStream = rr.RecordingStream(
            application_id, recording_id=recording_id
        )
        stream = self.stream
        self._sender: Sender[Batch] = Sender(
            lambda timeout_s: stream.flush(timeout_sec=timeout_s),
            stream.disconnect,
            background=background,
        )
        self._logger = TickLogger(
            stream,
            self._sender,
            joint_names,
            attractor_names,
            rate_hz=rate_hz,
            flush_every=flush_every,
            max_wall_latency=max_wall_latency,
            merge_fast=merge_fast,
            push_scale=push_scale,
            focus_joint=focus_joint,
            send_blueprint=send_blueprint,
            max_wait_s=max_wait_s,
        )  # checks the arguments before the sender's thread starts
        self._sender.start()
        self._sinks: list[Any] = []
        self._server = RerunServer()
        self._urls: ServeUrls | None = None
        self._closed = False

    # ---------------------------------------------------------------- state

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints of the current channels."""
        return self._logger.joint_names

    @property
    def attractor_names(self) -> tuple[str, ...]:
        """The attractors of the current channels."""
        return self._logger.attractor_names

    @property
    def focus_joint(self) -> str | None:
        """The joint of the blueprint's "paper figure" view."""
        return self._logger.focus_joint

    @property
    def channels(self) -> list[tuple[str, int]]:
        """Every scalar entity and its instance count (:func:`~wbmc.app.recording.channels`)."""
        return self._logger.channels

    @property
    def stall_s(self) -> float:
        """A send running longer than this [s] counts as :attr:`stalled`."""
        return self._sender.stall_s

    @stall_s.setter
    def stall_s(self, value: float) -> None:
        self._sender.stall_s = float(value)

    @property
    def rows_dropped(self) -> int:
        """Rows not recorded because every buffer was waiting on a slow or stuck sink."""
        return self._sender.rows_dropped

    @property
    def stalled(self) -> bool:
        """Whether a send has been blocked for more than ``stall_s`` (Rerun down or behind)."""
        return self._sender.stalled

    @property
    def server_pid(self) -> int | None:
        """PID of the rerun server :meth:`serve` started (``None`` if none is running)."""
        return self._server.pid

    @property
    def urls(self) -> ServeUrls | None:
        """What :meth:`serve` returned, if it ran."""
        return self._urls

    def set_attractors(
        self,
        attractor_names: Sequence[str],
        joint_names: Sequence[str] | None = None,
        focus_joint: str | None = None,
    ) -> None:
        """Switch to another attractor set, or robot (a scene switch): the rows logged so far
        are sent, the channels of the new set get their series names and colours, and the
        blueprint shows them (its studied joint: ``focus_joint`` for a new robot, else the same,
        else the new robot's first). Call it from the thread that calls :meth:`log_tick`."""
        changed = self._logger.set_attractors(attractor_names, joint_names, focus_joint)
        if changed and self._sinks:
            self._sender.run(self._logger.send_static)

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

        Starts a :class:`~wbmc.app.recording.server.RerunServer` (``rerun --bind <host> --serve-web
        --port <grpc_port> --web-viewer-port <web_port>``: a gRPC proxy that buffers up to
        ``server_memory_limit`` for late viewers, plus the web viewer's HTTP server, with a
        private config dir), waits up to ``timeout`` s until both ports accept connections, and
        streams to it. The server stops in :meth:`close`. A port of ``None`` or 0 picks a free
        one.

        Returns:
            the URLs: ``web`` (open it in a browser) and ``grpc`` (for a native viewer:
            ``rerun <grpc>``).
        """
        if self._urls is not None:
            return self._urls
        self._check_can_attach()
        urls = self._server.start(
            host, grpc_port, web_port, server_memory_limit=server_memory_limit, timeout=timeout
        )
        self._add_sink(self._rr.GrpcSink(urls.grpc))
        self._urls = urls
        if open_browser:
            import webbrowser

            webbrowser.open(urls.web)
        return urls

    def _check_can_attach(self) -> None:
        if self._closed:
            raise RuntimeError("the recorder is closed")
        if self._sinks and self._logger.has_rows:
            raise RuntimeError(
                "attach every sink before logging: rerun re-creates all sinks when the set "
                "changes (the .rrd file would be truncated)"
            )

    def _add_sink(self, sink: Any) -> None:
        self._check_can_attach()
        if not self._sinks:
            self._logger.discard_pending()  # rows logged before any sink are not recorded
        self._sinks.append(sink)
        self._logger.sinks_attached = True
        self.stream.set_sinks(*self._sinks)
        self._logger.send_static()

    # ---------------------------------------------------------------- logging

    def wants(self, sim_time: float) -> bool:
        """Whether :meth:`log_tick` would log at ``sim_time`` (lets callers skip computing the
        tick's measures when it would not)."""
        return self._logger.wants(sim_time)

    def idle_window(self) -> tuple[float, float]:
        """[lo, hi) of sim time [s] in which :meth:`log_tick` logs nothing."""
        return self._logger.idle_window()

    def log_tick(
        self,
        sim_time: float,
        out: ControlOutput,
        q_joints: np.ndarray,
        measures: Measures,
        pushes: Sequence[tuple[np.ndarray, np.ndarray]] = (),
    ) -> bool:
        """Record one control tick if ``1 / rate_hz`` of sim time passed since the last row
        (:meth:`TickLogger.log_tick <wbmc.app.recording.tick_logger.TickLogger.log_tick>`: sim time
        [s], controller output, (n,) joint positions [rad], measures, pushes as world-frame
        (application point [m], force [N]) pairs). Returns whether the tick was logged."""
        return self._logger.log_tick(sim_time, out, q_joints, measures, pushes)

    def flush(self, timeout: float = 10.0) -> bool:
        """Send the buffered rows and wait up to ``timeout`` s until the sinks took them.

        Returns whether everything was sent in time (False: the sink is slow or down; the rows
        are still queued)."""
        if self._closed:
            return True
        deadline = time.monotonic() + timeout
        self._logger.dispatch()
        return self._sender.flush(max(0.0, deadline - time.monotonic()))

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
            self._logger.closed = True
            try:
                ok = self._sender.stop(deadline) and ok
            finally:
                self._server.stop()
        return ok

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
