"""The sender: a thread that makes the Rerun calls, fed from a bounded pool of row buffers.

The control loop never waits on Rerun: it takes a free buffer from the pool (:meth:`acquire`),
fills it, and hands it over (:meth:`send`); the sender thread sends it and puts it back. When
every buffer waits on a slow or stuck sink, :meth:`acquire` gives up after ``max_wait_s`` and the
row is dropped and counted (:attr:`rows_dropped`). With ``background=False`` there is no thread:
:meth:`send` sends in the caller. Nothing here imports Rerun; the calls are passed in.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterable
from functools import partial
from typing import Generic, TypeVar

B = TypeVar("B")

_Job = tuple[Callable[[], object], object, "queue.Queue[object] | None"]


def call_with_timeout(fn: Callable[[], object], timeout: float) -> bool:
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


class Sender(Generic[B]):
    """Runs sends (and other jobs) in order on one worker thread, or inline.

    Args:
        flush_sink: ``flush_sink(timeout_s)`` waits until the sinks took what was sent
            (``RecordingStream.flush``).
        disconnect: closes the sinks (``RecordingStream.disconnect``).
        background: run the jobs on a daemon thread (from :meth:`start` on); ``False`` runs
            them in the caller.
        n_buffers: buffers in the pool (default: 4 in the background, 1 inline).
    """

    def __init__(
        self,
        flush_sink: Callable[[float], object],
        disconnect: Callable[[], object],
        *,
        background: bool = True,
        n_buffers: int | None = None,
    ) -> None:
        self._flush_sink = flush_sink
        self._disconnect = disconnect
        self.background = background
        self.n_buffers = (4 if background else 1) if n_buffers is None else int(n_buffers)
        if self.n_buffers < 1:
            raise ValueError(f"n_buffers must be >= 1, got {n_buffers}")
        self.stall_s = 2.0  # a send running longer than this: the stream is down or behind
        self.error: BaseException | None = None  # raised in the caller by raise_error()
        self._free: queue.Queue[B] = queue.Queue()
        self._stats_lock = threading.Lock()
        self._rows_dropped = 0
        self._send_started: float | None = None  # when the worker's current job began
        self._jobs: queue.Queue[_Job | None] | None = queue.Queue() if background else None
        self._worker: threading.Thread | None = None

    def start(self) -> None:
        """Start the worker thread (in the background; jobs queue until then). Idempotent."""
        if self._jobs is not None and self._worker is None:
            self._worker = threading.Thread(
                target=self._work, name="wbmc-rerun-recorder", daemon=True
            )
            self._worker.start()

    # ---------------------------------------------------------------- the buffer pool

    def new_pool(self, buffers: Iterable[B]) -> None:
        """Replace the pool (buffers still being sent go back to their old pool)."""
        free: queue.Queue[B] = queue.Queue()
        for buffer in buffers:
            free.put(buffer)
        self._free = free

    def acquire(self, max_wait_s: float) -> B | None:
        """A free buffer, waiting up to ``max_wait_s`` (0: not at all); ``None`` when every
        buffer is still waiting on the sinks: the caller drops its row, counted here."""
        try:
            if max_wait_s > 0:
                return self._free.get(timeout=max_wait_s)
            return self._free.get_nowait()
        except queue.Empty:
            with self._stats_lock:
                self._rows_dropped += 1
            return None

    def release(self, buffer: B) -> None:
        """Put a buffer back unsent."""
        self._free.put(buffer)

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

    # ---------------------------------------------------------------- jobs

    def send(self, send: Callable[[B], object], buffer: B) -> None:
        """``send(buffer)`` on the worker (or now, inline), then ``buffer`` back to its pool."""
        pool = self._free
        if self._jobs is not None:
            self._jobs.put((partial(send, buffer), buffer, pool))
        else:
            try:
                send(buffer)
            finally:
                pool.put(buffer)

    def run(self, job: Callable[[], object]) -> None:
        """Run ``job`` (Rerun calls) after the sends queued so far, so the caller never waits."""
        if self._jobs is not None:
            self._jobs.put((job, None, None))
        else:
            job()

    def _work(self) -> None:
        assert self._jobs is not None
        while True:
            job = self._jobs.get()
            try:
                if job is None:
                    return
                if self.error is None:
                    with self._stats_lock:
                        self._send_started = time.monotonic()
                    job[0]()
            except BaseException as exc:  # surfaced in the caller's thread
                self.error = exc
            finally:
                with self._stats_lock:
                    self._send_started = None
                if job is not None and job[2] is not None:
                    job[2].put(job[1])
                self._jobs.task_done()

    def raise_error(self) -> None:
        """Raise (once) what a job raised on the worker."""
        err, self.error = self.error, None
        if err is not None:
            raise RuntimeError("sending to rerun failed on the recorder's thread") from err

    # ---------------------------------------------------------------- flush and stop

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait up to ``timeout`` s until the queued jobs ran and the sinks took the data.

        Returns whether it all happened in time (False: the sink is slow or down)."""
        deadline = time.monotonic() + timeout
        if self._jobs is not None:
            while self._jobs.unfinished_tasks:
                if time.monotonic() > deadline:
                    return False
                time.sleep(0.005)
        self.raise_error()
        return call_with_timeout(
            lambda: self._flush_sink(max(0.0, deadline - time.monotonic())),
            max(0.0, deadline - time.monotonic()),
        )

    def stop(self, deadline: float) -> bool:
        """Stop the worker and disconnect the sinks by ``deadline`` (``time.monotonic()``;
        the disconnect gets at least 0.5 s). Jobs still queued behind a stuck one are dropped.

        Returns whether both finished in time."""
        ok = True
        if self._worker is not None and self._jobs is not None:
            self._jobs.put(None)
            self._worker.join(timeout=max(0.0, deadline - time.monotonic()))
            ok = not self._worker.is_alive()
        left = max(0.5, deadline - time.monotonic())
        return call_with_timeout(self._disconnect, left) and ok
