"""An attractor is one file. Defined here, nothing else edited, it is found, configured
by scenes (bounds checked), run and recorded by ``wbmc run``, drawn in the figure and the
Rerun blueprint, and given a panel with a slider per field in the playground."""

from __future__ import annotations

import dataclasses
import math
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
from browser import free_port
from helpers import wait_until
from wbmc.app.cli import main as wbmc_main
from wbmc.app.figure import torque_channels
from wbmc.app.recording import blueprint, read_rrd, scalar_series

from wbmc.attractors import (
    Attractor,
    attractor_class,
    attractor_classes,
    color_of,
    kinds,
    registered,
)
from wbmc.model import JOINT_NAMES
from wbmc.scene import SceneError, parse_scene_text, simulation_from_scene

REPO = Path(__file__).resolve().parent.parent
STAND = (REPO / "scenes" / "stand.toml").read_text()
PROBE_SCENE = STAND.replace('name = "stand"', 'name = "probe"') + (
    "\n[attractors.probe]\nweight = 0.5\ngain = 2.0\n"
)


def define_probe() -> type[Attractor]:
    """The issue's example, verbatim but for the test's own module."""

    @dataclass
    class Probe(Attractor):
        """Probe: damps every generalized velocity."""

        kind: ClassVar[str] = "probe"
        label: ClassVar[str] = "Probe: velocity damping"
        gain: float = field(default=1.0, metadata={"lo": 0.0, "hi": 10.0, "unit": "1/s"})

        def generalized_force(self, state):
            return -self.gain * state.v

    return Probe


@pytest.fixture
def probe() -> Iterator[type[Attractor]]:
    with registered():  # the registry is restored when the test ends
        yield define_probe()


def test_defining_the_class_registers_it(probe) -> None:
    assert attractor_class("probe") is probe
    assert "probe" in kinds() and probe in attractor_classes()
    (gain,) = probe.own_params()
    assert (gain.name, gain.kind, gain.lo, gain.hi, gain.unit) == ("gain", "number", 0, 10, "1/s")
    assert gain.gui_range == (0.0, 10.0)
    assert color_of("probe").startswith("#") and len(color_of("probe")) == 7


def test_registry_is_restored_after_the_block() -> None:
    with registered():
        define_probe()
        assert "probe" in kinds()
    assert "probe" not in kinds()


def test_a_second_class_of_the_same_kind_is_refused(probe) -> None:
    with pytest.raises(TypeError, match="already"):

        @dataclass
        class Other(Attractor):
            kind: ClassVar[str] = "probe"

            def generalized_force(self, state):
                return state.v


def test_scene_configures_it_and_checks_its_declared_bounds(probe) -> None:
    scene = parse_scene_text(PROBE_SCENE, "probe.toml")
    built = {a.name: a for a in scene.build_attractors()}
    assert isinstance(built["probe"], probe)
    assert (built["probe"].weight, built["probe"].gain, built["probe"].enabled) == (0.5, 2.0, True)
    bad = PROBE_SCENE.replace("gain = 2.0", "gain = 20.0")
    with pytest.raises(SceneError) as info:
        parse_scene_text(bad, "probe.toml")
    assert info.value.field == "attractors.probe.gain"
    assert str(info.value).endswith("allowed: [0, 10] 1/s")
    with pytest.raises(SceneError, match=r"attractors\.probe\.gian"):
        parse_scene_text(PROBE_SCENE.replace("gain = 2.0", "gian = 2.0"), "probe.toml")


def test_validate_and_reset_come_from_the_base_class(probe) -> None:
    a = probe(gain=3.0)
    a.validate()
    a.gain = 11.0
    with pytest.raises(ValueError, match=r"probe\.gain: .*\[0, 10\]"):
        a.validate()
    a.reset()  # no runtime memory: a no-op, and no parameter changes
    assert a.gain == 11.0
    assert a.values() == {"weight": 1.0, "enabled": True, "gain": 11.0}


def test_its_torque_is_the_projected_damping(probe) -> None:
    sim = simulation_from_scene(parse_scene_text(PROBE_SCENE, "probe.toml"))
    for _ in range(200):
        res = sim.step()
        assert res is not None
    state = res.state
    expected = 0.5 * state.project(-2.0 * state.v)  # weight * P f
    np.testing.assert_allclose(res.out.tau_attractors["probe"], expected, atol=1e-12)
    assert np.abs(expected).max() > 0


def test_wbmc_run_records_it_and_the_figure_draws_it(probe, tmp_path, capsys) -> None:
    scene = tmp_path / "probe.toml"
    scene.write_text(PROBE_SCENE)
    out = tmp_path / "run"
    code = wbmc_main(["run", str(scene), "--out", str(out), "--quiet", "--duration", "0.3"])
    assert code == 0, capsys.readouterr().err
    temporal, _, _ = read_rrd(out / "recording.rrd")
    assert {len(v) for v in temporal["/tau/probe"]["Scalars:scalars"]} == {len(JOINT_NAMES)}
    t, knee = scalar_series(temporal, "/tau/probe", JOINT_NAMES.index("RKneeSag"))
    assert len(t) > 10 and np.abs(knee).max() > 0
    arrays = dict(np.load(out / "trace.npz"))
    assert "probe" in torque_channels(arrays, JOINT_NAMES.index("RKneeSag"))
    assert (out / "figure.png").stat().st_size > 1000

    bad = tmp_path / "bad.toml"
    bad.write_text(PROBE_SCENE.replace("gain = 2.0", "gain = -1"))
    assert wbmc_main(["run", str(bad), "--out", str(tmp_path / "bad"), "--quiet"]) == 2
    assert "attractors.probe.gain" in capsys.readouterr().err


