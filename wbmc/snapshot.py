"""What the loop publishes: copies of a simulation's state for other threads (the UI).

:class:`Snapshot` is one publish of the loop (:mod:`wbmc.loop`); :func:`robot_fields` builds
the part of it that belongs to one robot (a comparison publishes robot B's beside A's).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wbmc.measures import Measures, measures
from wbmc.overlay import OverlayData, overlay_data
from wbmc.realism import RealismSettings
from wbmc.sim import SimStatus, Simulation, StepResult


class RecentMedian:
    """The median of the last ``size`` samples, in a fixed ring buffer; recomputed after every
    ``every`` new samples (the status line needs no more, and a median costs ~10 us)."""

    def __init__(self, size: int = 500, every: int = 100) -> None:
        self._ring = np.zeros(size, dtype=np.int64)
        self._count = 0
        self._every = every
        self._median = 0.0
        self._at = 0  # the count the median was computed at

    def __len__(self) -> int:
        return min(self._count, len(self._ring))

    def add(self, x: int) -> None:
        self._ring[self._count % len(self._ring)] = x
        self._count += 1

    def median(self) -> float:
        if self._count and (self._at == 0 or self._count - self._at >= self._every):
            self._median = float(np.median(self._ring[: len(self)]))
            self._at = self._count
        return self._median


@dataclass(frozen=True)
class TickView:
    """One tick's controller signals, copied (n-vectors in the model's joint order).

    Attributes:
        time: sim time [s]; q_joints: joint angles [rad].
        tau_gc, tau_total, tau_cmd: [N m] (see :class:`~wbmc.controller.ControlOutput`).
        tau_attractors: each attractor's weighted torque [N m], by name.
        n_saturated: joints at their torque limit.
        measures: effort and momenta of the tick.
        pushes: (application point [m], force [N]) of the pushes acting.
    """

    time: float
    q_joints: np.ndarray
    tau_gc: np.ndarray
    tau_attractors: dict[str, np.ndarray]
    tau_total: np.ndarray
    tau_cmd: np.ndarray
    n_saturated: int
    measures: Measures
    pushes: tuple[tuple[np.ndarray, np.ndarray], ...]

    @classmethod
    def of(cls, res: StepResult) -> TickView:
        out, state = res.out, res.state
        return cls(
            time=float(state.time),
            q_joints=state.q_joints.copy(),
            tau_gc=out.tau_gc.copy(),
            tau_attractors=_copied(out.tau_attractors),
            tau_total=out.tau_total.copy(),
            tau_cmd=out.tau_cmd.copy(),
            n_saturated=out.n_saturated,
            measures=measures(state),
            pushes=tuple((p.copy(), f.copy()) for p, f in res.pushes),
        )


@dataclass(frozen=True)
class AttractorView:
    """An attractor's identity and current parameter values (plain Python, a copy), and what
    the page calls its site (a per-site attractor: the model's label of it, else "")."""

    name: str
    kind: str
    values: dict[str, Any]
    site_label: str = ""


def attractor_views(sim: Simulation) -> tuple[AttractorView, ...]:
    """Copies of the simulation's attractors' identities and values (in the loop thread)."""

    def label(a: Any) -> str:
        site = getattr(a, "site", None)
        return sim.robot.site_label(site) if isinstance(site, str) and site else ""

    return tuple(AttractorView(a.name, a.kind, a.values(), label(a)) for a in sim.attractors)


@dataclass
class Snapshot:
    """A copy of what the UI shows, taken by the loop thread (safe to read anywhere)."""

    sim_time: float = 0.0
    xpos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    xquat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    status: SimStatus = field(default_factory=SimStatus)
    paused: bool = False
    realtime_factor: float = 0.0
    tick_us: float = 0.0  # median controller tick (state + torques) [us]
    tick_name: str = ""  # which tick runs: "compiled" or "python (<why>)"
    step_us: float = 0.0  # median full step incl. mj_step [us]
    contacts: tuple[str, ...] = ()
    last: TickView | None = None
    wbmc_on: bool = False
    serial: int = 0  # increments on every publish
    resets: int = 0  # increments on every reset / scene load
    error: str = ""  # last request or tick error, shown to the user
    overlay: OverlayData | None = None
    attractors: tuple[AttractorView, ...] = ()
    scene: str = ""
    speed: float = 1.0  # sim time per wall time asked for (real-time pacing)
    joint_anchor: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [m], world
    joint_axis: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # unit, world
    extra: dict[str, Any] = field(default_factory=dict)  # each producer's output, by name
    robot: str = ""  # the robot's MJCF file (a scene switch may change it)
    # the history (wbmc.history) and a comparison
    history_span: tuple[float, float] = (0.0, 0.0)  # sim times [s] that can be shown again
    history_bytes: int = 0  # what the history holds [bytes] (both robots)
    in_past: bool = False  # showing a moment of the history (the newer moments still kept)
    settings_pending: bool = False  # in the past, settings changed: the branch starts with them
    b: Snapshot | None = None  # robot B of a comparison (its own fields only), else None
    editing: str = "a"  # which robot the board edits: "a" or "b"
    realism: RealismSettings = field(default_factory=RealismSettings)  # its knobs
    # the stepping attractor's floor overlay (SwingFoot.overlay, copies) while it is on, else None
    stepping: dict[str, Any] | None = None

    def attractor(self, name: str) -> AttractorView | None:
        return next((a for a in self.attractors if a.name == name), None)


class AttractorViews:
    """:func:`attractor_views` of one simulation, rebuilt only when an attractor was assigned
    to (its version) or the set changed (the loop thread)."""

    def __init__(self) -> None:
        self._key: tuple = ()
        self._views: tuple[AttractorView, ...] = ()

    def __call__(self, sim: Simulation) -> tuple[AttractorView, ...]:
        key = tuple((id(a), a.version) for a in sim.attractors)
        if key != self._key:
            self._views = attractor_views(sim)
            self._key = key
        return self._views


def _copied(torques: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    copied = getattr(torques, "copied", None)  # (the compiled tick's rows: one copy of them)
    return copied() if copied is not None else {k: v.copy() for k, v in torques.items()}


def stepping_overlay(sim: Simulation) -> dict[str, Any] | None:
    """What the page draws for the stepping attractor (:meth:`SwingFoot.overlay`: the capture
    point, the feet-in-place region, the footstep, the steps taken; copies, ~0.1 ms), only
    while one is in the set, enabled with a weight and the WBMC runs; else None (nothing is
    computed). In the loop thread."""
    if not sim.wbmc_on:
        return None
    attractors = sim.controller.attractor_set
    for a in attractors.active(attractors.releasing):
        drawn = a.overlay()
        if drawn is not None:
            return drawn
    return None


def robot_fields(sim: Simulation, last: StepResult | None, views: AttractorViews) -> dict[str, Any]:
    """The snapshot fields of one robot: its pose, joints, status, last tick, contacts,
    overlay and attractors (copies)."""
    d = sim.data
    return {
        "sim_time": sim.time,
        "xpos": d.xpos.copy(),
        "xquat": d.xquat.copy(),
        "status": sim.status,
        "contacts": last.state.contacts if last is not None else (),
        "last": TickView.of(last) if last is not None else None,
        "joint_anchor": d.xanchor.copy(),
        "joint_axis": d.xaxis.copy(),
        "wbmc_on": sim.wbmc_on,
        "overlay": overlay_data(sim.model, d, sim.last_contacts, sim.contacts),
        "attractors": views(sim),
        "robot": str(sim.robot.xml_path),
        "scene": sim.scene.name if sim.scene is not None else "",
        "tick_name": sim.controller.tick_name,
        "realism": sim.realism.settings,
        "stepping": stepping_overlay(sim),
    }
