"""``wbmc check-model FILE [--json]``: what a user runs first on their robot.

Loads the MJCF as the controller would (pinocchio's model built from MuJoCo's compiled one,
:mod:`wbmc.pin_from_mujoco`) and prints the joints, the motors (joint,
gear, torque limit), the total mass, the candidate feet and how closely pinocchio agrees with
MuJoCo. Exit 0 when the model can run, 2 when it is refused (the reason named).
"""

from __future__ import annotations

import json
import sys
from typing import Any

AGREEMENT_TOL = 1e-8  # the relative error the controller accepts (wbmc.check.verify)


def report_text(r: dict[str, Any]) -> str:
    """The report as a terminal user reads it."""
    if not r.get("ok"):
        return f"{r.get('path')}: refused: {r.get('error')}"
    lines = [
        f"{r['path']}: model {r['model']!r}, "
        + ("floating base" if r["floating_base"] else "fixed base"),
        f"  total mass: {r['total_mass_kg']:.3f} kg (MuJoCo: {r['mujoco_total_mass_kg']:.3f} kg)",
        "  pinocchio's model: built from MuJoCo's compiled model",
        f"  joints ({len(r['joints'])}): {', '.join(r['joints'])}",
        "  motors (joint: actuator, gear, torque limit):",
    ]
    lines += [
        f"    {m['joint']}: {m['actuator']}, gear {m['gear']:g}, {m['torque_limit_nm']:g} N m"
        + (" (a servo in the model, driven as a torque motor)" if m.get("servo_as_motor") else "")
        for m in r["motors"]
    ]
    feet = r["candidate_feet"]
    lines.append(
        "  candidate feet: "
        + (", ".join(f"{f['name']} ({f['kind']})" for f in feet) if feet else "none")
    )
    lines.append(f"  contacts used by default: {', '.join(r['contacts']) or 'none'}")
    lines.append(
        "  pinocchio vs MuJoCo, max relative error: "
        f"mass matrix {r['max_rel_error_M']:.1e}, gravity {r['max_rel_error_g']:.1e}, "
        f"frames {r['max_rel_error_frames']:.1e} (accepted: <= {AGREEMENT_TOL:g})"
    )
    for note in r["notes"]:
        lines.append(f"  note: {note}")
    return "\n".join(lines)


def main_check_model(path: str, as_json: bool, servos_as_motors: bool = False) -> int:
    from wbmc.check import check_model

    report = check_model(path, servos_as_motors=servos_as_motors)
    if as_json:
        print(json.dumps(report, indent=2))
    else:
        print(report_text(report))
    if not report.get("ok"):
        if not as_json:
            print(f"wbmc check-model: error: {report.get('error')}", file=sys.stderr)
        return 2
    return 0
