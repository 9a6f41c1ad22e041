"""A robot-neutral core. COMAN's names are data of COMAN's model, not code; a
robot's facts (studied joint, feet, hands, push body, fall rule) come from its MJCF's
``<custom>`` data, with generic defaults when it says nothing."""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from wbmc.contacts import SoleContacts, foot_geom, touch_sensor
from wbmc.model import COMAN_XML, REPO_ROOT, FallRule, load_robot, model_data
from wbmc.sim import Simulation

CODE_DIRS = ("wbmc", "app")
# where a COMAN name may be written in the code: the default model's path
ALLOWED = {("wbmc/model.py", "COMAN_XML")}
OTHER_MODELS = [p for p in (REPO_ROOT / "assets").glob("*/*.xml") if p != COMAN_XML]


def model_names(xml: Path) -> set[str]:
    """Every joint, body, site, geom and sensor name of a model, and its file's name."""
    mj = mujoco.MjModel.from_xml_path(str(xml))
    names = {xml.name}
    for obj, count in (
        (mujoco.mjtObj.mjOBJ_JOINT, mj.njnt),
        (mujoco.mjtObj.mjOBJ_BODY, mj.nbody),
        (mujoco.mjtObj.mjOBJ_SITE, mj.nsite),
        (mujoco.mjtObj.mjOBJ_GEOM, mj.ngeom),
        (mujoco.mjtObj.mjOBJ_SENSOR, mj.nsensor),
    ):
        names |= {mujoco.mj_id2name(mj, obj, i) or "" for i in range(count)}
    return names - {""}


def coman_names() -> set[str]:
    """COMAN's own names: its model's, less those every robot shares (``floor``, ``root``,
    ``world``...)."""
    shared = set().union(*(model_names(p) for p in OTHER_MODELS))
    return model_names(COMAN_XML) - shared


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the string statements (docstrings, attribute docs): documentation, not code."""
    return {
        id(node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Expr)
        and isinstance(node.value, ast.Constant)
        and isinstance(node.value.value, str)
    }


def _allowed(tree: ast.AST, rel: str) -> set[int]:
    """ids of the string constants inside an allowed assignment (:data:`ALLOWED`)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and (rel, t.id) in ALLOWED for t in targets):
                out |= {id(n) for n in ast.walk(node) if isinstance(n, ast.Constant)}
    return out


