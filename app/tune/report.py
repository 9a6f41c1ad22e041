"""The tuning run's files: ``results.csv`` (a row per trial), ``summary.json``, ``best.toml``
(a complete scene with the best setting) and the plots (the objective against each varied
value; the Pareto front of two scores)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from app.tune.spec import Spec  # noqa: E402
from app.tune.trial import factory  # noqa: E402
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


def write_best_scene(path: Path, spec: Spec, best: dict[str, Any]) -> None:
    values = {v.field: float(best[v.field]) for v in spec.vary}
    sim = factory(spec.scene, values)()
    text = scene_text(
        sim,
        name=f"{spec.name}_best",
        description=f"wbmc tune {spec.name}: the best of {spec.trials} trials (objective "
        f"{best['objective']:.6g}): " + ", ".join(f"{k} = {v:.6g}" for k, v in values.items()),
    )
    path.write_text(text)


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
    if spec.pareto is None or not ok:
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


def write_report(
    out_dir: Path, spec: Spec, rows: list[dict[str, Any]], default: dict[str, float],
    wall_s: float, address: str | None,
) -> dict[str, Any]:  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(out_dir / "results.csv", spec, rows)
    best = best_row(rows)
    summary: dict[str, Any] = {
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
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    if best is not None:
        write_best_scene(out_dir / "best.toml", spec, best)
    write_plots(
        out_dir, spec, rows, default["objective"] if math.isfinite(default["objective"]) else 0.0
    )
    return summary


__all__ = ["best_row", "pareto_front", "write_report"]
