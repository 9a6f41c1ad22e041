"""Two settings of one scene compared, as ``wbmc compare`` compares them.

Run A is ``push_recovery`` as written (four 40 N pushes on the torso, the first at 1 s); run B
is the same scene with the joint damper MomJ switched off (``--set mom_j.weight=0``). Both run
in lockstep from the same start; :func:`wbmc.app.compare.run_compare` writes
``compare.json``, ``compare.png`` (A against B) and one ``recording.rrd`` with both runs into
``--out``. The script prints when the runs parted, how far the joints got apart, and for each
run the peak angular momentum about the CoM and the joint momentum ``|M v|`` left at the end.

    python examples/compare_two.py [--duration 2] [--set mom_j.weight=0] [--out DIR]

Without ``--out`` the files go to a temporary folder (removed at the end).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from wbmc.app.compare import run_compare


def main(scene: str, sets: list[str], duration: float, out: Path) -> dict:
    result = run_compare(scene, out, sets=sets, duration=duration, progress=False)
    print(f"{result['scene']}: A as written, B with {', '.join(sets)}")
    first = result["first_difference_s"]
    print(f"first difference at {first} s" if first is not None else "the runs never parted")
    print(f"largest joint angle difference: {result['max_abs_q_diff_rad']:.4f} rad")
    for label in ("a", "b"):
        run = result[label]
        peak, end = run["momentum_peak"], run["momentum_end"]
        print(
            f"run {label.upper()}: {run['status']}; peak angular momentum "
            f"{peak['momentum_angular']:.3f} kg m^2/s, joint momentum at the end "
            f"{end['momentum_joint']:.4f}"
        )
    print(f"figure: {out / 'compare.png'}")
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="push_recovery", help="a scene name or file")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    parser.add_argument(
        "--set", dest="sets", action="append", help="NAME.FIELD=VALUE for run B (repeatable)"
    )
    parser.add_argument("--out", type=Path, help="output folder (default: a temporary one)")
    args = parser.parse_args()
    sets = args.sets or ["mom_j.weight=0"]
    if args.out is not None:
        main(args.scene, sets, args.duration, args.out)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(args.scene, sets, args.duration, Path(tmp))
