"""A new attractor defined in a script and run in a :class:`~wbmc.sim.Simulation`.

An attractor is one dataclass: a ``kind`` (its registry key and scene table name), parameters
with their ranges (:func:`wbmc.attractors.param`), and the generalized force it asks for;
the controller projects that force onto the motions the feet allow (``tau = P f``) and adds
it, weighted, to the others (Eq. 1). Here ``TorsoUpright`` pulls the root body's roll and
pitch rates to zero (a damper on the trunk's tilt only). COMAN stands under the default
attractors plus this one, is pushed from behind, and the script prints the peak trunk tilt
rate with the new attractor off and on. Defining the class registers it: a scene loaded in
the same process may set it in an ``[attractors.torso_upright]`` table.

    python examples/custom_attractor.py [--seconds 1.5] [--gain 40]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from wbmc.attractors import Attractor, param
from wbmc.model import load_robot
from wbmc.sim import Simulation, default_attractors
from wbmc.state import RobotState


@dataclass
class TorsoUpright(Attractor):
    """``f = -k (0, 0, 0, w_x, w_y, 0, 0, ...)``: damps the root body's roll and pitch rates.

    Attributes:
        gain: k [N m s/rad].
    """

    kind: ClassVar[str] = "torso_upright"
    label: ClassVar[str] = "TorsoUpright: trunk tilt damper"
    gain: float = param(40.0, lo=0.0, hi=500.0, unit="N m s/rad", label="gain k")

    def generalized_force(self, state: RobotState) -> np.ndarray:
        f = np.zeros(state.robot.nv)
        f[3:5] = -self.gain * state.v[3:5]  # the base's angular velocity (its own frame)
        return f


def peak_tilt_rate(seconds: float, gain: float, enabled: bool) -> float:
    """The largest trunk roll / pitch rate [rad/s] after a push from behind at 0.5 s."""
    robot = load_robot()
    upright = TorsoUpright(gain=gain, enabled=enabled)
    sim = Simulation(robot, [*default_attractors(robot), upright])
    peak = 0.0
    pushed = False
    while sim.time < seconds:
        if not pushed and sim.time >= 0.5:
            sim.add_push(robot.push_body, np.array([60.0, 0.0, 0.0]), 0.1)  # [N] for 0.1 s
            pushed = True
        if sim.step() is None:  # fell or diverged
            print(f"  stopped at {sim.time:.2f} s: {sim.status.message}")
            break
        if pushed:
            peak = max(peak, float(np.abs(sim.data.qvel[3:5]).max()))
    return peak


def main(seconds: float, gain: float) -> None:
    for enabled in (False, True):
        rate = peak_tilt_rate(seconds, gain, enabled)
        print(f"{TorsoUpright.kind} {'on ' if enabled else 'off'}: peak tilt rate {rate:.3f} rad/s")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.5, help="simulated seconds per run")
    parser.add_argument("--gain", type=float, default=40.0, help="TorsoUpright's gain")
    args = parser.parse_args()
    main(args.seconds, args.gain)
