"""The search on Ray Tune: a local Ray started here (all cores) or ``--address`` joins a
cluster; each trial scores one setting (:func:`wbmc.app.tune.trial.run_trial`) in a Ray worker."""

from __future__ import annotations

import logging
import math
import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from wbmc.app.tune.interrupt import Interrupts, study_stopper
from wbmc.app.tune.spec import Spec, grid_size
from wbmc.app.tune.trial import run_trial

HOW_TO_INSTALL = 'pip install -e ".[tune]"  (Ray Tune and Optuna)'
FAILED_OBJECTIVE = -1e9  # what a failed trial tells the searcher (the CSV says "failed")


def ray_available() -> bool:
    try:
        import ray  # noqa: F401
        import ray.tune  # noqa: F401
    except ImportError:
        return False
    return True


def search_space(spec: Spec) -> dict[str, Any]:
    from ray import tune

    space: dict[str, Any] = {}
    for v in spec.vary:
        if spec.search == "grid":
            import numpy as np

            grid = (
                np.geomspace(v.lo, v.hi, v.points) if v.log else np.linspace(v.lo, v.hi, v.points)
            )
            space[v.field] = tune.grid_search([float(x) for x in grid])
        elif v.log:
            space[v.field] = tune.loguniform(v.lo, v.hi)
        else:
            space[v.field] = tune.uniform(v.lo, v.hi)
    return space


def _trainable(config: dict[str, Any], spec: Spec) -> dict[str, Any]:
    values = {k: float(config[k]) for k in (v.field for v in spec.vary)}
    try:
        scores = run_trial(spec, values)
    except Exception as exc:  # a trial that raises is recorded as failed, not fatal
        return {"objective": FAILED_OBJECTIVE, "failed": 1, "error": f"{type(exc).__name__}: {exc}"}
    if not math.isfinite(scores["objective"]):
        return {**scores, "objective": FAILED_OBJECTIVE, "failed": 1, "error": "non-finite"}
    return {**scores, "failed": 0, "error": ""}


ADDRESS_PROBE_S = 5.0  # how long a TCP connect to --address may take before it is refused
PROCESS_GRACE_S = 5.0  # how long Ray's processes may take to end after ray.shutdown


class AddressError(ValueError):
    """``--address`` names no Ray cluster that answers (bad input: exit 2)."""


def _host_port(address: str) -> tuple[str, int] | None:
    """The host and port an ``--address`` names (``ray://host:port``, ``host:port``); None for
    the words Ray resolves itself (``auto``, ``local``)."""
    rest = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = rest.rpartition(":")
    if not sep:
        return None
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise AddressError(f"--address {address}: the port must be a number in [1, 65535]")
    return host.strip("[]") or "127.0.0.1", int(port)


def probe_address(address: str, timeout_s: float = ADDRESS_PROBE_S) -> None:
    """Refuse an address where nothing answers within ``timeout_s`` (Ray's own client retries
    for 30 s, its GCS connection longer), before Ray is asked to join it."""
    import socket

    target = _host_port(address)
    if target is None:
        return
    try:
        with socket.create_connection(target, timeout=timeout_s):
            pass
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise AddressError(
            f"--address {address}: no Ray cluster answers at {target[0]}:{target[1]} ({why}); "
            "allowed: the address of a running Ray head (ray://HOST:10001 for Ray Client)"
        ) from None


