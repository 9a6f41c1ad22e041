"""Which soles touch the floor, read from the MuJoCo simulation every tick."""

from __future__ import annotations

import mujoco
import numpy as np

from wbmc.model import SOLE_SITES

FOOT_OF_SOLE = {"l_sole": "l_foot", "r_sole": "r_foot"}


TOUCH_OF_SOLE = {"l_sole": "l_foot_touch", "r_sole": "r_foot_touch"}
MIN_SUPPORT_FORCE_N = 1.0  # a sole pressing less than this on the floor is not a support


class SoleContacts:
    """Which soles support the robot: the feet's touch sensors (normal force in a thin volume
    at each sole) read more than ``min_force`` [N]. One array read per tick."""

    def __init__(
        self, model: mujoco.MjModel, floor: str = "floor", min_force: float = MIN_SUPPORT_FORCE_N
    ) -> None:
        self.floor = model.geom(floor).id
        self.foot_geoms = {model.geom(FOOT_OF_SOLE[s]).id: s for s in SOLE_SITES}
        self.min_force = float(min_force)
        self.sensor_adr = np.array(
            [model.sensor_adr[model.sensor(TOUCH_OF_SOLE[s]).id] for s in SOLE_SITES]
        )
        self._sets = {
            (a, b): tuple(s for s, on in zip(SOLE_SITES, (a, b), strict=True) if on)
            for a in (False, True)
            for b in (False, True)
        }

    def __call__(self, data: mujoco.MjData) -> tuple[str, ...]:
        force = data.sensordata[self.sensor_adr]
        return self._sets[(bool(force[0] > self.min_force), bool(force[1] > self.min_force))]

    def forces(
        self, model: mujoco.MjModel, data: mujoco.MjData
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """(position, world force on the foot) of each foot-floor contact point."""
        out = []
        wrench = np.zeros(6)
        for i in range(data.ncon):
            g1, g2 = data.contact.geom1[i], data.contact.geom2[i]
            if self.floor not in (g1, g2) or (
                g1 not in self.foot_geoms and g2 not in self.foot_geoms
            ):
                continue
            mujoco.mj_contactForce(model, data, i, wrench)
            frame = data.contact.frame[i].reshape(3, 3)
            f_on_geom2 = frame.T @ wrench[:3]  # the normal points from geom1 to geom2
            f_on_foot = f_on_geom2 if g1 == self.floor else -f_on_geom2
            out.append((data.contact.pos[i].copy(), f_on_foot))
        return out
