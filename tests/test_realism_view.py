"""The page's Realism folder: each knob reaches the robot the board edits, checked
against what the slider offers; the model errors wait for a reset."""

from __future__ import annotations

import pytest
from helpers import wait_for


def _settings(app):  # noqa: ANN001, ANN202
    return app.loop.submit(lambda sim: sim.realism.settings, wait=True)


def test_a_knob_reaches_the_simulation_live(app) -> None:  # noqa: ANN001
    knobs = app.gui.realism
    assert set(knobs) >= {"torque_bandwidth_hz", "torque_delay_ms", "mass_error", "seed"}
    knobs["torque_bandwidth_hz"].value = 40.0
    s = wait_for(lambda: _settings(app), lambda s: s.torque_bandwidth_hz == 40.0, 30, "knob")
    assert app.loop.submit(lambda sim: sim.realism.acts, wait=True)
    assert s.torque_delay_ms == 0.0
    knobs["torque_bandwidth_hz"].value = 0.0
    wait_for(lambda: _settings(app), lambda s: not s.active, 30, "off again")


@pytest.mark.parametrize("bad", [float("nan"), -1.0, 1e9])
def test_a_value_the_slider_does_not_offer_is_refused(app, bad: float) -> None:  # noqa: ANN001
    n0 = len(app.notices)
    app.gui.realism["torque_delay_ms"].value = bad
    wait_for(lambda: len(app.notices), lambda n: n > n0, 30, "a notice")
    assert any("realism.torque_delay_ms" in n for n in list(app.notices)[n0:])
    assert _settings(app).torque_delay_ms == 0.0
    wait_for(lambda: app.gui.realism["torque_delay_ms"].value, lambda v: v == 0.0, 30, "shown")


def test_a_model_error_applies_at_the_reset(app) -> None:  # noqa: ANN001
    app.gui.realism["payload_kg"].value = 5.0
    wait_for(lambda: _settings(app), lambda s: s.payload_kg == 5.0, 30, "payload set")
    mass = app.loop.submit(lambda sim: float(sim.model.body_mass.sum()), wait=True)
    nominal = float(app.loop.sim.robot.mj.body_mass.sum())
    assert mass == pytest.approx(nominal)  # not yet: at the next reset
    app.loop.reset()
    wait_for(
        lambda: app.loop.submit(lambda sim: float(sim.model.body_mass.sum()), wait=True),
        lambda m: m == pytest.approx(nominal + 5.0), 30, "the payload after the reset",
    )  # fmt: skip
    app.gui.realism["payload_kg"].value = 0.0
    wait_for(lambda: _settings(app), lambda s: s.payload_kg == 0.0, 30, "payload off")
    app.loop.reset()
    wait_for(
        lambda: app.loop.submit(lambda sim: float(sim.model.body_mass.sum()), wait=True),
        lambda m: m == pytest.approx(nominal), 30, "nominal again",
    )  # fmt: skip
