"""An in-memory time series of a run: what the paper's Figs. 5, 6 and 8 plot."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wbmc.measures import measures
from wbmc.sim import StepResult


@dataclass
class Trace:
    """Samples of a run at ``rate_hz`` (decimated from the 1 kHz loop), in bounded memory.

    Per sample: time [s]; joint angles [rad]; tau_gc and each attractor's weighted torque
    [N m] (every joint); tau_total; effort E; |M v|; |h_lin|; |h_ang|; CoM [m]; contacts.
    When ``max_samples`` are held, every other sample is dropped and the rate halves: memory
    stays bounded whatever the run's duration (a 1-hour run keeps ~2 Hz), the figure and the
    metrics come from the samples kept.
    """

    joint_names: tuple[str, ...]
    rate_hz: float = 200.0
    t: list[float] = field(default_factory=list)
    q: list[np.ndarray] = field(default_factory=list)
    tau: dict[str, list[np.ndarray]] = field(default_factory=dict)
    effort: list[float] = field(default_factory=list)
    momentum_joint: list[float] = field(default_factory=list)
    momentum_linear: list[float] = field(default_factory=list)
    momentum_angular: list[float] = field(default_factory=list)
    com: list[np.ndarray] = field(default_factory=list)
    n_contacts: list[int] = field(default_factory=list)
    max_samples: int = 8000
    _next_t: float = -np.inf

    def add(self, res: StepResult) -> None:
        s = res.state
        if s.time + 1e-9 < self._next_t:
            return
        self._next_t = s.time + 1.0 / self.rate_hz
        m = measures(s)
        self.t.append(s.time)
        self.q.append(s.q_joints.copy())
        channels = {"gc": res.out.tau_gc, **res.out.tau_attractors, "total": res.out.tau_total}
        for name, tau in channels.items():
            self.tau.setdefault(name, []).append(np.array(tau, copy=True))
        self.effort.append(m.effort)
        self.momentum_joint.append(m.momentum_joint)
        self.momentum_linear.append(m.momentum_linear)
        self.momentum_angular.append(m.momentum_angular)
        self.com.append(m.com_world)
        self.n_contacts.append(len(s.contacts))
        if len(self.t) >= self.max_samples:
            self._halve()

    def _halve(self) -> None:
        """Keep every other sample (from the first), at half the rate."""
        for name in ("t", "q", "effort", "momentum_joint", "momentum_linear"):
            setattr(self, name, getattr(self, name)[::2])
        for name in ("momentum_angular", "com", "n_contacts"):
            setattr(self, name, getattr(self, name)[::2])
        self.tau = {k: v[::2] for k, v in self.tau.items()}
        self.rate_hz /= 2.0
        self._next_t = self.t[-1] + 1.0 / self.rate_hz

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {
            "t": np.array(self.t),
            "q": np.array(self.q),
            "effort": np.array(self.effort),
            "momentum_joint": np.array(self.momentum_joint),
            "momentum_linear": np.array(self.momentum_linear),
            "momentum_angular": np.array(self.momentum_angular),
            "com": np.array(self.com),
            "n_contacts": np.array(self.n_contacts),
        }
        for name, rows in self.tau.items():
            out[f"tau_{name}"] = np.array(rows)
        return out

    def joint(self, name: str) -> int:
        return self.joint_names.index(name)
