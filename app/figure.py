"""The paper's Figs. 5-6 for a run: one joint's torque per attractor, its angle with limit and
JLim threshold, and the effort and three momenta over time."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from wbmc.attractors import color_of, label_of  # noqa: E402

GC_COLOR = "black"


def channel_color(name: str) -> str:
    """A torque channel's colour: GC black, each attractor its class's colour (the GUI's)."""
    return GC_COLOR if name == "gc" else color_of(name)


def channel_label(name: str) -> str:
    return "GC" if name == "gc" else label_of(name)


def torque_channels(arrays: dict[str, np.ndarray], j: int) -> list[str]:
    """The torque channels panel (a) draws for joint ``j``: GC and every attractor with a
    nonzero torque there (``tau_<name>`` arrays of a trace; the total is left out)."""
    names = []
    for key in arrays:
        if not key.startswith("tau_") or key == "tau_total":
            continue
        name = key[4:]
        if name == "gc" or np.any(arrays[key][:, j]):
            names.append(name)
    return names


def paper_figure(
    arrays: dict[str, np.ndarray],
    joint_names: tuple[str, ...],
    joint: str,
    q_limits: tuple[float, float],
    thresholds: tuple[float, float] | None,
    path: Path,
    title: str = "",
    wbmc_start: float | None = None,
) -> Path:
    """Write a 3 x 2 figure: (a) torques of ``joint`` per attractor, (b) its angle with limits
    and JLim thresholds, then effort E, |M v|, |h_lin|, |h_ang| (paper Figs. 5, 6)."""
    t = arrays["t"]
    j = joint_names.index(joint)
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    ax = axes[0, 0]
    for name in torque_channels(arrays, j):
        series = arrays[f"tau_{name}"][:, j]
        ax.plot(t, series, color=channel_color(name), label=channel_label(name), lw=1.2)
    ax.set_ylabel(f"{joint} torque [N m]")
    ax.set_title("(a) torque per attractor")
    ax.legend(fontsize=7, ncol=2)
    ax = axes[0, 1]
    ax.plot(t, arrays["q"][:, j], color="tab:blue", label=joint)
    for lim in q_limits:
        ax.axhline(lim, color="red", ls="-", lw=0.8)
    if thresholds is not None:
        for th in thresholds:
            ax.axhline(th, color="red", ls="--", lw=0.8)
    lo = min(arrays["q"][:, j].min(), q_limits[0]) - 0.05
    hi = max(arrays["q"][:, j].max(), (thresholds or q_limits)[0] + 0.1) + 0.05
    ax.set_ylim(lo, hi)
    ax.set_ylabel(f"{joint} angle [rad]")
    ax.set_title("(b) angle, limit (solid), JLim threshold (dashed)")
    panels = [
        ("effort", "effort E [N$^2$ m$^2$]"),
        ("momentum_joint", "|M v| (MomJ)"),
        ("momentum_linear", "|h_lin| [kg m/s]"),
        ("momentum_angular", "|h_ang| [kg m$^2$/s]"),
    ]
    for ax, (key, label) in zip(axes[1:].ravel(), panels, strict=True):
        ax.plot(t, arrays[key], color="tab:blue")
        ax.set_ylabel(label)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
        if wbmc_start is not None and wbmc_start > 0:
            ax.axvline(wbmc_start, color="gray", ls=":", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("sim time [s]")
    fig.suptitle(title, parse_math=False)  # a scene's text is shown as it is
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