def name_hits(root: Path, names: set[str]) -> list[str]:
    """``file:line: name`` for each string constant of the code that is one of ``names``, or
    holds a distinctive one (with a capital, an underscore or a dot) as a word."""
    distinctive = sorted(n for n in names if re.search(r"[A-Z_.]", n))
    word = re.compile(
        r"(?<![A-Za-z0-9_])(" + "|".join(map(re.escape, distinctive)) + r")(?![A-Za-z0-9_])"
    )
    hits: list[tuple[str, int, str]] = []
    for folder in CODE_DIRS:
        for path in sorted((root / folder).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            tree = ast.parse(path.read_text(), rel)
            skip = _docstrings(tree) | _allowed(tree, rel)
            for node in ast.walk(tree):
                if not (isinstance(node, ast.Constant) and isinstance(node.value, str)):
                    continue
                if id(node) in skip:
                    continue
                found = {node.value.strip()} & names or set(word.findall(node.value))
                hits += [(rel, node.lineno, n) for n in sorted(found)]
    return [f"{rel}:{line}: {n!r}" for rel, line, n in sorted(set(hits))]


def test_the_scan_finds_a_coman_name(tmp_path: Path) -> None:
    """The scan itself: a literal, an f-string part and a comparison are found; a docstring,
    a comment and the allowed default path are not."""
    (tmp_path / "wbmc").mkdir()
    (tmp_path / "app").mkdir()
    (tmp_path / "wbmc" / "model.py").write_text(
        'COMAN_XML = "assets/coman/coman.xml"\n'
        'def f(x):\n    """The RKneeSag, l_sole."""\n    return x  # Waist\n'
    )
    assert name_hits(tmp_path, coman_names()) == []
    (tmp_path / "app" / "bad.py").write_text(
        'J = "RKneeSag"\nM = f"fell ({1} Waist z)"\nOK = root_body != "Waist"\nT = "torso"\n'
        'P = str(p).endswith("coman.xml")\nE = "push the torso"\n'
    )
    assert name_hits(tmp_path, coman_names()) == [
        "app/bad.py:1: 'RKneeSag'",
        "app/bad.py:2: 'Waist'",
        "app/bad.py:3: 'Waist'",
        "app/bad.py:4: 'torso'",
        "app/bad.py:5: 'coman.xml'",
    ]


def test_coman_names_occur_in_the_code_only_as_its_model_data() -> None:
    """No joint, body, site, geom or sensor name of COMAN's model, nor ``coman.xml``, in a
    string of ``wbmc/`` or ``app/`` (docstrings aside) but the default model's path."""
    names = coman_names()
    assert {"RKneeSag", "Waist", "l_sole", "l_foot", "l_foot_touch", "torso"} <= names
    hits = name_hits(REPO_ROOT, names)
    assert not hits, "COMAN's names in the code:\n" + "\n".join(hits)


# ------------------------------------------------------------------------------ model data


def custom_of(xml: Path) -> dict[str, str]:
    """The ``<custom>`` entries of an MJCF, read as XML (independently of MuJoCo)."""
    root = ET.parse(xml).getroot()
    return {
        el.get("name", ""): el.get("data", "")
        for el in root.iter()
        if el.tag in ("text", "numeric")
    }


def without_custom(xml: Path, out: Path) -> Path:
    text = re.sub(r"<custom>.*?</custom>", "", xml.read_text(), flags=re.S)
    assert "wbmc:" not in text
    out.write_text(text)
    return out


def with_custom(xml: Path, out: Path, entries: str) -> Path:
    """A copy of a model whose ``<custom>`` is ``entries``."""
    text = re.sub(r"<custom>.*?</custom>", "", xml.read_text(), flags=re.S)
    out.write_text(text.replace("</mujoco>", f"<custom>{entries}</custom>\n</mujoco>"))
    return out


def test_comans_facts_are_read_from_its_model() -> None:
    data = custom_of(COMAN_XML)
    robot = load_robot()
    assert robot.studied_joint == data["wbmc:studied_joints"].split()[0] == "RKneeSag"
    assert robot.studied_joints == tuple(data["wbmc:studied_joints"].split())
    assert robot.feet == robot.contact_sites == tuple(data["wbmc:feet"].split())
    assert robot.hands == tuple(data["wbmc:hands"].split())
    assert robot.push_body == data["wbmc:push_body"]
    assert robot.fall_rule.height_m == float(data["wbmc:fall_height_m"])
    assert robot.fall_rule.tilt_deg == float(data["wbmc:fall_tilt_deg"])
    assert robot.root_body == robot.mj.body(robot.mj.jnt_bodyid[0]).name  # the free joint's
    assert [robot.site_label(h) for h in robot.hands] == ["left hand", "right hand"]
    assert robot.site_label("torso") == "torso"  # no label: its name
    for sole in robot.feet:
        assert foot_geom(robot.mj, sole) == data[f"wbmc:foot_geom:{sole}"]
        sensor = robot.mj.sensor(touch_sensor(robot.mj, sole))  # the touch sensor on its foot
        assert sensor.type == mujoco.mjtSensor.mjSENS_TOUCH
        assert robot.mj.site_bodyid[sensor.objid] == robot.mj.site_bodyid[robot.mj.site(sole).id]


def test_a_model_without_data_gets_the_generic_defaults(tmp_path: Path) -> None:
    robot = load_robot(without_custom(COMAN_XML, tmp_path / "plain.xml"))
    assert robot.studied_joint == robot.joint_names[0] == robot.mj.joint(1).name  # first hinge
    assert robot.feet == robot.contact_sites == () and robot.hands == ()
    assert robot.push_body == robot.root_body  # a floating base: its trunk
    assert robot.fall_rule == FallRule(height_m=None, height_fraction=0.6, tilt_deg=50.0)
    sim = Simulation(robot, [], keyframe="stand")
    assert sim.fall_height == pytest.approx(0.6 * sim.data.qpos[2])  # relative to the start
    fixed = load_robot(
        without_custom(REPO_ROOT / "assets/two_link/two_link.xml", tmp_path / "t.xml")
    )
    assert fixed.contact_sites == ("base",) and fixed.feet == ()
    assert fixed.push_body == fixed.mj.body(fixed.mj.nbody - 1).name  # its last body
    assert fixed.studied_joints == ("joint1",)


def test_the_model_data_drives_the_code(tmp_path: Path) -> None:
    """Another studied joint, other feet and a fall height change what the code does."""
    xml = with_custom(
        COMAN_XML,
        tmp_path / "other.xml",
        '<text name="wbmc:studied_joints" data="LKneeSag"/>'
        '<text name="wbmc:feet" data="l_sole"/>'
        '<text name="wbmc:foot_geom:l_sole" data="l_foot"/>'
        '<text name="wbmc:push_body" data="Waist"/>'
        '<numeric name="wbmc:fall_height_m" data="0.6"/>',
    )
    robot = load_robot(xml)
    assert robot.studied_joint == "LKneeSag" and robot.contact_sites == ("l_sole",)
    assert robot.studied_joint_among(("WaistSag", "RKneeSag")) == "WaistSag"  # none studied
    assert SoleContacts(robot.mj).sites == ("l_sole",)
    sim = Simulation(robot, [], keyframe="stand")  # stands at 0.51 m: below 0.6 m, fallen
    sim.step()
    assert sim.status.fell and "Waist z 0.51 m" in sim.status.message
    default = Simulation(load_robot(), [], keyframe="stand")
    default.step()
    assert default.status.ok and default.fall_height == 0.30


@pytest.mark.parametrize(
    ("entries", "message"),
    [
        ('<text name="wbmc:foot" data="l_sole"/>', "unknown <custom> text 'wbmc:foot'"),
        ('<numeric name="wbmc:feet" data="1"/>', "unknown <custom> numeric 'wbmc:feet'"),
        ('<text name="wbmc:studied_joints" data="Knee"/>', r"studied_joints: unknown hinge"),
        ('<text name="wbmc:feet" data="l_sole nope"/>', r"feet: unknown site\(s\) \['nope'\]"),
        ('<text name="wbmc:push_body" data="Waist DWL"/>', "names one body"),
        ('<numeric name="wbmc:fall_height_fraction" data="1.5"/>', r"in \(0, 1\]"),
        ('<numeric name="wbmc:fall_tilt_deg" data="0"/>', r"in \(0, 180\] deg"),
        (
            '<numeric name="wbmc:fall_height_m" data="0.3"/>'
            '<numeric name="wbmc:fall_height_fraction" data="0.5"/>',
            "not both",
        ),
    ],
)
def test_bad_model_data_is_named(tmp_path: Path, entries: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        load_robot(with_custom(COMAN_XML, tmp_path / "bad.xml", entries))


def test_a_foot_without_geom_or_sensor_is_named() -> None:
    mj = load_robot().mj
    with pytest.raises(ValueError, match="wbmc:foot_geom:torso"):
        foot_geom(mj, "torso")
    with pytest.raises(ValueError, match="wbmc:touch_sensor:torso"):
        touch_sensor(mj, "torso")


def test_every_robot_in_assets_states_its_data() -> None:
    """Each model of the project says what it is (its custom data parses, and names what the
    model has); the quadruped's point feet are its data too."""
    for xml in sorted((REPO_ROOT / "assets").glob("*/*.xml")):
        if xml.parent.name == "test_models":  # third-party style on purpose: no wbmc data
            continue
        mj = mujoco.MjModel.from_xml_path(str(xml))
        assert any(n.startswith("wbmc:") for n in custom_of(xml)), xml
        model_data(mj, str(xml))
    quadruped = load_robot(REPO_ROOT / "assets/quadruped/quadruped.xml")
    feet = ("fl_foot", "fr_foot", "hl_foot", "hr_foot")
    assert quadruped.contact_sites == quadruped.point_contacts == feet
    assert quadruped.fall_rule.height_m is None and quadruped.fall_rule.height_fraction == 0.6
    assert [touch_sensor(quadruped.mj, f) for f in feet] == [f"{f}_touch" for f in feet]
    assert np.all([quadruped.mj.geom(f).type == mujoco.mjtGeom.mjGEOM_SPHERE for f in feet])
