"""The search on Ray Tune: a local Ray started here (all cores) or ``--address`` joins a
cluster; each trial scores one setting (:func:`app.tune.trial.run_trial`) in a Ray worker."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

from app.tune.spec import Spec
from app.tune.trial import run_trial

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


def run_search(
    spec: Spec, out_dir: Path, trials: int | None = None, address: str | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:  # fmt: skip
    """Run the search; returns one row per trial: the varied values, every score, the
    objective (None when failed), ``failed`` and ``error``."""
    import ray
    from ray import tune

    n = trials or spec.trials
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    if address:
        ray.init(address=address, log_to_driver=False, ignore_reinit_error=True)
    else:
        ray.init(
            num_cpus=os.cpu_count() or 1, include_dashboard=False, log_to_driver=False,
            ignore_reinit_error=True, configure_logging=False,
        )  # fmt: skip
    try:
        if spec.search == "optuna":
            from ray.tune.search.optuna import OptunaSearch

            search_alg = OptunaSearch(metric="objective", mode="max", seed=spec.seed)
            num_samples = n
        elif spec.search == "grid":
            search_alg = None
            num_samples = 1  # the grid's product is the trial count
        else:
            from ray.tune.search.basic_variant import BasicVariantGenerator

            search_alg = BasicVariantGenerator(random_state=spec.seed)
            num_samples = n
        bar = _progress(n if spec.search != "grid" else _grid_size(spec), progress)
        tuner = tune.Tuner(
            tune.with_parameters(_trainable, spec=spec),
            param_space=search_space(spec),
            tune_config=tune.TuneConfig(
                metric="objective", mode="max", num_samples=num_samples, search_alg=search_alg
            ),
            run_config=tune.RunConfig(
                name=spec.name,
                storage_path=str((out_dir / "ray").resolve()),
                verbose=0,
                callbacks=[bar],
                log_to_file=True,
            ),  # fmt: skip
        )
        t0 = time.perf_counter()
        grid = tuner.fit()
        bar.close()
        rows = []
        for i, result in enumerate(grid):
            metrics = dict(result.metrics or {})
            config = result.config or {}
            failed = bool(metrics.get("failed", 1)) or result.error is not None
            row: dict[str, Any] = {"trial": i}
            row.update({v.field: float(config.get(v.field, math.nan)) for v in spec.vary})
            for s in spec.scores:
                row[s] = metrics.get(s)
            row["objective"] = None if failed else metrics.get("objective")
            row["failed"] = int(failed)
            row["error"] = metrics.get("error") or (str(result.error) if result.error else "")
            rows.append(row)
        rows.sort(key=lambda r: r["trial"])
        for r in rows:
            r["wall_s_total"] = time.perf_counter() - t0
        return rows
    finally:
        ray.shutdown()


def _grid_size(spec: Spec) -> int:
    size = 1
    for v in spec.vary:
        size *= v.points
    return size


def _progress(total: int, show: bool) -> Any:
    """Trials done and the best objective so far (a tqdm bar), as a Ray Tune callback."""
    from ray.tune import Callback

    class Progress(Callback):
        def __init__(self) -> None:
            self.done, self.best = 0, -math.inf
            self.bar = None
            if show:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="trial", desc="wbmc tune", leave=False)

        def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            self.done += 1
            result = trial.last_result or {}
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


__all__ = ["HOW_TO_INSTALL", "ray_available", "run_search", "search_space"]
