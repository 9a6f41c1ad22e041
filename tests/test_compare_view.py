"""Compare A/B in the page, without a browser: the Compare A/B view (robot B, the board's A/B
switch, the readout, Keep A / Keep B), robot B drawn see-through, the board showing the values
of the robot it edits (after the switch, a comparison's start and end, a scrub)."""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest
from helpers import reset_and_wait, wait_until
from wbmc.app.playground.views.compare import EDIT_OPTIONS, IDLE_TEXT
from wbmc.app.playground.views.robot import B_COLOR, B_OPACITY


def snap(app: Any) -> Any:
    return app.loop.snapshot()


def start_comparison(app: Any) -> None:
    """From a fresh scene: robot B, and the view showing it."""
    reset_and_wait(app, min_sim_time=0.05)
    app.gui.compare.value = True  # a click
    assert wait_until(lambda: snap(app).b is not None)
    assert wait_until(lambda: app.gui.compare.disabled and not app.gui.board_edits.disabled)


def edit(app: Any, robot: str) -> None:
    app.gui.board_edits.value = robot
    assert wait_until(lambda: snap(app).editing == robot.lower())
    assert wait_until(lambda: f"editing {robot}" in app.gui.board_editing.content)


def weight(s: Any, name: str = "mom_j") -> float:
    return float(s.attractor(name).values["weight"])


def pause_still(app: Any) -> Any:
    """Pause, and the snapshot once the loop stands still (two publishes at the same tick)."""
    app.gui.pause.value = True
    assert wait_until(lambda: snap(app).paused)
    serial = snap(app).serial
    assert wait_until(lambda: snap(app).serial > serial + 1)
    return snap(app)


def test_idle_switch_refuses_b_and_values_it_does_not_offer(app) -> None:
    reset_and_wait(app, min_sim_time=0.05)
    assert snap(app).b is None and app.gui.board_edits.disabled
    assert app.gui.compare_readout.content == IDLE_TEXT
    n0 = len(app.notices)
    app.gui.board_edits.value = "B"  # a raw client: no comparison runs
    assert len(app.notices) == n0 + 1 and "only while comparing" in list(app.notices)[-1]
    assert app.gui.board_edits.value == "A"
    assert snap(app).editing == "a"
    app.gui.board_edits.value = "C"  # not among the options
    assert len(app.notices) == n0 + 2
    assert (
        "board edits" in list(app.notices)[-1] and str(list(EDIT_OPTIONS)) in list(app.notices)[-1]
    )
    assert app.gui.board_edits.value == "A"
    app.gui.keep_b.value = True  # nothing to keep: a notice, the robot unchanged
    assert len(app.notices) == n0 + 3
    assert snap(app).b is None


def test_button_adds_b_drawn_see_through_on_its_poses(app) -> None:
    start_comparison(app)
    s = snap(app)
    assert s.b is not None and s.editing == "a"
    assert app.gui.keep_a.disabled is False and app.gui.keep_b.disabled is False
    app.gui.compare.value = True  # a second click while comparing: B is not made again
    robot = app.view("robot")
    assert wait_until(lambda: robot.view_b is not None and robot.view_b.visible)
    view_b = robot.view_b
    assert view_b.root_name == "/robot_b"
    assert view_b.geoms and all(
        h.opacity == pytest.approx(B_OPACITY) for h in view_b.geoms.values()
    )
    assert all(tuple(h.color) == B_COLOR for h in view_b.geoms.values())
    # B differs from A (B's MomJ weak, a push on both), and the B robot follows B's poses
    edit(app, "B")
    app.gui.weight["mom_j"].value = math.log10(0.01)
    assert wait_until(lambda: weight(snap(app).b) == pytest.approx(0.01))
    t0 = snap(app).sim_time
    assert app.push(0.0, 60.0, 0.1)
    assert wait_until(lambda: snap(app).sim_time > t0 + 0.4)
    s = pause_still(app)
    ids = view_b.body_ids

    def drawn(v: Any) -> np.ndarray:
        return np.array([v.frames[app.page.robot.model.body(int(b)).name].position for b in ids])

    assert wait_until(lambda: np.allclose(drawn(view_b), s.b.xpos[ids], atol=1e-6))
    assert np.allclose(drawn(robot.view), s.xpos[ids], atol=1e-6)
    assert np.abs(s.b.xpos - s.xpos).max() > 1e-4  # [m] so B's view shows B, not A
    app.loop.resume()


