"""The per-tick logger: decimates control ticks, copies rows into buffers, sends them as columns.

:meth:`TickLogger.log_tick` is called every control tick (1 kHz). It logs a tick when
``1 / rate_hz`` of sim time passed since the last logged one (or time went back: a reset), copies
the row into a preallocated buffer of the :class:`~wbmc.app.recording.sender.Sender`'s pool, and
hands a full buffer (``flush_every`` of sim time, or ``max_wall_latency`` of wall time; a loop
running faster than real time fills up to :data:`MERGED_BATCHES` of them while the buffer is
younger than ``flush_every / 2`` of wall time: fewer, bigger sends) to the sender, which calls
:func:`send_batch`: one ``send_columns`` per scalar entity on the ``sim_time`` duration
timeline, then the CoM and the pushes. :meth:`TickLogger.send_static` sends the series names,
colours and styles and the blueprint.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from wbmc.app.recording.entities import (
    COM_PATH,
    FOCUS_PATH,
    MEASURE_LABELS,
    MEASURE_NAMES,
    PUSHES_PATH,
    Q_PATH,
    SATURATION_PATH,
    SIM_TIMELINE,
    TORQUE_EXTRA_GROUPS,
    blueprint,
    channels,
    check_attractor_names,
    check_names,
    default_focus,
    group_color,
    measure_path,
    tau_path,
)
from wbmc.app.recording.sender import Sender

if TYPE_CHECKING:
    import rerun as rr

    from wbmc.controller import ControlOutput
    from wbmc.measures import Measures

_TIME_EPS = 1e-9  # [s] tolerance of the decimation test (sim time accumulates rounding)


@dataclass
class Batch:
    """Preallocated rows waiting to be sent; ``values`` is (capacity, n_channels)."""

    times: np.ndarray
    values: np.ndarray
    com: np.ndarray
    pushes: list[tuple[np.ndarray, np.ndarray] | None]
    layout: list[tuple[str, slice, int]]  # each entity's columns and width (its layout)
    n: int = 0
    wall_start: float = 0.0


class _ArrowBatch:
    """A ready pyarrow array posing as a component batch (``rr.ComponentColumn`` input)."""

    __slots__ = ("_array",)

    def __init__(self, array: Any) -> None:
        self._array = array

    def as_arrow_array(self) -> Any:
        return self._array


MERGED_BATCHES = 8  # a loop faster than real time sends at most this many batches' rows at once


def send_batch(
    stream: rr.RecordingStream, batch: Batch, descriptor: Any, *, yield_gil: bool = False
) -> None:
    """Send a batch: one ``send_columns`` per scalar entity (all its instances, component
    ``descriptor``: ``rr.Scalars.descriptor_scalars()``), then the CoM and the pushes.
    ``yield_gil``: let other threads run every 4 entities (on the worker, so the control thread
    is not held up)."""
    import pyarrow as pa
    import rerun as rr

    n = batch.n
    nanos = np.rint(batch.times[:n] * 1e9).astype(np.int64)
    index = [rr.TimeColumn(SIM_TIMELINE, duration=nanos.astype("timedelta64[ns]"))]
    # Channel-major copy: channel c's rows are values[c * n : (c + 1) * n].
    values = batch.values[:n]
    for c, (path, columns, width) in enumerate(batch.layout):
        flat = pa.array(np.ascontiguousarray(values[:, columns]).reshape(-1))
        offsets = np.arange(0, (n + 1) * width, width, dtype=np.int32)
        column = rr.ComponentColumn(descriptor, _ArrowBatch(flat), offsets=offsets)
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


class TickLogger:
    """Decimates ticks into buffered rows and sends them through ``sender`` to ``stream``.

    See :class:`~wbmc.app.recording.Recorder` for the arguments. ``sinks_attached`` is set by the
    recorder: without a sink, full buffers are recycled unsent (rerun would buffer forever).
    """

    def __init__(
        self,
        stream: rr.RecordingStream,
        sender: Sender[Batch],
        joint_names: Sequence[str],
        attractor_names: Sequence[str],
        *,
        rate_hz: float = 100.0,
        flush_every: float = 0.25,
        max_wall_latency: float | None = 0.5,
        push_scale: float = 0.01,
        focus_joint: str | None = None,
        send_blueprint: bool = True,
        max_wait_s: float = 10.0,
        merge_fast: bool = True,
    ) -> None:
        import rerun as rr

        if not rate_hz > 0.0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        if not flush_every > 0.0:
            raise ValueError(f"flush_every must be > 0, got {flush_every}")
        self.joint_names = check_names("joint", joint_names)
        attractor_names = check_attractor_names(attractor_names)
        focus_joint = default_focus(self.joint_names, focus_joint)
        if send_blueprint and focus_joint not in self.joint_names:
            raise ValueError(f"focus joint {focus_joint!r} is not one of {self.joint_names}")
        self.stream = stream
        self.rate_hz = float(rate_hz)
        self.push_scale = float(push_scale)
        self.focus_joint = focus_joint
        self.send_blueprint = send_blueprint
        self.max_wall_latency = max_wall_latency
        self.max_wait_s = float(max_wait_s)
        self.sinks_attached = False
        self.closed = False
        self.rows_sent = 0
        self._sender = sender
        self._period = 1.0 / self.rate_hz
        self._last_time = -math.inf
        self._capacity = max(1, math.ceil(flush_every * self.rate_hz - 1e-9))
        # merge_fast: a full batch younger than this in wall time takes more rows, up to
        # MERGED_BATCHES batches' worth (a loop faster than real time: fewer, bigger sends)
        self.min_batch_wall_s = 0.5 * float(flush_every) if merge_fast else None
        self.clock = time.perf_counter  # [s] the wall clock of the batches' ages
        self._max_rows = self._capacity * (MERGED_BATCHES if merge_fast else 1)
        self._batch: Batch | None = None
        self._descriptor = rr.Scalars.descriptor_scalars()
        self._set_layout(attractor_names)

    def _set_layout(self, attractor_names: tuple[str, ...]) -> None:
        """The buffer's column layout (see :func:`channels`) and fresh buffers for it."""
        n = len(self.joint_names)
        self.attractor_names = attractor_names
        focus = self.focus_joint if self.focus_joint in self.joint_names else None
        self.channels = channels(self.joint_names, attractor_names, focus)
        self.paths = [path for path, _ in self.channels]
        layout, start = [], 0
        for path, width in self.channels:
            layout.append((path, slice(start, start + width), width))
            start += width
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
        cap = self._max_rows
        self._sender.new_pool(
            Batch(np.zeros(cap), np.zeros((cap, start)), np.zeros((cap, 3)), [None] * cap, layout)
            for _ in range(self._sender.n_buffers)
        )

    def set_attractors(
        self,
        attractor_names: Sequence[str],
        joint_names: Sequence[str] | None = None,
        focus_joint: str | None = None,
    ) -> bool:
        """Switch to another attractor set or robot: the pending rows are dispatched and the
        layout rebuilt (the focus joint: ``focus_joint``, else the same, else the new robot's
        first). Returns whether anything changed (then the static rows must be sent again)."""
        names = check_attractor_names(attractor_names)
        joints = self.joint_names if joint_names is None else check_names("joint", joint_names)
        if names == self.attractor_names and joints == self.joint_names:
            return False
        self.dispatch()
        if joints != self.joint_names:
            self.joint_names = joints
            if focus_joint in joints:
                self.focus_joint = focus_joint
            elif self.focus_joint not in joints:
                self.focus_joint = joints[0]
        self._set_layout(names)
        return True

    @property
    def has_rows(self) -> bool:
        """Whether rows were sent or are waiting in the current buffer."""
        return bool(self.rows_sent or (self._batch is not None and self._batch.n))

    def discard_pending(self) -> None:
        """Forget the rows of the current buffer (logged before any sink was attached)."""
        if self._batch is not None:
            self._batch.n = 0

    def send_static(self) -> None:
        """Series names, styles and the blueprint (sent again to every new set of sinks)."""
        import rerun as rr

        stream = self.stream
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
        if self.send_blueprint:
            stream.send_blueprint(
                blueprint(self.joint_names, self.attractor_names, self.focus_joint)
            )

    # ---------------------------------------------------------------- logging

    def wants(self, sim_time: float) -> bool:
        """Whether :meth:`log_tick` would log at ``sim_time`` (lets callers skip computing the
        tick's measures when it would not)."""
        last = self._last_time
        return not (last <= sim_time < last + self._period - _TIME_EPS)

    def idle_window(self) -> tuple[float, float]:
        """[lo, hi) of sim time [s] in which :meth:`log_tick` logs nothing (where
        :meth:`wants` is False): a loop may skip handing it those ticks."""
        last = self._last_time
        return (last, last + self._period - _TIME_EPS)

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
        if self._sender.error is not None:
            self._sender.raise_error()
        if self.closed:
            raise RuntimeError("the recorder is closed")
        tau = out.tau_attractors
        if len(tau) > len(self._attr_slices):
            extra = sorted(set(tau) - set(self.attractor_names))
            if extra:
                raise ValueError(f"attractors {extra} are not in the recorder's channels")
        batch = self._batch
        if batch is not None and sim_time < last:  # time went back (a reset): new batch
            self.dispatch()
            batch = None
        if batch is None:
            batch = self._sender.acquire(self.max_wait_s)
            if batch is None:  # every buffer waits on the sender: the row is dropped
                self._last_time = sim_time
                return False
            self._batch = batch
            batch.n = 0
            batch.wall_start = self.clock()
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

        if batch.n >= self._capacity:
            young = self.min_batch_wall_s
            if batch.n >= self._max_rows or not young or self._age(batch) >= young:
                self.dispatch()
        elif self.max_wall_latency is not None and self._age(batch) >= self.max_wall_latency:
            self.dispatch()
        return True

    def _age(self, batch: Batch) -> float:
        """The wall time [s] since the batch's first row."""
        return self.clock() - batch.wall_start

    def dispatch(self) -> None:
        """Hand the current buffer to the sender (its rows are dropped without a sink)."""
        batch = self._batch
        if batch is None:
            return
        self._batch = None
        if batch.n == 0 or not self.sinks_attached:  # without a sink rerun would buffer forever
            self._sender.release(batch)
            return
        self.rows_sent += batch.n
        self._sender.send(self._send, batch)

    def _send(self, batch: Batch) -> None:
        send_batch(self.stream, batch, self._descriptor, yield_gil=self._sender.background)
