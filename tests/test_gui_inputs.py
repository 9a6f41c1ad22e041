"""A raw client's values a control does not offer revert, in every browser, and leave
the controls usable (a NaN push force does not block every later push)."""

from __future__ import annotations

import math

from helpers import CAMERA_MESSAGE, as_a_browser

CAMERA = CAMERA_MESSAGE


def send_values(app, updates: list[tuple[object, object]], until) -> None:  # noqa: ANN001
    """A raw client (the page's own origin) sends GUI updates ``(handle, value)`` and stays
    connected until ``until()`` holds (asserted)."""
    as_a_browser(app, [(updates, until)])


def test_values_a_control_does_not_offer_revert_and_pushes_still_work(app) -> None:
    g = app.gui
    mag0, dur0 = g.push_mag.value, g.push_dur.value
    n = len(app.notices)
    send_values(
        app,
        [
            (g.push_mag, math.nan),
            (g.push_dur, 1e9),
            (g.torque, "no such mode"),
            (g.joint, "NoSuchJoint"),
            (g.contact_forces, "yes"),
            (g.click, 3),
        ],
        # (viser itself drops a checkbox value that is not a bool: no notice needed for that one)
        until=lambda: len(app.notices) >= n + 5,
    )
    refused = list(app.notices)[n:]
    assert all(x.startswith("Value refused") for x in refused), refused
    assert any("force [N]" in x for x in refused) and any("duration [s]" in x for x in refused)
    # every browser shows the values in use again
    assert g.push_mag.value == mag0 and g.push_dur.value == dur0
    assert g.torque.value in g.torque.options and g.joint.value in g.joint.options
    assert g.contact_forces.value is True and g.click.value in g.click.options
    # and the next push is not refused
    pushes: list[int] = []
    app.view("push").on_button("front")
    app.loop.submit(lambda s: pushes.append(len(s.pushes)), wait=True)
    assert pushes == [1]
