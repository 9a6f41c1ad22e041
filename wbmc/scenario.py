"""A scene file made into a running :class:`~wbmc.sim.Simulation`: attractors and events."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from wbmc.model import HAND_SITES, Coman, load_coman
from wbmc.scene import (
    Event,
    HoldEvent,
    MoveTargetEvent,
    PushEvent,
    Scene,
    SetWeightEvent,
    StartWbmcEvent,
    SwitchEvent,
    load_scene,
)
from wbmc.sim import ScheduledEvent, Simulation


@lru_cache(maxsize=4)
def coman_for(effort_limit: float) -> Coman:
    """The model with a given effort limit, loaded once per limit."""
    return load_coman(effort_limit=effort_limit)


def site_positions(coman: Coman, keyframe: str, sites=HAND_SITES) -> dict[str, np.ndarray]:
    """World positions [m] of sites at a keyframe (the hands' rest targets)."""
    data = mujoco.MjData(coman.mj)
    mujoco.mj_resetDataKeyframe(coman.mj, data, coman.mj.key(keyframe).id)
    mujoco.mj_kinematics(coman.mj, data)
    return {s: data.site(s).xpos.copy() for s in sites}


def scheduled(event: Event) -> ScheduledEvent | None:
    """The simulation-side action of one scene event (None for ``start_wbmc``: folded in)."""
    if isinstance(event, PushEvent):
        ev_push = event
        return ScheduledEvent(
            event.t,
            lambda sim: sim.add_push(ev_push.body, np.array(ev_push.force), ev_push.duration),
            f"push {event.body} {event.force} N for {event.duration} s",
        )
    if isinstance(event, MoveTargetEvent):
        ev_move = event

        def move(sim: Simulation) -> None:
            sim.attractor(f"ee_{ev_move.site}").target = np.array(ev_move.target, dtype=float)

        return ScheduledEvent(event.t, move, f"move {event.site} target to {event.target}")
    if isinstance(event, SetWeightEvent):
        ev_w = event
        return ScheduledEvent(
            event.t,
            lambda sim: setattr(sim.attractor(ev_w.attractor), "weight", float(ev_w.weight)),
            f"{event.attractor} weight {event.weight}",
        )
    if isinstance(event, SwitchEvent):
        ev_s = event
        return ScheduledEvent(
            event.t,
            lambda sim: setattr(sim.attractor(ev_s.attractor), "enabled", bool(ev_s.enabled)),
            f"{event.attractor} {'on' if event.enabled else 'off'}",
        )
    if isinstance(event, HoldEvent):
        ev_h = event
        return ScheduledEvent(
            event.t,
            lambda sim: sim.hold_joints(ev_h.joints, ev_h.duration),
            f"hold {', '.join(event.joints)} for {event.duration} s",
        )
    if isinstance(event, StartWbmcEvent):
        return None
    raise TypeError(f"unknown event {event!r}")


def simulation_from_scene(scene: Scene | Path | str) -> Simulation:
    """Build the simulation a scene describes (loading the file if given a path)."""
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    coman = coman_for(float(scene.effort_limit))
    targets = site_positions(coman, scene.keyframe, tuple(scene.end_effectors))

    def attractors():
        return scene.build_attractors(targets)

    events = [e for e in (scheduled(ev) for ev in scene.events) if e is not None]
    sim = Simulation(
        coman,
        attractors(),
        keyframe=scene.keyframe,
        wbmc_joints=scene.wbmc_joints,
        wbmc_start=scene.wbmc_start,
        hold=scene.hold,
        gc_method=scene.gc_method,  # type: ignore[arg-type]
        attractor_factory=attractors,
        events=events,
    )
    sim.scene = scene  # type: ignore[attr-defined]
    return sim