def test_board_on_b_changes_b_and_not_a(app) -> None:
    start_comparison(app)
    edit(app, "B")
    app.gui.weight["mom_j"].value = math.log10(0.2)
    assert wait_until(lambda: weight(snap(app).b) == pytest.approx(0.2))
    assert weight(snap(app)) == 1.0  # A's untouched
    app.gui.enabled["min_eff"].value = False
    assert wait_until(lambda: not snap(app).b.attractor("min_eff").values["enabled"])
    assert snap(app).attractor("min_eff").values["enabled"] is True
    assert app.loop.submit(lambda sim: sim.attractor("mom_j").weight, wait=True, robots="a") == 1.0
    # the switch on A: the board shows A's values; back on B: B's
    edit(app, "A")
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(0.0))
    assert app.gui.enabled["min_eff"].value is True
    assert wait_until(lambda: app.gui.weight["mom_j"].label == "w 1")
    edit(app, "B")
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(math.log10(0.2)))
    assert app.gui.enabled["min_eff"].value is False
    assert wait_until(lambda: app.gui.weight["mom_j"].label == "w 0.2")


def readout_numbers(text: str) -> dict[str, Any]:
    num = r"([-+0-9.e]+)"
    return {
        "com_mm": float(re.search(rf"CoM distance: {num} mm", text).group(1)),
        "dq_deg": float(re.search(rf"max \\\|Δq\\\| = {num} deg \((\w+)\)", text).group(1)),
        "joint": re.search(r"deg \((\w+)\)", text).group(1),
        "effort": tuple(float(x) for x in re.search(rf"A {num}, B {num}", text).groups()),
        "status": re.search(r"status: A (\w+), B (\w+)", text).groups(),
    }


def com_from_poses(model: Any, xpos: np.ndarray, xquat: np.ndarray) -> np.ndarray:
    """The robot's CoM [m] from the bodies' poses and the model's masses (MuJoCo not asked):
    each body's CoM is its frame's origin plus its rotated inertial offset."""
    w, x, y, z = xquat.T
    rot = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    xipos = xpos + np.einsum("bij,bj->bi", rot, model.body_ipos)
    mass = np.asarray(model.body_mass)
    return (mass[:, None] * xipos).sum(axis=0) / mass.sum()


def test_readout_matches_the_snapshot(app) -> None:
    start_comparison(app)
    edit(app, "B")
    app.gui.weight["mom_j"].value = math.log10(0.01)
    assert wait_until(lambda: weight(snap(app).b) == pytest.approx(0.01))
    t0 = snap(app).sim_time
    assert app.push(90.0, 60.0, 0.1)
    assert wait_until(lambda: snap(app).sim_time > t0 + 0.5)
    s = pause_still(app)
    assert s.last.time == s.b.last.time  # both stepped alike
    readout = app.gui.compare_readout
    assert wait_until(lambda: f"t = {s.last.time:.3f} s" in readout.content)
    got = readout_numbers(readout.content)
    model = app.page.robot.model
    com_a = com_from_poses(model, s.xpos, s.xquat)
    com_b = com_from_poses(model, s.b.xpos, s.b.xquat)
    assert np.allclose(com_a, s.overlay.com_world, atol=1e-9)  # the two CoM paths agree
    want_mm = 1e3 * np.linalg.norm(com_a - com_b)
    assert want_mm > 0.05
    assert got["com_mm"] == pytest.approx(want_mm, abs=0.051)
    dq = np.abs(s.last.q_joints - s.b.last.q_joints)
    assert got["dq_deg"] == pytest.approx(np.degrees(dq.max()), abs=0.0051)
    assert got["dq_deg"] > 0.01
    assert got["joint"] == app.joint_names[int(np.argmax(dq))]
    for e, tick in zip(got["effort"], (s.last, s.b.last), strict=True):
        assert e == pytest.approx(float(tick.tau_gc @ tick.tau_gc), rel=1e-3)  # Eq. 4, W = I
    assert got["status"] == ("ok" if s.status.ok else "fell", "ok" if s.b.status.ok else "fell")
    assert "comparing A" in app.gui.status.content or wait_until(
        lambda: "comparing A" in app.gui.status.content
    )
    app.loop.resume()


def test_keep_b_makes_b_the_robot_with_its_values(app) -> None:
    start_comparison(app)
    edit(app, "B")
    app.gui.weight["mom_j"].value = math.log10(0.3)
    assert wait_until(lambda: weight(snap(app).b) == pytest.approx(0.3))
    edit(app, "A")  # the board shows A's 1.0 ...
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(0.0))
    app.gui.keep_b.value = True  # ... until B is kept
    assert wait_until(lambda: snap(app).b is None)
    assert weight(snap(app)) == pytest.approx(0.3)
    assert app.loop.submit(lambda sim: sim.attractor("mom_j").weight, wait=True) == pytest.approx(
        0.3
    )
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(math.log10(0.3)))
    assert wait_until(lambda: not app.gui.compare.disabled and app.gui.board_edits.disabled)
    assert app.gui.board_edits.value == "A" and app.gui.board_editing.visible is False
    assert wait_until(lambda: not app.view("robot").view_b.visible)
    assert wait_until(lambda: app.gui.compare_readout.content == IDLE_TEXT)


