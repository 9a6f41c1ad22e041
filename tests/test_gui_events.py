"""A browser's change is the one its message carried: the render thread may write the same
handle (a snapshot's value, a gizmo put back at the hand) between the message and the moment
the callback runs (viser's callback threads held busy here, as under load)."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from helpers import as_a_browser, wait_for


@contextmanager
def callbacks_held(app: Any) -> Iterator[None]:  # noqa: ANN401
    """Every thread of viser's callback pool busy until the block ends."""
    pool = app.server._thread_executor
    release, held = threading.Event(), threading.Semaphore(0)

    def hold() -> None:
        held.release()
        release.wait(30.0)

    for _ in range(pool._max_workers):
        pool.submit(hold)
    try:
        for _ in range(pool._max_workers):
            assert held.acquire(timeout=30.0)
        yield
    finally:
        release.set()


def handled(app: Any) -> None:  # noqa: ANN401
    """viser's loop has handled the messages so far (its callbacks awaited there have run)."""
    asyncio.run_coroutine_threadsafe(asyncio.sleep(0), app.server._event_loop).result(30)


def _settings(app: Any) -> Any:  # noqa: ANN401
    return app.loop.submit(lambda sim: sim.realism.settings, wait=True)


def test_a_knob_takes_the_value_the_browser_sent(app) -> None:  # noqa: ANN001
    handle = app.gui.realism["torque_noise_nm"]
    with callbacks_held(app):
        as_a_browser(app, [([(handle, 0.5)], lambda: handle.value == 0.5)])
        handled(app)
        app.sync.write(lambda: setattr(handle, "value", 0.0))  # the render thread: a snapshot's
    wait_for(lambda: _settings(app), lambda s: s.torque_noise_nm == 0.5, 30, "the browser's")
    assert app.view("realism").set_knob("torque_noise_nm", 0.0)
    wait_for(lambda: _settings(app), lambda s: not s.active, 30, "off again")


def test_a_knob_takes_its_message_value_though_another_thread_wrote_first(app) -> None:  # noqa: ANN001
    """Another thread writes the knob between viser storing the browser's value and the
    callback reading it (an earlier callback stands in for it, on viser's loop): the value
    taken is the message's."""
    handle = app.gui.realism["torque_noise_nm"]

    wrote = threading.Event()

    async def written_in_between(_event: Any) -> None:  # noqa: ANN401
        app.sync.write(lambda: setattr(handle, "value", 0.0))
        wrote.set()

    handle._impl.update_cb.insert(0, written_in_between)
    try:
        as_a_browser(app, [([(handle, 0.25)], wrote.is_set)])
    finally:
        handle._impl.update_cb.remove(written_in_between)
    wait_for(lambda: _settings(app), lambda s: s.torque_noise_nm == 0.25, 30, "the message's")
    assert app.view("realism").set_knob("torque_noise_nm", 0.0)
    wait_for(lambda: _settings(app), lambda s: not s.active, 30, "off again")


def test_a_drag_takes_the_position_the_browser_sent(app) -> None:  # noqa: ANN001
    from viser import _messages

    gizmo = app.view("targets").handles["ee_r_wrist"]
    hand = app.loop.submit(lambda s: s.data.site("r_wrist").xpos.copy(), wait=True)
    target = hand + np.array([0.05, 0.0, 0.05])
    msg = _messages.TransformControlsUpdateMessage(
        name="/targets/r_wrist", wxyz=(1.0, 0.0, 0.0, 0.0), position=tuple(target)
    )
    with callbacks_held(app):
        asyncio.run_coroutine_threadsafe(  # what viser does with a browser's drag
            app.server.scene._handle_transform_controls_updates(1, msg), app.server._event_loop
        ).result(30)
        app.sync.write(lambda: setattr(gizmo, "position", tuple(hand)))  # put back at the hand
    got = wait_for(
        lambda: app.loop.submit(lambda s: s.attractor("ee_r_wrist").target.copy(), wait=True),
        lambda t: np.allclose(t, target), 30, "the dragged target",
    )  # fmt: skip
    assert np.allclose(got, target)
    app.release_target("r_wrist")
    wait_for(
        lambda: app.loop.submit(lambda s: s.attractor("ee_r_wrist").enabled, wait=True),
        lambda on: not on, 30, "released",
    )  # fmt: skip
