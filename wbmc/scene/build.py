"""A scene made into a running :class:`~wbmc.sim.Simulation`: the model, attractors, events."""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from wbmc.attractors import Attractor
from wbmc.model import COMAN_XML, Robot, load_robot
from wbmc.scene.loader import Scene, load_scene
from wbmc.sim import Simulation, reset_posture


@lru_cache(maxsize=8)
def robot_for(
    xml_path: Path,
    effort_limit: float | None,
    contacts: tuple[str, ...] | None = None,
    servos_as_motors: bool = False,
) -> Robot:
    """A robot with a given effort limit (and contact sites), loaded once per combination."""
    return load_robot(
        xml_path,
        effort_limit=effort_limit,
        contact_sites=contacts,
        servos_as_motors=servos_as_motors,
    )


def default_robot(effort_limit: float | None) -> Robot:
    """The default robot (COMAN) with a given effort limit, loaded once per limit."""
    return robot_for(COMAN_XML, effort_limit)


def site_positions(
    robot: Robot,
    keyframe: str | None,
    sites: tuple[str, ...] | None = None,
    *,
    initial_q: Mapping[str, float] | None = None,
    base_height: float | None = None,
) -> dict[str, np.ndarray]:
    """World positions [m] of sites at a start posture (:func:`wbmc.sim.reset_posture`: the
    keyframe or ``qpos0``, then ``initial_q`` and ``base_height``); sites None: the robot's
    hands, their rest targets."""
    sites = robot.hand_sites if sites is None else sites
    data = mujoco.MjData(robot.mj)
    reset_posture(robot.mj, data, keyframe, initial_q, base_height)
    return {s: data.site(s).xpos.copy() for s in sites}


def simulation_from_scene(scene: Scene | Path | str) -> Simulation:
    """Build the simulation a scene describes (loading the file if given a path)."""
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    robot = robot_for(
        scene.model or COMAN_XML, scene.effort_limit, scene.contacts, scene.servos_as_motors
    )
    targets = site_positions(
        robot,
        scene.keyframe,
        tuple(scene.end_effectors),
        initial_q=scene.initial_q,
        base_height=scene.base_height,
    )

    def attractors() -> list[Attractor]:
        return scene.build_attractors(targets)

    return Simulation(
        robot,
        attractors(),
        keyframe=scene.keyframe,
        initial_q=scene.initial_q,
        base_height=scene.base_height,
        wbmc_joints=scene.wbmc_joints,
        wbmc_start=scene.wbmc_start,
        hold=scene.hold,
        gc_method=scene.gc_method,  # type: ignore[arg-type]
        attractor_factory=attractors,
        events=scene.events,
        scene=scene,
        realism=scene.realism,
    )