def test_keep_a_keeps_a(app) -> None:
    start_comparison(app)
    edit(app, "B")
    app.gui.weight["mom_j"].value = math.log10(0.3)
    assert wait_until(lambda: weight(snap(app).b) == pytest.approx(0.3))
    app.gui.keep_a.value = True
    assert wait_until(lambda: snap(app).b is None)
    assert weight(snap(app)) == 1.0
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(0.0))


def test_reset_returns_the_view_to_idle(app) -> None:
    start_comparison(app)
    edit(app, "B")
    reset_and_wait(app, min_sim_time=0.05)
    s = snap(app)
    assert s.b is None and s.editing == "a"
    assert not app.gui.compare.disabled
    assert app.gui.board_edits.disabled and app.gui.board_edits.value == "A"
    assert app.gui.keep_a.disabled and app.gui.keep_b.disabled
    assert app.gui.compare_readout.content == IDLE_TEXT
    assert wait_until(lambda: app.gui.board_editing.visible is False)
    assert wait_until(lambda: not app.view("robot").view_b.visible)
    assert not any("comparing" in line for line in app.page.status_lines())


def test_a_scrub_shows_the_moments_values_on_the_board(app) -> None:
    reset_and_wait(app, min_sim_time=0.05)
    assert wait_until(lambda: snap(app).sim_time > 0.3)
    t_before = snap(app).sim_time
    app.gui.weight["mom_j"].value = math.log10(3.0)
    assert wait_until(lambda: weight(snap(app)) == pytest.approx(3.0))
    assert wait_until(lambda: snap(app).sim_time > t_before + 0.3)
    app.loop.scrub(t_before - 0.1)
    assert wait_until(lambda: snap(app).in_past and weight(snap(app)) == 1.0)
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(0.0))
    app.loop.scrub(snap(app).history_span[1])  # the newest moment: 3.0 again
    assert wait_until(lambda: weight(snap(app)) == pytest.approx(3.0))
    assert wait_until(lambda: app.gui.weight["mom_j"].value == pytest.approx(math.log10(3.0)))
    reset_and_wait(app, min_sim_time=0.05)


def test_another_robot_ends_the_comparison_and_b_is_made_of_it(app) -> None:
    start_comparison(app)
    robot = app.view("robot")
    assert wait_until(lambda: robot.view_b is not None and robot.view_b.visible)
    resets = snap(app).resets
    app.gui.scene.value = "quadruped"
    assert wait_until(lambda: app._last_resets == snap(app).resets > resets, timeout=60.0)
    assert snap(app).b is None and robot.view_b is None  # the old robot's B is gone
    assert not app.gui.compare.disabled and app.gui.board_edits.disabled
    app.gui.compare.value = True
    assert wait_until(lambda: robot.view_b is not None and robot.view_b.visible, timeout=60.0)
    assert robot.view_b.model is app.page.robot.model
    assert len(robot.view_b.body_ids) == len(robot.view.body_ids)
    app.gui.scene.value = "stand"
    assert wait_until(lambda: "stand" in snap(app).scene and app._last_resets == snap(app).resets)


def test_an_edit_for_b_sent_just_after_keep_a_never_lands_on_a(app) -> None:
    start_comparison(app)
    edit(app, "B")
    gain_a = snap(app).attractor("mom_j").values["gain"]
    app.gui.keep_a.value = True  # one browser: Keep A (queued) ...
    app.set_attractor("mom_j", "gain", 3.0)  # ... another, still on B, edits B just after
    app.set_attractor("mom_j", "weight", 0.5)
    assert wait_until(lambda: snap(app).b is None)
    served = app.loop.submit(lambda sim: sim.attractor("mom_j").gain, wait=True, robots="a")
    assert served == gain_a and weight(snap(app)) != 0.5  # B's edits went with B
    assert wait_until(lambda: app.gui.board_edits.value == "A")
    app.set_attractor("mom_j", "gain", 3.0)  # the board edits A now: A
    assert wait_until(lambda: snap(app).attractor("mom_j").values["gain"] == 3.0)
    app.set_attractor("mom_j", "gain", gain_a)
    assert wait_until(lambda: snap(app).attractor("mom_j").values["gain"] == gain_a)
