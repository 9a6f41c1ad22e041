"""Stopping a study on SIGINT (Ctrl-C) or SIGTERM: the first signal stops it cleanly, the
second at once.

Ray has handlers of its own: ``ray.init`` makes SIGTERM ``sys.exit(15)`` in the driver and Ray
Tune makes the first SIGINT end the loop with the never-run trials left pending (which the
results then showed as failed). ``wbmc tune`` disables Tune's (``TUNE_DISABLE_SIGINT_HANDLER``)
and installs :class:`Interrupts` again after ``ray.init``. While the search runs (inside
:meth:`Interrupts.deferring`), the first signal only sets an event that the study's
:class:`~ray.tune.Stopper` (:func:`study_stopper`) reads: Ray Tune stops every running trial
and starts no new one, ``Tuner.fit`` returns the trials that ran, Ray is shut down and the
files are written. Outside it (the default setting's score, Ray starting) and on a second
signal, the handler raises :class:`KeyboardInterrupt`. The exit code is ``128 + signal``:
130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

HANDLED = (signal.SIGINT, signal.SIGTERM)


class Interrupts:
    """The study's SIGINT / SIGTERM handlers; :attr:`signum` is the first signal received."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.event = threading.Event()  # set by the first signal
        self._deferred = False
        self._previous: dict[int, Any] = {}

    def install(self) -> None:
        """(Re)install the handlers (``ray.init`` replaces SIGTERM's); the first install
        remembers the handlers :meth:`restore` puts back."""
        for sig in HANDLED:
            previous = signal.signal(sig, self._handle)
            self._previous.setdefault(sig, previous)

    def restore(self) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous.clear()

    def note(self, signum: int) -> None:
        """Record ``signum`` as the interrupt (when it came through another handler)."""
        if self.signum is None:
            self.signum = signum
        self.event.set()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        first = self.signum is None
        self.note(signum)
        if not first or not self._deferred:
            raise KeyboardInterrupt

    @contextmanager
    def deferring(self) -> Iterator[None]:
        """Inside: the first signal only sets :attr:`event` (the stopper ends the study)."""
        self._deferred = True
        try:
            yield
        finally:
            self._deferred = False

    @property
    def interrupted(self) -> bool:
        return self.event.is_set()

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum or signal.SIGINT).name

    @property
    def exit_code(self) -> int:
        """128 + the signal's number (the shell's convention): 130 SIGINT, 143 SIGTERM."""
        return 128 + int(self.signum or signal.SIGINT)


def study_stopper(interrupts: Interrupts, remote: bool = False) -> Any:
    """A Ray Tune stopper that ends the whole study once :attr:`Interrupts.event` is set (Ray
    Tune checks ``stop_all`` on every step of its loop; a trial is never stopped alone).

    With Ray Client (``remote``) Tune runs on the cluster, where the event is not: a flag actor
    carries it there, set by a thread of this process when the event is."""
    from ray.tune import Stopper

    if not remote:

        class StudyStopper(Stopper):  # no closure: Tune pickles its config (tuner.pkl)
            def __init__(self, event: threading.Event) -> None:
                self.event: threading.Event | None = event

            def __getstate__(self) -> dict[str, Any]:  # an event does not pickle
                return {"event": None}

            def __call__(self, trial_id: str, result: dict[str, Any]) -> bool:
                return False

            def stop_all(self) -> bool:
                return self.event is not None and self.event.is_set()

        return StudyStopper(interrupts.event)

    import ray

    flag = ray.remote(num_cpus=0)(_StopFlag).remote()

    def carry() -> None:
        interrupts.event.wait()
        ray.get(flag.set.remote())

    threading.Thread(target=carry, name="wbmc-tune-stop", daemon=True).start()

    class RemoteStopper(Stopper):
        """Asks the flag at most every 0.5 s (pickled to the cluster with the flag's handle)."""

        def __init__(self) -> None:
            self.checked, self.stop = 0.0, False

        def __call__(self, trial_id: str, result: dict[str, Any]) -> bool:
            return False

        def stop_all(self) -> bool:
            import time

            now = time.monotonic()
            if not self.stop and now - self.checked >= 0.5:
                self.checked = now
                self.stop = bool(ray.get(flag.is_set.remote()))
            return self.stop

    return RemoteStopper()


class _StopFlag:
    """The interrupt, as a Ray actor (Ray Client: Tune's loop runs on the cluster)."""

    def __init__(self) -> None:
        self.stop = False

    def set(self) -> None:
        self.stop = True

    def is_set(self) -> bool:
        return self.stop


__all__ = ["HANDLED", "Interrupts", "study_stopper"]
