"""The private parts of viser the app relies on, all reached through
:mod:`wbmc.app.viser_internals`: each one is in the installed viser (a release that renames one
fails here, naming it), and with one taken away the check, the accessors and the server's start
raise an error naming what changed, never a quiet empty default."""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import viser
from browser import free_port
from wbmc.app import viser_internals as vi
from wbmc.app.playground.security import serve_viser

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]
SOURCES = REPO / "app"

# (module, attribute path) of every private name the app relies on
RELIED_ON = [
    ("viser.infra._infra", "_message_consumer"),
    ("viser.infra._infra", "WebsockServer._handle_incoming_message"),
    ("viser.infra._infra", "WebsockClientConnection._handle_incoming_message"),
    ("viser._messages", "FileTransferStartUpload"),
    ("viser._messages", "FileTransferPart"),
    ("viser._messages", "SetPositionMessage"),
    ("viser._messages", "SetOrientationMessage"),
    ("viser._gui_api", "GuiApi._handle_file_transfer_start"),
    ("viser._gui_api", "GuiApi._handle_file_transfer_part"),
    ("viser._scene_api", "SceneApi._queue_scene_message"),
    ("viser._gui_handles", "_GuiHandleState"),
    ("viser._scene_handles", "_SceneNodeHandleState"),
    ("viser._gui_handles", "GuiUplotHandle._queue_update"),
    ("viser._messages", "GuiUplotProps"),
]


def _resolve(module: str, path: str) -> Any:
    obj: Any = importlib.import_module(module)
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize(("module", "path"), RELIED_ON, ids=[p for _, p in RELIED_ON])
def test_each_relied_on_name_is_in_the_installed_viser(module: str, path: str) -> None:
    try:
        _resolve(module, path)
    except (ImportError, AttributeError) as exc:
        pytest.fail(f"viser {viser.__version__} has no {module}.{path}: {exc}")


def test_the_whole_check_passes_on_the_installed_viser() -> None:
    vi.check_installed()
    assert set(vi.HANDLE_INCOMING_VARS) <= set(vi.handle_incoming_vars())


def test_a_running_server_has_what_the_app_reads() -> None:
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        vi.check_server(server)
        assert vi.live_connections(server) == {}
        slider = server.gui.add_slider("x", 0.0, 1.0, 0.1, 0.5)
        button = server.gui.add_button("b")
        uuid = vi.handle_uuid(slider)
        assert vi.gui_input_handles(server.gui)[uuid] is slider
        assert vi.is_button(button) and not vi.is_button(slider)
        frame = server.scene.add_frame("/f")
        parts = vi.pose_parts([frame])
        assert parts.impls[0].name == "/f" and callable(parts.queues[0])
    finally:
        server.stop()


def test_plot_data_is_set_as_the_public_setter_sets_it() -> None:
    """:func:`set_uplot_data` leaves the handle and the queued update as ``handle.data = ...``
    does (float64 values, contiguous), and refuses a removed plot as viser does."""
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        series = ({"label": "t"}, {"label": "y"})
        public = server.gui.add_uplot(data=(np.zeros(2), np.zeros(2)), series=series)
        fast = server.gui.add_uplot(data=(np.zeros(2), np.zeros(2)), series=series)
        queued: dict[str, list[Any]] = {"public": [], "fast": []}
        for key, handle in (("public", public), ("fast", fast)):

            def recording(name: str, value: Any, _real=handle._queue_update, _key=key) -> None:  # noqa: ANN001
                queued[_key].append((name, value))
                _real(name, value)

            object.__setattr__(handle, "_queue_update", recording)
        rows = np.arange(12.0).reshape(4, 3)
        data = (np.arange(4), rows[:, 1], rows[:, 2].astype(np.float32))
        public.data = data
        vi.set_uplot_data(fast, data)
        for got in (fast.data, queued["fast"][0][1]):
            assert len(got) == 3
            for mine, theirs in zip(got, public.data, strict=True):
                assert mine.dtype == theirs.dtype == np.float64 and mine.flags.c_contiguous
                np.testing.assert_array_equal(mine, theirs)
        assert [n for n, _ in queued["fast"]] == [n for n, _ in queued["public"]] == ["data"]
        fast.remove()
        with pytest.raises(RuntimeError, match="removed"):
            vi.set_uplot_data(fast, data)
    finally:
        server.stop()


