"""The controller as a library: the torques for one state, no simulation loop.

:func:`wbmc.model.load_robot` loads COMAN (pinocchio and MuJoCo models, joint names, limits);
:class:`wbmc.controller.WbmcController` with the default attractors is the WBMC of the paper
behind one call: give it a configuration ``q`` and velocity ``v`` (pinocchio's coordinates)
and it returns the gravity compensation, each attractor's weighted torque and the total,
clipped to the actuator limits. Here COMAN stands at its ``stand`` keyframe on both soles
with the right knee moving at ``--knee-speed``; the script prints the knee's torque part by
part (the attractors that give it none left out), their sum and the command.

    python examples/library_only.py [--knee-speed 1.0]
"""

from __future__ import annotations

import argparse

import numpy as np

from wbmc.controller import WbmcController
from wbmc.model import load_robot
from wbmc.sim import default_attractors


def main(knee_speed: float) -> dict[str, float]:
    robot = load_robot()
    controller = WbmcController(robot, default_attractors(robot))
    q = robot.q_from_mj(robot.mj.key("stand").qpos)  # MuJoCo's keyframe, pinocchio's order
    v = np.zeros(robot.nv)
    knee = robot.joint_names.index(robot.studied_joint)  # COMAN: the right knee
    v[robot.nv - robot.n + knee] = knee_speed  # the joints come after a floating base's 6
    out = controller(q, v, robot.contact_sites)  # both soles on the floor
    print(f"{robot.name}: {robot.n} joints, tick {controller.tick_name}")
    print(f"{robot.studied_joint} moving at {knee_speed:+.2f} rad/s; its torques [N m]:")
    parts = {"gravity compensation": float(out.tau_gc[knee])}
    parts |= {name: float(tau[knee]) for name, tau in out.tau_attractors.items()}
    for name, tau in parts.items():
        if tau != 0.0:
            print(f"  {name:22s} {tau:+9.3f}")
    print(f"  {'total (Eq. 1)':22s} {out.tau_total[knee]:+9.3f}")
    print(f"  {'command (clipped)':22s} {out.tau_cmd[knee]:+9.3f}")
    print(f"saturated joints: {out.n_saturated}")
    return parts


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--knee-speed", type=float, default=1.0, help="[rad/s]")
    args = parser.parse_args()
    main(args.knee_speed)