def _views(node: Any) -> Iterator[Any]:
    if hasattr(node, "origin"):  # a view (containers have no origin)
        yield node
        return
    for child in node.contents:
        yield from _views(child)


def test_the_rerun_blueprint_has_its_panel(probe) -> None:
    names = [a.name for a in simulation_from_scene(parse_scene_text(PROBE_SCENE)).attractors]
    assert "probe" in names
    bp = blueprint(JOINT_NAMES, names)
    origins = {str(getattr(v, "origin", "")) for v in _views(bp.root_container)}
    assert "/tau/probe" in origins


def test_the_playground_gives_it_a_panel_and_rebuilds_panels_per_scene(probe, tmp_path) -> None:
    from wbmc.app.playground import Playground, PlaygroundConfig

    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "probe.toml").write_text(PROBE_SCENE)
    torso = STAND.replace('name = "stand"', 'name = "torso"') + (
        '\n[end_effectors.torso]\nenabled = false\nmode = "force"\nforce = [0, 0, 0]\n'
    )
    (scenes / "torso.toml").write_text(torso)
    cfg = PlaygroundConfig(
        port=free_port(), scene="probe", rerun="off", save_rrd=tmp_path / "s.rrd", scenes_dir=scenes
    )
    app = Playground(cfg)
    app.start()
    try:
        gain = app.gui.params[("probe", "gain")]
        assert (gain.min, gain.max, gain.value) == (0.0, 10.0, 2.0)
        assert app.gui.weight["probe"].value == pytest.approx(math.log10(0.5))
        assert app.gui.enabled["probe"].value is True

        def sim_gain() -> float:
            return app.loop.submit(lambda s: s.attractor("probe").gain, wait=True)

        gain.value = 5.0
        assert wait_until(lambda: sim_gain() == 5.0)
        assert wait_until(lambda: app.loop.snapshot().attractor("probe").values["gain"] == 5.0)
        n = len(app.notices)
        gain.value = 50.0  # beyond the slider: refused, the slider shows 5 again
        assert len(app.notices) == n + 1 and "probe.gain" in list(app.notices)[-1]
        assert gain.value == 5.0 and sim_gain() == 5.0
        assert wait_until(lambda: "probe" in (app.recorder.attractor_names if app.recorder else ()))

        app.gui.scene.value = "torso"  # another attractor set: panels and channels rebuilt
        assert wait_until(lambda: "ee_torso" in app.gui.weight)
        assert wait_until(lambda: "ee_torso" in app.recorder.attractor_names)
        assert wait_until(lambda: app.gui.params[("probe", "gain")].value == 1.0)  # its default
        assert app.loop.exceptions == 0
    finally:
        app.stop()


def test_a_new_file_in_the_package_is_all_it_takes(tmp_path) -> None:
    """A copy of the package with one new module: the registry, the package's exports and the
    scene loader know the attractor, with no other file edited."""
    shutil.copytree(REPO / "wbmc", tmp_path / "wbmc", ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "assets").symlink_to(REPO / "assets")  # the model files, unchanged
    (tmp_path / "wbmc" / "attractors" / "probe.py").write_text(
        '"""Probe: damps every generalized velocity."""\n\n'
        "from dataclasses import dataclass, field\n"
        "from typing import ClassVar\n\n"
        "from wbmc.attractors.base import Attractor\n\n\n"
        "@dataclass\n"
        "class Probe(Attractor):\n"
        '    kind: ClassVar[str] = "probe"\n'
        '    label: ClassVar[str] = "Probe: velocity damping"\n'
        '    gain: float = field(default=1.0, metadata={"lo": 0.0, "hi": 10.0, "unit": "1/s"})\n\n'
        "    def generalized_force(self, state):\n"
        "        return -self.gain * state.v\n"
    )
    code = (
        # the editable install's import hook maps `wbmc` to the checkout: drop it, so that
        # PYTHONPATH (the copy) decides, as a plain path install would
        "import sys\n"
        "sys.meta_path[:] = [f for f in sys.meta_path"
        " if not type(f).__module__.startswith('_editable')]\n"
        "import wbmc, wbmc.attractors as A\n"
        "from wbmc.scene import parse_scene_text\n"
        f"assert wbmc.__file__.startswith({str(tmp_path)!r}), wbmc.__file__\n"
        "assert A.attractor_class('probe') is A.Probe\n"
        f"s = parse_scene_text({PROBE_SCENE!r})\n"
        "print(sorted(a.name for a in s.build_attractors() if a.enabled))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"},
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert "'probe'" in res.stdout


def test_no_attractor_list_is_kept_by_hand() -> None:
    """Outside its own module, no code of wbmc/ or app/ names an attractor kind: lists come
    from the registry."""
    kinds_now = [c.kind for c in attractor_classes()]
    offenders = []
    for path in [*(REPO / "wbmc").rglob("*.py"), *(REPO / "app").rglob("*.py")]:
        text = path.read_text()
        for cls in attractor_classes():
            own = Path(sys.modules[cls.__module__].__file__).resolve()
            if path.resolve() == own:
                continue
            for kind in kinds_now:
                if kind == cls.kind and (f'"{kind}"' in text or f"'{kind}'" in text):
                    offenders.append(f"{path.relative_to(REPO)} names {kind!r}")
    assert not offenders, sorted(set(offenders))
    assert dataclasses.is_dataclass(attractor_class("min_eff"))