def test_a_browsers_value_is_handed_over_as_viser_stores_it() -> None:
    """:func:`watch_sent_values` gets the message's value as stored (cast: a slider's int to
    a float) while viser still broadcasts it to the other browsers; a button is left as it is;
    a handle state without ``sync_cb`` is a clear error."""
    import asyncio

    from viser import _messages

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        slider = server.gui.add_slider("x", 0.0, 2.0, 0.1, 0.5)
        broadcast: list[dict[str, Any]] = []
        real = slider._impl.sync_cb
        slider._impl.sync_cb = lambda cid, updates: (broadcast.append(updates), real(cid, updates))
        seen: list[tuple[Any, Any]] = []
        vi.watch_sent_values(slider, lambda value: seen.append((value, slider.value)))
        message = _messages.GuiUpdateMessage(slider._impl.uuid, {"value": 1})
        asyncio.run_coroutine_threadsafe(
            server.gui._handle_gui_updates(7, message), server._event_loop
        ).result(30)
        assert seen == [(1.0, 1.0)] and type(seen[0][0]) is float
        assert broadcast == [{"value": 1.0}]
        button = server.gui.add_button("b")
        vi.watch_sent_values(button, seen.append)
        assert button._impl.sync_cb is None
    finally:
        server.stop()
    fake = type("Handle", (), {"_impl": object()})()
    with pytest.raises(vi.ViserInternalsChanged, match="sync_cb"):
        vi.watch_sent_values(fake, print)


def test_viser_is_pinned_to_the_tested_minor_version() -> None:
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    (spec,) = [d for d in deps if re.match(r"viser\b", d)]
    major, minor = (int(x) for x in vi.TESTED.split("."))
    assert spec.replace(" ", "") == f"viser>={major}.{minor},<{major}.{minor + 1}", spec
    assert viser.__version__.startswith(f"{vi.TESTED}."), viser.__version__


def test_no_other_module_of_the_app_uses_a_private_viser_name() -> None:
    pattern = re.compile(r"_infra\b|__closure__|\b_message_consumer\b|\._impl\b|\b_messages\b|"
                         r"_live_connections|_gui_input_handle_from_uuid|_queue_scene_message|"
                         r"_current_file_upload_states|_incoming_handlers")  # fmt: skip
    offenders = []
    for path in sorted(SOURCES.rglob("*.py")):
        if path.name == "viser_internals.py":
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{path.relative_to(REPO)}:{n}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


# --- one part taken away: a clear error naming it -----------------------------------------
@pytest.mark.parametrize(
    ("module", "owner", "name"),
    [
        ("viser.infra._infra", None, "_message_consumer"),
        ("viser.infra._infra", "WebsockServer", "_handle_incoming_message"),
        ("viser._messages", None, "FileTransferPart"),
        ("viser._gui_api", "GuiApi", "_handle_file_transfer_start"),
        ("viser._scene_api", "SceneApi", "_queue_scene_message"),
        ("viser._gui_handles", "GuiUplotHandle", "_queue_update"),
    ],
)
def test_a_name_taken_away_fails_the_check_naming_it(
    monkeypatch: pytest.MonkeyPatch, module: str, owner: str | None, name: str
) -> None:
    target: Any = importlib.import_module(module)
    if owner is not None:  # the class that defines it (a base class of the owner's, maybe)
        target = next(c for c in getattr(target, owner).__mro__ if name in vars(c))
    monkeypatch.delattr(target, name)
    with pytest.raises(vi.ViserInternalsChanged, match=re.escape(name)) as caught:
        vi.check_installed()
    assert viser.__version__ in str(caught.value) and vi.TESTED in str(caught.value)


def test_handle_incoming_without_its_variables_is_a_clear_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(vi, "HANDLE_INCOMING_VARS", (*vi.HANDLE_INCOMING_VARS, "renamed_var"))
    with pytest.raises(vi.ViserInternalsChanged, match="renamed_var"):
        vi.check_installed()

    def handle_incoming(message: Any) -> None:  # no closure at all
        del message

    with pytest.raises(vi.ViserInternalsChanged, match="client_connection"):
        vi.connection_parts(handle_incoming)


def test_the_connection_parts_come_from_the_closure() -> None:
    def made(self: object, client_id: int, client_connection: object) -> Any:
        def handle_incoming(message: Any) -> None:
            del message
            _ = (self, client_id, client_connection)

        return handle_incoming

    server, conn = object(), object()
    parts = vi.connection_parts(made(server, 7, conn))
    assert (parts.server, parts.client_id, parts.connection) == (server, 7, conn)


def test_a_server_without_its_parts_is_a_clear_error() -> None:
    fake = type("Server", (), {"gui": object()})()
    with pytest.raises(vi.ViserInternalsChanged, match="_websock_server"):
        vi.check_server(fake)
    with pytest.raises(vi.ViserInternalsChanged, match="_gui_input_handle_from_uuid"):
        vi.gui_input_handles(object())
    with pytest.raises(vi.ViserInternalsChanged, match="_current_file_upload_states"):
        vi.upload_internals(fake)


def test_the_playground_refuses_to_start_its_server_on_a_changed_viser(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delattr(importlib.import_module("viser.infra._infra"), "_message_consumer")
    with pytest.raises(vi.ViserInternalsChanged, match="_message_consumer"):
        serve_viser("127.0.0.1", free_port())
