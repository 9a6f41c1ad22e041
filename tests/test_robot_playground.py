"""The playground on a robot people have: ``wbmc playground --robot NAME`` (a MuJoCo Menagerie
robot, through the mujoco-menagerie package) and ``--model FILE`` (any MJCF, e.g. a
publisher's unedited scene.xml), with the scene ``wbmc init`` writes; bad input is one line
and exit 2; and, in Chromium, the page shows Unitree G1 standing and pushed.

The robots are the shared third-party ones (tests/robots.py: skipped when absent), never
copied into the repository; no test reaches the network (an unreachable download is a
``file://`` address)."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import wbmc.app.playground as playground_pkg
from browser import (
    SCENE_BOX,
    chromium_page,
    crop,
    free_port,
    hide_notifications,
    image_stats,
    wait_until_stable,
)
from helpers import running_playground, wait_for
from robots import ROBOTS_DIR, publisher_scene
from wbmc.app.cli import main
from wbmc.app.playground import Playground, PlaygroundConfig

REPO = Path(__file__).resolve().parent.parent
MENAGERIE = ROBOTS_DIR / "menagerie"
WIDTH, HEIGHT = 1400, 900
PUSH_N, PUSH_S = 80.0, 0.1  # [N], [s]: 8 N s on G1's ~35 kg
STAND_S = 2.0  # [s] of sim time standing before the push, and after it
ROBOT_BOX = (0.4, 0.2, 0.6, 0.6)  # where the initial camera shows G1 (fractions of the view)


@pytest.fixture
def started(monkeypatch: pytest.MonkeyPatch) -> list[PlaygroundConfig]:
    """The configs ``wbmc playground`` would start (no server)."""
    configs: list[PlaygroundConfig] = []

    def fake(cfg: PlaygroundConfig) -> int:
        configs.append(cfg)
        return 0

    monkeypatch.setattr(playground_pkg, "main_playground", fake)
    return configs


def one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith("wbmc playground: error: "), err
    return err


# --- --robot ------------------------------------------------------------------------------
def test_robot_name_resolves_to_the_shared_scene(
    monkeypatch: pytest.MonkeyPatch, started: list[PlaygroundConfig]
) -> None:
    g1 = publisher_scene("g1")
    monkeypatch.setenv("MENAGERIE_ROOT", str(MENAGERIE))
    assert main(["playground", "--robot", "unitree_g1"]) == 0
    (cfg,) = started
    assert cfg.model is not None and cfg.model.resolve() == g1.resolve()


def test_an_unknown_robot_is_one_line(
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    started: list[PlaygroundConfig],
) -> None:
    monkeypatch.setenv("MENAGERIE_ROOT", str(MENAGERIE))
    assert main(["playground", "--robot", "unitree_gg"]) == 2
    err = one_line_error(capsys)
    assert "unitree_gg" in err and "unitree_g1" in err and not started


def test_a_robot_neither_cached_nor_downloadable_is_one_line(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    started: list[PlaygroundConfig],
) -> None:
    monkeypatch.delenv("MENAGERIE_ROOT", raising=False)
    monkeypatch.setenv("MENAGERIE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("MENAGERIE_BASE_URL", (tmp_path / "offline").as_uri())  # no network
    assert main(["playground", "--robot", "unitree_g1"]) == 2
    err = one_line_error(capsys)
    assert "unitree_g1" in err and "not cached" in err and "MENAGERIE_ROOT" in err
    assert not started


def test_a_robot_missing_under_menagerie_root_is_one_line(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    started: list[PlaygroundConfig],
) -> None:
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    assert main(["playground", "--robot", "unitree_h1"]) == 2
    err = one_line_error(capsys)
    assert "unitree_h1" in err and "MENAGERIE_ROOT" in err and not started


@pytest.mark.parametrize(
    "flags",
    [
        ["--model", "a.xml", "--robot", "unitree_g1"],
        ["--scene", "stand", "--model", "a.xml"],
        ["--scene", "stand", "--robot", "unitree_g1"],
    ],
)
def test_scene_model_and_robot_are_exclusive(
    flags: list[str], capsys: pytest.CaptureFixture[str], started: list[PlaygroundConfig]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["playground", *flags])
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err
    assert not started


# --- --model: bad files -------------------------------------------------------------------
def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "wbmc.app.cli", "playground", "--rerun", "off",
         "--port", str(free_port()), *args],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )  # fmt: skip


def test_a_missing_model_file_is_one_line(tmp_path: Path) -> None:
    done = run_cli("--model", str(tmp_path / "none.xml"))
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().count("\n") == 0 and "none.xml" in done.stderr


BAD_MODELS = {
    "position actuator": (
        '<joint name="j" type="hinge"/>',
        '<position name="servo" joint="j" kp="10"/>',
        "j",
    ),
    "ball joint": ('<joint name="j" type="ball"/>', '<motor name="m" joint="j"/>', "j"),
}


@pytest.mark.parametrize("what", sorted(BAD_MODELS))
def test_a_model_that_cannot_run_is_refused_in_one_line(tmp_path: Path, what: str) -> None:
    joint, actuator, name = BAD_MODELS[what]
    bad = tmp_path / "bad.xml"
    bad.write_text(
        '<mujoco><worldbody><geom type="plane" size="5 5 0.1"/>'
        '<body name="base" pos="0 0 0.5"><freejoint/>'
        '<geom type="box" size="0.1 0.1 0.1" mass="1"/>'
        f'<body name="b">{joint}<geom type="sphere" size="0.1" mass="1"/></body>'
        f"</body></worldbody><actuator>{actuator}</actuator></mujoco>"
    )
    done = run_cli("--model", str(bad))
    assert done.returncode == 2, (done.returncode, done.stderr)
    err = done.stderr.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert "bad.xml" in err and f"'{name}'" in err and what in err, err


# --- the page, in Chromium ----------------------------------------------------------------
@pytest.fixture(scope="module")
def app() -> Iterator[Playground]:
    """G1 as a user starts it: ``--model`` its publisher's scene.xml."""
    with running_playground(model=publisher_scene("g1")) as playground:
        yield playground


