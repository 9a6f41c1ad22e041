"""``compare.png`` of ``wbmc compare``: runs A and B of a what-if side by side.

Three panels over sim time, A solid and B dashed, a vertical line where B's overrides start:
the studied joint's angle; its total torque (Eq. 1) and gravity-compensation torque (Eq. 3);
the effort E and the joint momentum |M v| (the paper's Sec. III measures).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = {"A": "tab:blue", "B": "tab:orange"}
STYLES = {"A": "-", "B": "--"}


def compare_figure(
    arrays_a: dict[str, np.ndarray],
    arrays_b: dict[str, np.ndarray],
    joint_names: tuple[str, ...],
    joint: str,
    path: Path,
    t_from: float = 0.0,
    title: str = "",
) -> Path:
    """Write the 3-panel figure of two traces (:meth:`wbmc.trace.Trace.arrays`) of the same
    robot; ``joint`` is the studied one, ``t_from`` [s] where B's overrides start."""
    j = joint_names.index(joint)
    runs = {"A": arrays_a, "B": arrays_b}
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    ax = axes[0]
    for label, arrays in runs.items():
        if len(arrays["t"]):
            ax.plot(arrays["t"], arrays["q"][:, j], STYLES[label], color=COLORS[label],
                    label=f"{label}: q", lw=1.3)  # fmt: skip
    ax.set_ylabel(f"{joint} angle [rad]")
    ax.set_title("(a) the studied joint's angle")
    ax = axes[1]
    for label, arrays in runs.items():
        if len(arrays["t"]):
            t, color, style = arrays["t"], COLORS[label], STYLES[label]
            ax.plot(t, arrays["tau_total"][:, j], style, color=color, lw=1.3,
                    label=f"{label}: total (Eq. 1)")  # fmt: skip
            ax.plot(t, arrays["tau_gc"][:, j], style, color=color, lw=0.8, alpha=0.55,
                    label=f"{label}: GC (Eq. 3)")  # fmt: skip
    ax.set_ylabel(f"{joint} torque [N m]")
    ax.set_title("(b) its total and gravity-compensation torques")
    ax = axes[2]
    twin = ax.twinx()
    for label, arrays in runs.items():
        if len(arrays["t"]):
            t, color = arrays["t"], COLORS[label]
            ax.plot(t, arrays["effort"], STYLES[label], color=color, lw=1.3,
                    label=f"{label}: effort E")  # fmt: skip
            twin.plot(t, arrays["momentum_joint"], ":", color=color, lw=1.1,
                      label=f"{label}: |M v|")  # fmt: skip
    ax.set_ylabel("effort E [N$^2$ m$^2$]")
    twin.set_ylabel("|M v| joint momentum (dotted)")
    ax.set_title("(c) the measures: effort (solid, dashed) and |M v| (dotted)")
    lines = ax.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=7, ncol=2)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.axvline(t_from, color="gray", ls=":", lw=1.0)
    for ax in axes[:2]:
        ax.legend(fontsize=7, ncol=2)
    axes[-1].set_xlabel(f"sim time [s] (dotted line: B's overrides from {t_from:g} s)")
    fig.suptitle(title, parse_math=False)  # a scene's and an override's text as it is
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