@contextmanager
def ray_session(address: str | None, interrupts: Interrupts) -> Iterator[None]:
    """A local Ray (all cores) or ``address`` joined, shut down on leaving (every process Ray
    started here ends with it). Ray's own signal handlers are replaced by ``interrupts``'.
    Without ``address``, a Ray this process already runs (a caller's ``ray.init``) is used
    as it is and left running."""
    import ray

    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    os.environ["TUNE_DISABLE_SIGINT_HANDLER"] = "1"  # ours stop the study (wbmc.app.tune.interrupt)
    if not address and ray.is_initialized():  # the caller's: neither started nor ended here
        interrupts.install()
        yield
        return
    if address:
        probe_address(address)
    try:
        try:
            if address:
                ray.init(address=address, log_to_driver=False, ignore_reinit_error=True)
            else:
                ray.init(
                    num_cpus=os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
                    ignore_reinit_error=True, configure_logging=False,
                )  # fmt: skip
        except SystemExit as exc:  # Ray's SIGTERM handler during ray.init: sys.exit(15)
            if exc.code != signal.SIGTERM:
                raise
            interrupts.note(signal.SIGTERM)
            raise KeyboardInterrupt from None
        except (ConnectionError, ValueError) as exc:
            if not address:
                raise
            hint = f" ({HOW_TO_INSTALL})" if "ray[client]" in str(exc) else ""
            raise AddressError(f"--address {address}: {exc}{hint}") from None
        finally:
            interrupts.install()  # ray.init made SIGTERM sys.exit(15)
        yield
    finally:
        started = _descendants()  # Ray's processes (raylet, GCS, workers), before they go
        ray.shutdown(wait_for_processes=True)
        _end_processes(started)


def _descendants() -> set[int]:
    """The pids of this process's descendants (Linux ``/proc``; empty elsewhere)."""
    children: dict[int, list[int]] = {}
    proc = Path("/proc")
    if not proc.is_dir():
        return set()
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry.name))
    found: set[int] = set()
    todo = [os.getpid()]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")  # a zombie has ended