@pytest.fixture(scope="module")
def page(app: Playground) -> Iterator[Any]:
    with chromium_page(app.url, width=WIDTH, height=HEIGHT) as pg:
        pg.set_default_timeout(90_000)  # a loaded machine: a screenshot may take long
        hide_notifications(pg)
        yield pg


@pytest.mark.browser
@pytest.mark.slow
def test_the_page_draws_g1(page: Any) -> None:
    """The 3D view shows the robot: a sized canvas, then the scene box is not the empty
    background (the plots beside it keep moving: no wait for a still page)."""
    page.wait_for_function(
        "() => [...document.querySelectorAll('canvas')].some(c => c.width > 0 && c.height > 0)"
    )
    _, rgb = wait_until_stable(page, lambda s: s.std >= 10.0, box=SCENE_BOX, timeout=120.0,
                               tol=255.0)  # fmt: skip
    robot = image_stats(crop(rgb, ROBOT_BOX))
    assert robot.foreground_fraction > 0.05 and robot.distinct_colors > 200, robot


SIM_TIME = re.compile(r"t =\s*([0-9.]+) s")


def status_line(page: Any) -> str:
    """The status line as the page shows it (the first markdown block of the panel)."""
    return str(page.get_by_text(SIM_TIME).first.inner_text(timeout=20_000))


def page_sim_time(page: Any) -> float:
    match = SIM_TIME.search(status_line(page))
    return float(match.group(1)) if match else -1.0


@pytest.mark.browser
def test_the_page_shows_g1_standing(app: Playground, page: Any) -> None:
    assert "unitree_g1" in app.commands.scene_names()
    assert app.loop.snapshot().robot.endswith("scene.xml")
    wait_for(lambda: page_sim_time(page), lambda t: t >= STAND_S, 60.0, "page's sim time")
    text = status_line(page)
    assert "unitree_g1" in text and "running" in text and "⚠" not in text, text
    assert "contacts: L R" in text, text  # its feet, left_/right_ankle_roll_link, shortened
    snap = app.loop.snapshot()
    assert snap.sim_time >= STAND_S and snap.status.ok, snap.status.message


@pytest.mark.browser
@pytest.mark.slow
def test_the_push_button_pushes_g1_and_it_stands(app: Playground, page: Any) -> None:
    app.gui.push_mag.value, app.gui.push_dur.value = PUSH_N, PUSH_S
    front = page.get_by_role("button", name="front", exact=True)
    if not front.is_visible():  # the folder closed: open it
        page.get_by_text("Push the torso", exact=True).click()
    front.wait_for(state="visible", timeout=20_000)

    pushed: list[tuple[float, float]] = []  # (start [s], the push's force along x [N])
    fastest: list[float] = [0.0]  # the base's measured forward velocity [m/s], its peak
    previous = app.loop.on_step

    def watch(sim: Any, res: Any) -> None:  # in the loop thread, after each step
        if previous is not None:
            previous(sim, res)
        for push in sim.pushes:  # every push applied, each once (a second would be a bug)
            if all(push.start != start for start, _ in pushed):
                pushed.append((push.start, float(push.force_world[0])))
        if pushed:
            fastest[0] = max(fastest[0], float(sim.data.qvel[0]))

    app.loop.on_step = watch
    try:
        front.click()
        wait_for(lambda: list(pushed), bool, 60.0, "the push applied")
        start, force_x = pushed[0]
        end = wait_for(app.loop.snapshot, lambda s: s.sim_time > start + STAND_S, 90.0, "sim time")
    finally:
        app.loop.on_step = previous
    assert force_x == pytest.approx(PUSH_N)
    assert len(pushed) == 1, f"one click, pushes applied at {pushed}"
    assert fastest[0] > 0.05, f"the base moved forward at {fastest[0]:.3f} m/s at most"
    assert end.status.ok, f"{end.status.message}; pushed at {start:.3f} s"  # standing 2 s after
    wait_for(lambda: page_sim_time(page), lambda t: t > start + STAND_S, 60.0, "page time")
    text = status_line(page)
    assert "running" in text and "⚠" not in text, text


