"""The paper's Fig. 4 by the project's own MinEff on the 1-link robot: the torque of the
``gradient`` reading (``-k dE/dq``, blue) and of the ``effort_direction`` reading
(``-k E dE/dq / |dE/dq|``, red) against the link's angle over [-pi, pi], each normalised to
its largest magnitude, as the paper draws them.

Angle zero = link horizontal, positive = up (``assets/one_link/one_link.xml``). The effort
``E = tau_GC^2 = (m g l cos q)^2`` is smallest with the link vertical (+-pi/2): the gradient
reading vanishes there *and* at horizontal (0, +-pi, where E is largest), the effort-direction
reading grows monotonically away from vertical.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from wbmc.app.output import output_dir  # noqa: E402

from wbmc.attractors import MinEffort  # noqa: E402
from wbmc.model import REPO_ROOT, load_robot  # noqa: E402
from wbmc.state import RobotState, Workspace  # noqa: E402

ONE_LINK_XML = REPO_ROOT / "assets" / "one_link" / "one_link.xml"
READINGS = ("gradient", "effort_direction")


def fig4_data(samples: int = 721) -> dict[str, list[float]]:
    """``theta_rad`` and each reading's normalised MinEff torque at rest (v = 0), computed by
    the controller's own attractor on the 1-link robot's state (Eq. 3 with its fixed base)."""
    robot = load_robot(ONE_LINK_XML, effort_limit=10.0)
    ws = Workspace(robot)
    theta = np.linspace(-np.pi, np.pi, samples)
    taus = {r: np.empty(samples) for r in READINGS}
    attractors = {r: MinEffort(gain=1.0, reading=r, tau_max=0.0) for r in READINGS}
    v = np.zeros(robot.nv)
    for i, th in enumerate(theta):
        q = robot.q_from_mj(np.array([th]))
        state = RobotState.compute(ws, q, v, robot.contact_sites)
        for r, a in attractors.items():
            taus[r][i] = float(a.torque(state)[0])
    out = {"theta_rad": theta.tolist()}
    for r in READINGS:
        peak = float(np.abs(taus[r]).max())
        out[f"tau_{r}"] = (taus[r] / peak if peak > 0 else taus[r]).tolist()
    return out


def write_fig4(out_dir: Path, samples: int = 721) -> dict[str, list[float]]:
    """Write ``fig4.png`` and ``fig4.json`` into ``out_dir`` (created: a ``ValueError`` naming
    ``--out`` when it cannot be); returns the data."""
    out_dir = output_dir(out_dir, create=True)
    data = fig4_data(samples)
    (out_dir / "fig4.json").write_text(json.dumps(data))
    theta = np.array(data["theta_rad"])
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True)
    colors = {"gradient": MinEffort.color, "effort_direction": "#d62728"}
    titles = {
        "gradient": r"$\tau_{ME} = -k\,\nabla E$ (reading 'gradient')",
        "effort_direction": r"$\tau_{ME} = -k\,E\,\nabla E / |\nabla E|$ (reading "
        "'effort_direction')",
    }
    for ax, r in zip(axes, READINGS, strict=True):
        ax.plot(theta, data[f"tau_{r}"], color=colors[r], lw=2)
        ax.axhline(0.0, color="0.6", lw=0.8)
        for x in (-np.pi / 2, np.pi / 2):
            ax.axvline(x, color="0.75", ls="--", lw=0.8)
        ax.set_title(titles[r], fontsize=10)
        ax.set_ylabel("normalised torque")
        ax.set_ylim(-1.1, 1.1)
    axes[-1].set_xlabel("link angle q [rad] (0: horizontal, +-pi/2: vertical)")
    axes[-1].set_xticks(
        [-np.pi, -np.pi / 2, 0, np.pi / 2, np.pi], ["-pi", "-pi/2", "0", "pi/2", "pi"]
    )
    fig.suptitle("Fig. 4: MinEff on the 1-link robot (this project's attractor)", fontsize=11)
    fig.tight_layout()
    fig.savefig(out_dir / "fig4.png", dpi=120)
    plt.close(fig)
    return data


__all__ = ["READINGS", "fig4_data", "write_fig4"]
