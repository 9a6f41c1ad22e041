"""Which soles touch the floor, read from the MuJoCo simulation every tick."""

from __future__ import annotations

import mujoco
import numpy as np

from wbmc.model import SOLE_SITES

FOOT_OF_SOLE = {"l_sole": "l_foot", "r_sole": "r_foot"}


TOUCH_OF_SOLE = {"l_sole": "l_foot_touch", "r_sole": "r_foot_touch"}
MIN_SUPPORT_FORCE_N = 1.0  # a sole pressing less than this on the floor is not a support


class SoleContacts:
    """Which soles support the robot, for the controller.

    A sole is a support when its touch sensor (normal force in a thin volume at the sole)
    reads more than ``min_force`` [N], or when it pressed on the floor less than
    ``persist_s`` ago and has not risen more than ``persist_height`` [m] since: a foot that a
    push briefly unloads (tipping the robot onto the other foot's edge) stays a support, so
    the controller keeps pushing it back onto the floor instead of switching to a
    single-support model that would let the leg float. ``persist_s = 0`` gives the raw
    sensor reading.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        floor: str = "floor",
        min_force: float = MIN_SUPPORT_FORCE_N,
        persist_s: float = 0.5,
        persist_height: float = 0.05,
        flat_height: float = 0.005,
    ) -> None:
        self.flat_height = float(flat_height)
        self.persist_s = float(persist_s)
        self.persist_height = float(persist_height)
        self.sole_site = [model.site(s).id for s in SOLE_SITES]
        self._last_touch = [-np.inf, -np.inf]  # sim time each sole last pressed [s]
        self._touch_z = [0.0, 0.0]  # its height then [m]
        self.floor = model.geom(floor).id
        self.foot_geoms = {model.geom(FOOT_OF_SOLE[s]).id: s for s in SOLE_SITES}
        self.min_force = float(min_force)
        self.sensor_adr = [
            int(model.sensor_adr[model.sensor(TOUCH_OF_SOLE[s]).id]) for s in SOLE_SITES
        ]
        self._sets = {
            (a, b): tuple(s for s, on in zip(SOLE_SITES, (a, b), strict=True) if on)
            for a in (False, True)
            for b in (False, True)
        }

    def touching(self, data: mujoco.MjData) -> tuple[str, ...]:
        """Soles pressing on the floor now and flat on it (centre within ``flat_height`` of
        the floor: a foot rolled onto an edge presses, but is not standing flat)."""
        sensordata, site_xpos = data.sensordata, data.site_xpos
        flat = [
            self._flat_press(
                float(sensordata[self.sensor_adr[i]]), float(site_xpos[self.sole_site[i], 2])
            )
            for i in range(2)
        ]
        return self._sets[(flat[0], flat[1])]

    def _flat_press(self, force: float, z: float) -> bool:
        """A sole presses on the floor (> ``min_force``) and lies flat on it."""
        return force > self.min_force and z < self.flat_height

    def __call__(self, data: mujoco.MjData) -> tuple[str, ...]:
        return self.update(data)[0]

    def update(self, data: mujoco.MjData) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Advance the estimator one tick: (supports, soles touching now), one sensor read."""
        sensordata, site_xpos = data.sensordata, data.site_xpos
        t = float(data.time)
        support = [False, False]
        touch = [False, False]
        for i in range(2):
            force = float(sensordata[self.sensor_adr[i]])
            z = float(site_xpos[self.sole_site[i], 2])
            if t < self._last_touch[i]:  # time went back: a reset
                self._last_touch[i] = -np.inf
            touch[i] = self._flat_press(force, z)
            if force > self.min_force:
                self._last_touch[i] = t
                self._touch_z[i] = z
                support[i] = True
            else:
                support[i] = (
                    t - self._last_touch[i] < self.persist_s
                    and z - self._touch_z[i] < self.persist_height
                )
        return self._sets[(support[0], support[1])], self._sets[(touch[0], touch[1])]

    def forces(
        self, model: mujoco.MjModel, data: mujoco.MjData
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """(position, world force on the foot) of each foot-floor contact point."""
        out: list[tuple[np.ndarray, np.ndarray]] = []
        if data.ncon == 0:
            return out
        wrench = np.zeros(6)
        con = data.contact  # the arrays once (each access builds a wrapper)
        geom1, geom2, frames, pos = con.geom1, con.geom2, con.frame, con.pos
        for i in range(data.ncon):
            g1, g2 = int(geom1[i]), int(geom2[i])
            if self.floor not in (g1, g2) or (
                g1 not in self.foot_geoms and g2 not in self.foot_geoms
            ):
                continue
            mujoco.mj_contactForce(model, data, i, wrench)
            frame = frames[i].reshape(3, 3)
            f_on_geom2 = frame.T @ wrench[:3]  # the normal points from geom1 to geom2
            f_on_foot = f_on_geom2 if g1 == self.floor else -f_on_geom2
            out.append((pos[i].copy(), f_on_foot))
        return out
