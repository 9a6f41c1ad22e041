"""Time :meth:`wbmc.app.scene_view.RobotView.update` next to one ``mj_step`` of the same model.

COMAN at keyframe ``stand`` drawn on a viser server (no browser connected), posed at the
standing pose plus a little noise on every body (all frames move: a full batch of messages),
through viser's internal queue (``fast_path``, the default) and through the public setters;
plus an update where nothing moved (nothing is sent). Prints medians; ``--json`` prints one JSON
object as the last line. Figures are ratios to ``mj_step`` measured in the same run (the machine
is shared); the tests count the messages instead (tests/test_scene_view.py).

    python bench/render.py [--repeat 2000] [--json]
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np
import viser
from controller import print_figures  # bench/controller.py
from timing import median_us, mj_step_us  # bench/timing.py
from wbmc.app.scene_view import RobotView

from wbmc.model import load_mujoco


def update_us(view: RobotView, data: mujoco.MjData, repeat: int, *, move: bool) -> float:
    """Median ``view.update`` [us], every body moved by ~1 mm noise (or not moved at all)."""
    rng = np.random.default_rng(0)
    poses = [data.xpos + rng.normal(0.0, 1e-3, data.xpos.shape) for _ in range(16)]
    xquat = data.xquat.copy()
    i = 0

    def moved() -> None:
        nonlocal i
        i += 1
        view.update(poses[i % len(poses)], xquat)

    if move:
        return median_us(moved, repeat)
    view.update(poses[0], xquat)
    return median_us(lambda: view.update(poses[0], xquat), repeat)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    model = load_mujoco()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)

    fig: dict[str, float] = {"mj_step_us": mj_step_us(model, data, args.repeat)}
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        fast = RobotView(server, model, root="/fast")
        public = RobotView(server, model, root="/public", fast_path=False)
        n_bodies = len(fast.frames)
        fig["update_us"] = update_us(fast, data, args.repeat, move=True)
        fig["update_public_setters_us"] = update_us(public, data, args.repeat, move=True)
        fig["update_unmoved_us"] = update_us(fast, data, args.repeat, move=False)
    finally:
        server.stop()
    fig["update_over_mj_step"] = fig["update_us"] / fig["mj_step_us"]
    fig["public_over_fast"] = fig["update_public_setters_us"] / fig["update_us"]

    title = f"RobotView.update, COMAN {n_bodies} body frames, {args.repeat} repeats (median)"
    print_figures(title, fig, args.json)


if __name__ == "__main__":
    main()
