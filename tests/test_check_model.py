"""``wbmc check-model`` on a published-style humanoid: the project's COMAN rewritten
as third-party files usually are (motors with a gear and a control range in other units, in
another order than the joints, no keyframe, no touch sensors, no wbmc data; its visual geoms
are already in a default class of their own, contype 0): its gears, torque limits and mass
come out right and pinocchio agrees with MuJoCo to 1e-8; and the command's JSON and exit
codes."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np

from wbmc.check import check_model
from wbmc.model import load_robot

REPO = Path(__file__).resolve().parent.parent
COMAN = REPO / "assets" / "coman" / "coman.xml"
GEAR = 25.0  # a harmonic drive's ratio: ctrl in [-2, 2] is +-50 N m at the joint


def published_style(dest: Path) -> Path:
    """COMAN as a third party would publish it (written next to the original's meshes)."""
    text = COMAN.read_text()
    for block in ("custom", "keyframe", "sensor"):
        text = re.sub(rf"<{block}>.*?</{block}>", "", text, flags=re.S)
    text = text.replace(
        '<motor ctrllimited="true" ctrlrange="-50 50"/>',
        f'<motor ctrllimited="true" ctrlrange="-2 2" gear="{GEAR:g}"/>',
    )
    motors = re.findall(r"\s*<motor name=[^>]*/>", text)
    assert len(motors) == 23
    body = "".join(reversed(motors))  # another order than the joints'
    text = re.sub(r"(<actuator>)(?:\s*<motor name=[^>]*/>)+", lambda m: m.group(1) + body, text)
    path = dest / "coman_published.xml"
    path.write_text(text)
    return path


def test_a_published_style_humanoid_checks_out(tmp_path: Path) -> None:
    xml = published_style(tmp_path)
    mj = mujoco.MjModel.from_xml_path(str(xml))
    assert mj.nkey == 0 and mj.nsensor == 0 and np.all(mj.actuator_gear[:, 0] == GEAR)
    report = check_model(xml)
    assert report["ok"], report
    assert abs(report["total_mass_kg"] - float(mj.body_mass.sum())) < 1e-9
    assert abs(report["total_mass_kg"] - 28.883) < 1e-3  # COMAN's, as MuJoCo compiles it
    by_joint = {m["joint"]: m for m in report["motors"]}
    assert len(by_joint) == 23
    assert all(
        m["gear"] == GEAR and abs(m["torque_limit_nm"] - 50.0) < 1e-9 for m in by_joint.values()
    )
    for key in ("max_rel_error_M", "max_rel_error_g", "max_rel_error_frames"):
        assert report[key] <= 1e-8, (key, report[key])
    # the controller's robot: ctrl = tau / gear, in the motors' own order
    robot = load_robot(xml)
    tau = np.linspace(-40.0, 40.0, robot.n)
    ctrl = np.zeros(mj.nu)
    ctrl[robot.mj_act_idx] = tau / mj.actuator_gear[robot.mj_act_idx, 0]
    data = mujoco.MjData(mj)
    data.ctrl[:] = ctrl
    mujoco.mj_forward(mj, data)
    np.testing.assert_allclose(data.qfrc_actuator[robot.mj_dof_idx], tau, atol=1e-9)


def test_check_model_json_and_exit_codes(tmp_path: Path, capsys) -> None:
    from wbmc.app.cli import main as wbmc_main

    def run(*args: str) -> SimpleNamespace:  # in this process, not a new interpreter
        capsys.readouterr()
        code = wbmc_main(["check-model", *args])
        out, err = capsys.readouterr()
        return SimpleNamespace(returncode=code, stdout=out, stderr=err)

    xml = published_style(tmp_path)
    out = run(str(xml), "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert {"total_mass_kg", "motors", "max_rel_error_M", "max_rel_error_g"} <= set(report)
    assert report["motors"][0].keys() >= {"joint", "gear"}
    text = run(str(xml))
    assert text.returncode == 0 and "gear 25" in text.stdout and "28.883 kg" in text.stdout
    bad = tmp_path / "position.xml"
    bad.write_text(
        '<mujoco><worldbody><body name="base"><geom type="box" size="0.1 0.1 0.1" mass="1"/>'
        '<body name="b"><joint name="j" type="hinge"/><geom type="sphere" size="0.1" mass="1"/>'
        '</body></body></worldbody><actuator><position joint="j" kp="10"/></actuator></mujoco>'
    )
    refused = run(str(bad))
    assert refused.returncode == 2 and "'j'" in refused.stderr + refused.stdout
    assert "Traceback" not in refused.stderr