def _end_processes(pids: set[int], grace_s: float = PROCESS_GRACE_S) -> None:
    """Wait up to ``grace_s`` for ``pids`` (Ray's workers outlive ``ray.shutdown`` briefly),
    then SIGKILL the rest: no Ray process outlives ``wbmc tune``."""
    deadline = time.monotonic() + grace_s
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    for pid in pids:
        if _alive(pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


class Study:
    """One search on the Ray joined by :func:`ray_session`. :meth:`run` returns a row per trial
    that ran: the varied values, every score, the objective (None when failed), ``failed`` and
    ``error``. Interrupted (:class:`~wbmc.app.tune.interrupt.Interrupts`), the trials that never
    ran or were stopped are not rows; after a second signal :meth:`rows_so_far` has the rows
    the progress callback saw."""

    def __init__(
        self, spec: Spec, out_dir: Path, interrupts: Interrupts, trials: int | None = None,
        progress: bool = True,
    ) -> None:  # fmt: skip
        self.spec, self.out_dir, self.interrupts = spec, out_dir, interrupts
        self.planned = self.trials_planned(spec, trials)
        self.bar = _progress(self.planned, progress)

    @staticmethod
    def trials_planned(spec: Spec, trials: int | None = None) -> int:
        """The study's trials: the grid's product of points, else the spec's (or ``trials``)."""
        return grid_size(spec.vary) if spec.search == "grid" else (trials or spec.trials)

    def run(self) -> list[dict[str, Any]]:
        import ray
        from ray import tune

        spec = self.spec
        if spec.search == "optuna":
            from ray.tune.search.optuna import OptunaSearch

            search_alg = OptunaSearch(metric="objective", mode="max", seed=spec.seed)
            num_samples = self.planned
        elif spec.search == "grid":
            search_alg = None
            num_samples = 1  # the grid's product is the trial count
        else:
            from ray.tune.search.basic_variant import BasicVariantGenerator

            search_alg = BasicVariantGenerator(random_state=spec.seed)
            num_samples = self.planned
        remote = ray.util.client.ray.is_connected()  # Ray Client: Tune runs on the cluster
        tuner = tune.Tuner(
            tune.with_parameters(_trainable, spec=spec),
            param_space=search_space(spec),
            tune_config=tune.TuneConfig(
                metric="objective", mode="max", num_samples=num_samples, search_alg=search_alg
            ),
            run_config=tune.RunConfig(
                name=spec.name,
                storage_path=str((self.out_dir / "ray").resolve()),
                verbose=0,
                callbacks=[self.bar],
                log_to_file=True,
                stop=study_stopper(self.interrupts, remote),
            ),  # fmt: skip
        )
        t0 = time.perf_counter()
        quiet = _QuietWhenInterrupted(self.interrupts)
        analysis = logging.getLogger("ray.tune.analysis.experiment_analysis")
        analysis.addFilter(quiet)
        try:
            with self.interrupts.deferring():
                grid = tuner.fit()
        finally:
            self.bar.close()
            analysis.removeFilter(quiet)
        rows = []
        for i, result in enumerate(grid):
            metrics = dict(result.metrics or {})
            if "failed" not in metrics and self.interrupts.interrupted:
                continue  # never ran, or stopped (or its worker ended) by the interrupt
            config = result.config or {}
            failed = bool(metrics.get("failed", 1)) or result.error is not None
            error = metrics.get("error") or (str(result.error) if result.error else "")
            rows.append(_row(spec, i, config, metrics, failed, error))
        for r in rows:
            r["wall_s_total"] = time.perf_counter() - t0
        return rows

    def rows_so_far(self) -> list[dict[str, Any]]:
        """The trials the progress callback saw complete with a result (local Ray only: with
        Ray Client the callback runs on the cluster)."""
        return [_row(self.spec, i, config, metrics, bool(metrics["failed"]), metrics["error"])
                for i, (config, metrics) in sorted(self.bar.finished.items())]  # fmt: skip


class _QuietWhenInterrupted(logging.Filter):
    """Ray's "Failed to fetch metrics" for the trials an interrupt stopped: expected, not shown
    (they are not rows; the summary counts them as not run)."""

    def __init__(self, interrupts: Interrupts) -> None:
        super().__init__()
        self.interrupts = interrupts

    def filter(self, record: logging.LogRecord) -> bool:
        return not (self.interrupts.interrupted and "Failed to fetch metrics" in record.msg)


def _row(
    spec: Spec, i: int, config: dict, metrics: dict, failed: bool, error: str
) -> dict[str, Any]:
    row: dict[str, Any] = {"trial": i}
    row.update({v.field: float(config.get(v.field, math.nan)) for v in spec.vary})
    for s in spec.scores:
        row[s] = metrics.get(s)
    row["objective"] = None if failed else metrics.get("objective")
    row["failed"] = int(failed)
    row["error"] = error
    return row


def run_search(
    spec: Spec, out_dir: Path, trials: int | None = None, address: str | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:  # fmt: skip
    """A whole search (Ray started and shut down here): :meth:`Study.run`'s rows."""
    interrupts = Interrupts()
    with ray_session(address, interrupts):
        return Study(spec, out_dir, interrupts, trials, progress).run()


def _progress(total: int, show: bool) -> Any:
    """Trials done and the best objective so far (a tqdm bar), as a Ray Tune callback."""
    from ray.tune import Callback

    class Progress(Callback):
        def __init__(self) -> None:
            self.done, self.best = 0, -math.inf
            self.finished: dict[int, tuple[dict, dict]] = {}  # trial index: (config, result)
            self.bar = None
            if show:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="trial", desc="wbmc tune", leave=False)

        def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            self.done += 1
            result = trial.last_result or {}
            if "failed" in result:  # it ran (a stopped trial has no result)
                self.finished[trials.index(trial)] = (dict(trial.config), dict(result))
            if not result.get("failed", 1):
                self.best = max(self.best, float(result.get("objective", -math.inf)))
            if self.bar is not None:
                self.bar.set_postfix_str(f"best {self.best:.4g}")
                self.bar.update(1)

        def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            self.done += 1
            if self.bar is not None:
                self.bar.update(1)

        def close(self) -> None:
            if self.bar is not None:
                self.bar.close()

    return Progress()


__all__ = [
    "HOW_TO_INSTALL", "AddressError", "Study", "probe_address", "ray_available", "ray_session",
    "run_search", "search_space",
]  # fmt: skip
