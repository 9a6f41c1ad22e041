"""The tuning run's files: ``results.csv`` (a row per trial), ``summary.json``, ``best.toml``
(a complete scene with the best setting) and the plots (the objective against each varied
value; the Pareto front of two scores).

An interrupted study (:mod:`wbmc.app.tune.interrupt`) writes the rows of the trials that ran,
``interrupted: true`` in the summary and no ``best.toml``: the best of the trials that ran is
``best_so_far.toml``, whose first lines say the study was interrupted after k of n trials."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from wbmc.app.tune.spec import Spec  # noqa: E402
from wbmc.app.tune.trial import factory  # noqa: E402

from wbmc.scene import scene_text  # noqa: E402
from wbmc.scores import SCORES  # noqa: E402


def best_row(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    ok = [r for r in rows if not r["failed"] and r["objective"] is not None]
    return max(ok, key=lambda r: r["objective"]) if ok else None


def write_csv(path: Path, spec: Spec, rows: list[dict[str, Any]]) -> None:
    columns = ["trial", *(v.field for v in spec.vary), *spec.scores, "objective", "failed", "error"]
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({c: ("" if r.get(c) is None else r.get(c)) for c in columns})


def write_best_scene(
    path: Path, spec: Spec, best: dict[str, Any], interrupted: Interruption | None = None
) -> None:
    """The best setting as a complete scene; interrupted, a comment header says so and the
    scene is named ``<spec>_best_so_far``."""
    values = {v.field: float(best[v.field]) for v in spec.vary}
    sim = factory(spec.scene, values)()
    if interrupted is None:
        name, of = f"{spec.name}_best", f"the best of {spec.trials} trials"
        header = ""
    else:
        name = f"{spec.name}_best_so_far"
        of = f"the best so far, {interrupted.ran} of {interrupted.planned} trials run"
        header = (
            f"# wbmc tune {spec.name} was INTERRUPTED ({interrupted.signal}) after "
            f"{interrupted.ran} of {interrupted.planned} trials:\n# this is the best of the "
            "trials that ran, not the study's result.\n"
        )
    text = scene_text(
        sim,
        name=name,
        description=f"wbmc tune {spec.name}: {of} (objective {best['objective']:.6g}): "
        + ", ".join(f"{k} = {v:.6g}" for k, v in values.items()),
    )
    path.write_text(header + text)


def pareto_front(x: np.ndarray, y: np.ndarray, x_high: bool, y_high: bool) -> np.ndarray:
    """Indices of the points no other point beats in both scores (their senses given)."""
    sx = x if x_high else -x
    sy = y if y_high else -y
    front = []
    for i in range(len(x)):
        dominated = np.any((sx >= sx[i]) & (sy >= sy[i]) & ((sx > sx[i]) | (sy > sy[i])))
        if not dominated:
            front.append(i)
    return np.array(front, dtype=int)


def write_plots(out_dir: Path, spec: Spec, rows: list[dict[str, Any]], default: float) -> None:
    ok = [r for r in rows if not r["failed"] and r["objective"] is not None]
    if not ok:  # nothing to draw (every trial failed, or none ran before an interrupt)
        return
    obj = np.array([r["objective"] for r in ok], dtype=float)
    n = len(spec.vary)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.4), squeeze=False)
    for ax, v in zip(axes[0], spec.vary, strict=True):
        x = np.array([r[v.field] for r in ok], dtype=float)
        ax.scatter(x, obj, s=22, color="#1f77b4")
        ax.axhline(default, color="0.4", ls="--", lw=1, label="the scene's own setting")
        if v.log:
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel(v.field)
        ax.set_ylabel("objective")
        ax.legend(fontsize=7)
    fig.suptitle(f"wbmc tune {spec.name}: which values matter", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "objective_vs_values.png", dpi=110)
    plt.close(fig)
    if spec.pareto is None:
        return
    a, b = spec.pareto
    x = np.array([r[a] for r in ok], dtype=float)
    y = np.array([r[b] for r in ok], dtype=float)
    front = pareto_front(x, y, SCORES[a].higher_is_better, SCORES[b].higher_is_better)
    fig, ax = plt.subplots(figsize=(4.6, 3.6))
    ax.scatter(x, y, s=18, color="0.6", label="trials")
    order = front[np.argsort(x[front])]
    ax.plot(x[order], y[order], "o-", color="#d62728", label="Pareto front")
    ax.set_xlabel(f"{a} [{SCORES[a].unit}]")
    ax.set_ylabel(f"{b} [{SCORES[b].unit}]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "pareto.png", dpi=110)
    plt.close(fig)


@dataclass(frozen=True)
class Interruption:
    """How a study ended early: the signal's name, the trials that ran and those planned."""

    signal: str
    ran: int
    planned: int


def write_report(
    out_dir: Path, spec: Spec, rows: list[dict[str, Any]], default: dict[str, float],
    wall_s: float, address: str | None, interrupted: Interruption | None = None,
) -> dict[str, Any]:  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(out_dir / "results.csv", spec, rows)
    best = best_row(rows)
    summary: dict[str, Any] = {
        "interrupted": interrupted is not None,
        "backend": "ray",
        "address": address or "local",
        "spec": spec.source,
        "scene": str(spec.scene),
        "search": spec.search,
        "seed": spec.seed,
        "trials": len(rows),
        "failed_trials": sum(r["failed"] for r in rows),
        "best_objective": None if best is None else best["objective"],
        "best_values": None if best is None else {v.field: best[v.field] for v in spec.vary},
        "best_scores": None if best is None else {s: best[s] for s in spec.scores},
        "default_objective": (
            default["objective"] if math.isfinite(default["objective"]) else None
        ),
        "default_scores": {s: default.get(s) for s in spec.scores},
        "default_error": default.get("error", ""),
        "wall_time_s": round(wall_s, 2),
    }
    if interrupted is not None:
        summary["signal"] = interrupted.signal
        summary["trials_planned"] = interrupted.planned
        summary["trials_not_run"] = interrupted.planned - len(rows)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    if best is not None:
        name = "best.toml" if interrupted is None else "best_so_far.toml"
        write_best_scene(out_dir / name, spec, best, interrupted)
    write_plots(
        out_dir, spec, rows, default["objective"] if math.isfinite(default["objective"]) else 0.0
    )
    return summary


__all__ = ["Interruption", "best_row", "pareto_front", "write_report"]
