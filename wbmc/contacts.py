"""Which soles touch the floor, read from the MuJoCo simulation every tick."""

from __future__ import annotations

import mujoco
import numpy as np

from wbmc.model import SOLE_SITES

FOOT_OF_SOLE = {"l_sole": "l_foot", "r_sole": "r_foot"}


class SoleContacts:
    """Maps MuJoCo contacts to the sole sites whose foot geoms touch the floor."""

    def __init__(self, model: mujoco.MjModel, floor: str = "floor") -> None:
        self.floor = model.geom(floor).id
        self.foot_geoms = {model.geom(FOOT_OF_SOLE[s]).id: s for s in SOLE_SITES}

    def __call__(self, data: mujoco.MjData) -> tuple[str, ...]:
        if data.ncon == 0:
            return ()
        g1, g2 = data.contact.geom1, data.contact.geom2
        other = np.concatenate([g2[g1 == self.floor], g1[g2 == self.floor]])
        return tuple(s for gid, s in self.foot_geoms.items() if np.any(other == gid))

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