def test_the_scene_tools_work_on_g1(app: Playground) -> None:
    """As for COMAN: the scene in the dropdown, save as scene and its file loaded back from
    the page (G1's folder is offered), the start scene again, reset, compare A/B, the
    timeline."""
    loop, commands = app.loop, app.commands
    start = commands.scene_name
    assert start == "unitree_g1" and start in commands.scene_names()
    got: list[tuple[str, bytes]] = []

    class Browser:  # a client: the render thread sends it the file
        def send_file_download(self, name: str, content: bytes, **_: Any) -> None:
            got.append((name, content))

    commands.save_scene(Browser())
    ((name, content),) = wait_for(lambda: list(got), bool, 30.0, "the saved scene")
    assert name == "unitree_g1_saved.toml"
    assert commands.load_scene_file(name, content), list(app.notices)
    assert commands.scene_name == "unitree_g1_saved (uploaded)"
    assert app.load_scene(start) and commands.scene_name == start
    resets = loop.snapshot().resets
    loop.reset()
    wait_for(loop.snapshot, lambda s: s.resets > resets and s.status.ok, 30.0, "reset")

    compare = app.view("compare")
    compare.add_b()
    wait_for(loop.snapshot, lambda s: s.b is not None, 30.0, "B added")
    t0 = loop.snapshot().sim_time
    wait_for(loop.snapshot, lambda s: s.sim_time > t0 + 0.5, 30.0, "A and B stepping")
    compare.keep("a")
    wait_for(loop.snapshot, lambda s: s.b is None, 30.0, "compare ended")

    timeline = app.view("timeline")
    t1 = loop.snapshot().sim_time
    assert timeline.scrub(t1 - 0.3)
    wait_for(loop.snapshot, lambda s: s.in_past, 30.0, "in the past")
    assert timeline.resume_here()
    wait_for(loop.snapshot, lambda s: not s.in_past and s.sim_time > t1, 30.0, "resumed")
    end = loop.snapshot()
    assert end.status.ok, end.status.message
    assert not [n for n in app.notices if "refused" in n], list(app.notices)


def test_the_model_scene_lives_in_the_apps_temp_folder() -> None:
    g1 = publisher_scene("g1")
    playground = Playground(PlaygroundConfig(port=free_port(), rerun="off", model=g1))
    scene = playground.scene_path
    try:
        assert scene.name == "unitree_g1.toml" and scene.is_file()
        assert f'model = "{g1.resolve()}"' in scene.read_text()
        assert playground.commands.models.roots is not None
        assert g1.resolve().parent in playground.commands.models.roots
    finally:
        playground.stop()
    assert not scene.parent.exists()


@pytest.mark.parametrize("robot", ["go2", "g1"])
def test_the_robot_stands_and_takes_a_push(robot: str) -> None:
    """The playground's own loop (no browser, as fast as it goes) on Go2's and G1's
    publisher scene.xml: standing 2 s, pushed from the front, standing 2 s after."""
    cfg = PlaygroundConfig(
        port=free_port(), rerun="off", pacing="fast", model=publisher_scene(robot)
    )
    playground = Playground(cfg)
    playground.start()
    try:
        loop = playground.loop
        wait_for(loop.snapshot, lambda s: s.sim_time >= STAND_S, 60.0, "standing")
        assert loop.snapshot().status.ok
        assert playground.push(0.0, 60.0, PUSH_S)
        t0 = loop.snapshot().sim_time
        end = wait_for(loop.snapshot, lambda s: s.sim_time > t0 + STAND_S, 60.0, "after it")
        assert end.status.ok, end.status.message
        assert not list(playground.notices)
    finally:
        playground.stop()
