"""A MuJoCo simulation drawn live in viser.

COMAN stands at keyframe ``stand`` under a plain joint PD hold (no whole-body controller) and
gets a sideways shove on the torso every 4 s. :class:`wbmc.app.scene_view.RobotView` draws the model
once and then only moves its body frames; :class:`wbmc.app.overlay_nodes.Overlays` marks the foot
contacts, the support polygon, the CoM's ground projection and the push.

    python examples/robot_view.py [--port 8080] [--seconds 0]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np
import viser
from wbmc.app.overlay_nodes import Overlays
from wbmc.app.scene_view import RobotView, setup_stage

from wbmc.model import load_mujoco
from wbmc.stepping.support import convex_hull

KP, KD = 400.0, 4.0  # joint PD hold [N m/rad], [N m s/rad]
PUSH = np.array([0.0, 25.0, 0.0])  # [N] on the torso, for 0.15 s every 4 s
FRAME_DT = 1.0 / 60.0  # [s]


def pd_hold(model: mujoco.MjModel, data: mujoco.MjData, q_ref: np.ndarray) -> np.ndarray:
    """Every actuator's joint PD torque toward ``q_ref`` (indexed like qpos), clipped."""
    jnt = model.actuator_trnid[:, 0]
    qadr, dadr = model.jnt_qposadr[jnt], model.jnt_dofadr[jnt]
    tau = KP * (q_ref[qadr] - data.qpos[qadr]) - KD * data.qvel[dadr]
    return np.clip(tau, model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])


def main(host: str, port: int, seconds: float) -> None:
    model = load_mujoco()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    q_ref = data.qpos.copy()
    floor, torso, waist = model.geom("floor").id, model.body("DWYTorso").id, model.body("Waist").id

    server = viser.ViserServer(host=host, port=port)
    setup_stage(server)
    view = RobotView(server, model)
    overlays = Overlays(server)

    steps_per_frame = max(1, round(FRAME_DT / model.opt.timestep))
    start = time.perf_counter()
    try:
        while seconds <= 0.0 or time.perf_counter() - start < seconds:
            frame_start = time.perf_counter()
            push = PUSH if data.time % 4.0 < 0.15 else None
            for _ in range(steps_per_frame):
                data.ctrl[:] = pd_hold(model, data, q_ref)
                data.xfrc_applied[torso, :3] = 0.0 if push is None else push
                mujoco.mj_step(model, data)

            view.update(data.xpos, data.xquat)  # only the body frames move
            c = data.contact
            contacts = c.pos[(c.geom1 == floor) | (c.geom2 == floor)]
            com = data.subtree_com[waist]
            with server.atomic():
                overlays.set_points("contacts", contacts)
                overlays.set_line_loop(
                    "support", convex_hull(contacts) if len(contacts) > 2 else None
                )
                overlays.set_point("com_ground", (com[0], com[1], 0.003))
                tail = None if push is None else data.xpos[torso] - 0.01 * push  # 1 cm per N
                overlays.set_arrow("push", tail, push, scale=0.01)
            time.sleep(max(0.0, FRAME_DT - (time.perf_counter() - frame_start)))
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8080)
    parser.add_argument("--seconds", type=float, default=0.0, help="stop after this (0: never)")
    args = parser.parse_args()
    main(args.host, args.port, args.seconds)
