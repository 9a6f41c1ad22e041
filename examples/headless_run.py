"""A scene run headless, as ``wbmc run`` runs it, and one figure of the run printed.

``bent_knees`` is the paper's Sec. III experiment: COMAN starts on bent knees held by the joint
PD, the WBMC takes over at 2 s and MinEff straightens the legs toward the minimum-effort
stance. :func:`wbmc.app.headless.run_scene` steps it without a browser and writes what ``wbmc
run`` writes into ``--out`` (``metrics.json``, ``figure.png``, ``trace.npz``,
``recording.rrd``); this script prints the effort when the WBMC took over and at the end, and
where the studied joint went.

    python examples/headless_run.py [--scene bent_knees] [--duration 4] [--out DIR]

Without ``--out`` the files go to a temporary folder (removed at the end).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from wbmc.app.headless import run_scene


def main(scene: str, duration: float, out: Path) -> dict:
    metrics = run_scene(scene, out, duration=duration, progress=False)
    print(f"{metrics['scene']}: {metrics['sim_time_s']:.2f} s simulated, {metrics['status']}")
    print(
        f"effort E when the WBMC took over ({metrics['wbmc_start_s']:.1f} s): "
        f"{metrics['effort_start']:.1f} N^2 m^2; at the end: {metrics['effort_end']:.1f}"
    )
    print(
        f"{metrics['focus_joint']}: {metrics['focus_angle_start_rad']:+.3f} rad -> "
        f"{metrics['focus_angle_end_rad']:+.3f} rad"
    )
    print(f"figure: {out / 'figure.png'}")
    return metrics


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="bent_knees", help="a scene name or file")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, help="output folder (default: a temporary one)")
    args = parser.parse_args()
    if args.out is not None:
        main(args.scene, args.duration, args.out)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(args.scene, args.duration, Path(tmp))
