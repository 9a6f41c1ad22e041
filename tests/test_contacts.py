"""Contacts for the controller come from MuJoCo every tick (sole touch sensors)."""

from __future__ import annotations

import mujoco
import numpy as np

from wbmc.contacts import SoleContacts
from wbmc.sim import Simulation, default_attractors
from wbmc.stepping.support import centre_of_pressure


def geometric_contacts(sim: Simulation) -> set[str]:
    """Independent reading: feet with a contact against the floor in MuJoCo's contact list."""
    m, d = sim.model, sim.data
    floor, feet = m.geom("floor").id, {m.geom("l_foot").id: "l_sole", m.geom("r_foot").id: "r_sole"}
    out = set()
    for c in d.contact[: d.ncon]:
        pair = {int(c.geom[0]), int(c.geom[1])}
        if floor in pair:
            out |= {feet[g] for g in pair if g in feet}
    return out


def test_double_support_standing(robot) -> None:
    sim = Simulation(robot, default_attractors())
    for _ in range(500):
        sim.step()
    assert sim.contacts(sim.data) == ("l_sole", "r_sole")
    assert set(sim.contacts(sim.data)) == geometric_contacts(sim)
    # the contact forces carry the robot's weight, and the CoP sits under the CoM
    points, forces = sim.contacts.forces(sim.model, sim.data)
    assert points.shape == forces.shape and len(points) >= 4  # the corners of two soles
    total = forces.sum(axis=0)
    assert abs(total[2] - robot.total_mass * 9.81) < 0.02 * robot.total_mass * 9.81
    assert np.all(forces[:, 2] >= 0.0)  # the floor pushes up on the feet
    cop = centre_of_pressure(points, forces)
    com = sim.data.subtree_com[sim.model.body("Waist").id]
    assert np.linalg.norm(cop[:2] - com[:2]) < 0.01


def test_lifted_foot_is_single_support(robot) -> None:
    sim = Simulation(robot, [])
    for _ in range(20):
        sim.step()
    data = sim.data
    # roll the robot onto its left foot: tilt the base about x by a little
    angle = 0.03
    data.qpos[3:7] = [np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0]
    mujoco.mj_forward(sim.model, data)
    assert SoleContacts(sim.model).touching(data) == ("r_sole",)
    assert geometric_contacts(sim) == {"r_sole"}
    # and into the air: flight
    data.qpos[2] += 0.05
    mujoco.mj_forward(sim.model, data)
    assert SoleContacts(sim.model).touching(data) == ()
    assert geometric_contacts(sim) == set()
