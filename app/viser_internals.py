"""Every use of viser's private internals, in one place, checked against the installed viser.

The app needs a few things viser offers no public API for (tested with the viser versions
``pyproject.toml`` allows, :data:`TESTED`):

- **Reading each websocket itself** (the input bounds of
  :mod:`wbmc.app.playground.security`): ``viser.infra._infra._message_consumer`` is replaced,
  and the per-connection ``handle_incoming`` it is handed gives, from its free variables, the
  server (``self``), the client id (``client_id``) and the connection (``client_connection``),
  whose ``_handle_incoming_message`` are then awaited in order.
- **A browser's websocket by client id** (its token's role, its cookie, its ``Host``):
  ``ViserServer._websock_server._live_connections``.
- **A GUI input by its uuid** (a view-only client's change shown back):
  ``GuiApi._gui_input_handle_from_uuid``, and a handle's state ``_impl`` (``uuid``,
  ``is_button``).
- **The upload handlers** (:mod:`wbmc.app.playground.uploads`): ``viser._messages``'
  ``FileTransferStartUpload`` and ``FileTransferPart``, ``GuiApi._current_file_upload_states``,
  ``GuiApi._websock_interface._incoming_handlers``, ``GuiApi._handle_file_transfer_start`` and
  ``_handle_file_transfer_part``.
- **Poses without per-call checks** (:class:`wbmc.app.scene_view.RobotView`): a scene node
  handle's ``_impl`` (``position``, ``wxyz``, ``name``, ``removed``, ``api``),
  ``SceneApi._queue_scene_message`` and ``viser._messages``' ``SetPositionMessage`` and
  ``SetOrientationMessage``.
- **Plot data without per-call casts** (:func:`set_uplot_data`, the in-page plots): a uPlot
  handle's ``_impl`` (``props``, ``removed``) and ``_queue_update``; viser's setter builds four
  ``npt.NDArray[...]`` aliases per array to compare against the type hint (~0.25 ms for a
  plot's 13 series, 20 times a second on every page).
- **The value a browser's message set** (:class:`wbmc.app.playground.panels.GuiSync`): a
  handle state's ``sync_cb``, which viser calls on its event loop with the message's value
  (cast as stored) right after storing it and before the update callbacks; another thread may
  write ``handle.value`` in between, so a callback reading it could see that value instead.

:func:`check_installed` checks every name above against the installed viser (the playground
calls it before it starts its server, :func:`check_server` on the server it started);
each raises :class:`ViserInternalsChanged` naming what is missing, and so does every accessor
below: none returns an empty default that would quietly turn a feature off.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import types
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

TESTED = "1.1"  # the viser minor version this module is tested with (pyproject.toml's pin)
HANDLE_INCOMING_VARS = ("self", "client_id", "client_connection")


class ViserInternalsChanged(RuntimeError):
    """A private part of viser the app relies on is not there (another viser version)."""

    def __init__(self, what: str) -> None:
        import viser

        version = getattr(viser, "__version__", "?")
        self.what = what
        super().__init__(
            f"viser {version} has changed: {what} (wbmc is tested with viser {TESTED}.x; "
            "install that, or update app/viser_internals.py)"
        )


def _need(obj: Any, name: str, where: str) -> Any:
    """``obj.name``, else :class:`ViserInternalsChanged` naming ``where.name``."""
    try:
        return getattr(obj, name)
    except AttributeError:
        raise ViserInternalsChanged(f"{where}.{name} is missing") from None


def _module(name: str) -> types.ModuleType:
    try:
        return importlib.import_module(name)
    except ImportError:
        raise ViserInternalsChanged(f"module {name} is missing") from None


def _fields(cls: type, names: set[str], where: str) -> None:
    """``cls`` is a dataclass with at least the fields ``names``."""
    found = {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()
    missing = names - found
    if missing:
        raise ViserInternalsChanged(f"{where} has no field {', '.join(sorted(missing))}")


def _infra() -> types.ModuleType:
    return _module("viser.infra._infra")


def _messages() -> types.ModuleType:
    return _module("viser._messages")


# --- the checks ---------------------------------------------------------------------------
def _codes(code: types.CodeType) -> Iterator[types.CodeType]:
    """``code`` and every function's code nested in it."""
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _codes(const)


def handle_incoming_vars() -> tuple[str, ...]:
    """The free variables of viser's per-connection ``handle_incoming`` (found in the code of
    ``WebsockServer``'s methods, without a connection)."""
    server_cls = _need(_infra(), "WebsockServer", "viser.infra._infra")
    for _, fn in inspect.getmembers(server_cls, inspect.isfunction):
        for code in _codes(fn.__code__):
            if code.co_name == "handle_incoming":
                return code.co_freevars
    raise ViserInternalsChanged("viser.infra._infra.WebsockServer has no handle_incoming")


def check_installed() -> None:
    """Check every private name this module uses against the installed viser (see the module
    docstring); :class:`ViserInternalsChanged` names the first one missing."""
    infra = _infra()
    consumer = _need(infra, "_message_consumer", "viser.infra._infra")
    params = list(inspect.signature(consumer).parameters)
    if not inspect.iscoroutinefunction(consumer) or len(params) != 3:
        raise ViserInternalsChanged(
            "viser.infra._infra._message_consumer is no longer "
            f"async (websocket, handle_message, message_class): {params}"
        )
    missing = set(HANDLE_INCOMING_VARS) - set(handle_incoming_vars())
    if missing:
        raise ViserInternalsChanged(
            f"handle_incoming no longer holds {', '.join(sorted(missing))} (its free variables)"
        )
    for cls_name in ("WebsockServer", "WebsockClientConnection"):
        cls = _need(infra, cls_name, "viser.infra._infra")
        _need(cls, "_handle_incoming_message", f"viser.infra._infra.{cls_name}")
    messages = _messages()
    for name, fields in (
        ("FileTransferStartUpload", {"transfer_uuid", "filename", "part_count", "size_bytes"}),
        ("FileTransferPart", {"transfer_uuid", "part_index", "content"}),
        ("SetPositionMessage", {"name", "position"}),
        ("SetOrientationMessage", {"name", "wxyz"}),
    ):
        _fields(_need(messages, name, "viser._messages"), fields, f"viser._messages.{name}")
    gui_api = _need(_module("viser._gui_api"), "GuiApi", "viser._gui_api")
    for name in ("_handle_file_transfer_start", "_handle_file_transfer_part"):
        _need(gui_api, name, "viser.GuiApi")
    _need(_need(_module("viser._scene_api"), "SceneApi", "viser._scene_api"),
          "_queue_scene_message", "viser.SceneApi")  # fmt: skip
    handles = _module("viser._gui_handles")
    _fields(_need(handles, "_GuiHandleState", "viser._gui_handles"),
            {"uuid", "is_button", "props", "removed", "sync_cb"},
            "viser._gui_handles._GuiHandleState")  # fmt: skip
    queue_update = _need(_need(handles, "GuiUplotHandle", "viser._gui_handles"), "_queue_update",
                         "viser._gui_handles.GuiUplotHandle")  # fmt: skip
    if getattr(queue_update, "__isabstractmethod__", False):
        raise ViserInternalsChanged("viser._gui_handles.GuiUplotHandle._queue_update is missing")
    _fields(_need(messages, "GuiUplotProps", "viser._messages"), {"data"},
            "viser._messages.GuiUplotProps")  # fmt: skip
    _fields(_need(_module("viser._scene_handles"), "_SceneNodeHandleState", "viser._scene_handles"),
            {"name", "api", "wxyz", "position", "removed"},
            "viser._scene_handles._SceneNodeHandleState")  # fmt: skip


def check_server(server: Any) -> None:
    """Check the private attributes of a running ``viser.ViserServer`` this module uses."""
    live_connections(server)
    gui_input_handles(server.gui)
    upload_internals(server)


# --- the websocket reader -----------------------------------------------------------------
def message_consumer() -> Callable[..., Any]:
    """viser's own websocket reader (``viser.infra._infra._message_consumer``) as it is now."""
    return _need(_infra(), "_message_consumer", "viser.infra._infra")


def install_message_consumer(consumer: Callable[..., Any]) -> None:
    """Read every viser websocket of this process with ``consumer`` (same signature as
    viser's: ``async (websocket, handle_message, message_class)``)."""
    infra = _infra()
    _need(infra, "_message_consumer", "viser.infra._infra")
    infra._message_consumer = consumer  # noqa: SLF001


@dataclasses.dataclass(frozen=True)
class ConnectionParts:
    """What viser's per-connection ``handle_incoming`` closes over: the websocket server, the
    client id and the client's connection."""

    server: Any  # viser.infra._infra.WebsockServer
    client_id: int
    connection: Any  # viser.infra._infra.WebsockClientConnection

    async def dispatch(self, message: Any) -> None:
        """viser's handlers for ``message``: the server's, then the connection's, awaited
        (one client's messages handled in order)."""
        await self.server._handle_incoming_message(self.client_id, message)  # noqa: SLF001
        await self.connection._handle_incoming_message(self.client_id, message)  # noqa: SLF001


def connection_parts(handle_message: Callable[..., Any]) -> ConnectionParts:
    """The server, client id and connection of viser's ``handle_incoming`` (the function its
    websocket reader is handed); :class:`ViserInternalsChanged` if it no longer holds them."""
    code = getattr(handle_message, "__code__", None)
    cells = getattr(handle_message, "__closure__", None) or ()
    names = code.co_freevars if code is not None else ()
    try:
        found = {n: c.cell_contents for n, c in zip(names, cells, strict=True)}
    except (ValueError, TypeError):
        found = {}
    missing = [n for n in HANDLE_INCOMING_VARS if n not in found]
    if missing:
        raise ViserInternalsChanged(
            f"handle_incoming no longer holds {', '.join(missing)} (its free variables: "
            f"{', '.join(names) or 'none'})"
        )
    return ConnectionParts(found["self"], found["client_id"], found["client_connection"])


# --- connections and GUI handles ------------------------------------------------------------
def live_connections(server: Any) -> dict[int, Any]:
    """The websockets of ``server``'s connected clients, by client id (viser's own dict)."""
    websock = _need(server, "_websock_server", "viser.ViserServer")
    found = _need(websock, "_live_connections", "viser.infra._infra.WebsockServer")
    if not isinstance(found, dict):
        raise ViserInternalsChanged("WebsockServer._live_connections is not a dict")
    return found


def live_connection(server: Any, client_id: int) -> Any | None:
    """The websocket of client ``client_id`` (None: not connected)."""
    return live_connections(server).get(client_id)


def gui_input_handles(gui: Any) -> dict[str, Any]:
    """A ``GuiApi``'s (the server's, or one client's) input handles by uuid."""
    found = _need(gui, "_gui_input_handle_from_uuid", "viser.GuiApi")
    if not isinstance(found, dict):
        raise ViserInternalsChanged("GuiApi._gui_input_handle_from_uuid is not a dict")
    return found


def handle_uuid(handle: Any) -> str:
    """A GUI handle's uuid (its element's id in the page)."""
    return str(_need(_need(handle, "_impl", "a viser GUI handle"), "uuid", "_GuiHandleState"))


def is_button(handle: Any) -> bool:
    """Whether a GUI input handle is a button (it has no value to show back)."""
    return bool(_need(_need(handle, "_impl", "a viser GUI handle"), "is_button", "_GuiHandleState"))


def watch_sent_values(handle: Any, record: Callable[[Any], None]) -> None:
    """Call ``record(value)`` on viser's event loop with each value a browser's message sets
    on ``handle``, before the handle's update callbacks run (a button has none: viser
    broadcasts no value for it)."""
    state = _need(handle, "_impl", "a viser GUI handle")
    sync = _need(state, "sync_cb", "_GuiHandleState")
    if sync is None:
        return

    def sync_and_record(client_id: Any, updates: dict[str, Any]) -> None:
        if "value" in updates:
            record(updates["value"])
        sync(client_id, updates)

    state.sync_cb = sync_and_record


# --- uploads ------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class UploadInternals:
    """viser's upload handling on one server: the message classes, its in-flight transfers, its
    handler table and its two handlers."""

    start_cls: type
    part_cls: type
    states: dict[str, Any]  # transfer uuid -> viser's state of it
    handlers: dict[type, list[Callable[..., Any]]]  # message class -> handlers
    start: Callable[..., Any]
    part: Callable[..., Any]


def upload_internals(server: Any) -> UploadInternals:
    """The upload parts of ``server`` (a ``viser.ViserServer``)."""
    messages = _messages()
    start_cls = _need(messages, "FileTransferStartUpload", "viser._messages")
    part_cls = _need(messages, "FileTransferPart", "viser._messages")
    _fields(start_cls, {"transfer_uuid", "filename", "part_count", "size_bytes"},
            "viser FileTransferStartUpload")  # fmt: skip
    _fields(part_cls, {"transfer_uuid", "part_index", "content"}, "viser FileTransferPart")
    gui = server.gui
    states = _need(gui, "_current_file_upload_states", "viser.GuiApi")
    interface = _need(gui, "_websock_interface", "viser.GuiApi")
    handlers = _need(interface, "_incoming_handlers", "viser's websocket interface")
    start = _need(gui, "_handle_file_transfer_start", "viser.GuiApi")
    part = _need(gui, "_handle_file_transfer_part", "viser.GuiApi")
    if not isinstance(states, dict) or not isinstance(handlers, dict):
        raise ViserInternalsChanged("viser's upload state or handler table is not a dict")
    return UploadInternals(start_cls, part_cls, states, handlers, start, part)


# --- poses --------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PoseParts:
    """What setting scene nodes' poses without viser's per-call checks needs: each handle's
    state, its scene's message queue, and the two message classes."""

    impls: list[Any]  # each handle's _SceneNodeHandleState
    queues: list[Callable[[Any], None]]  # each one's SceneApi._queue_scene_message
    set_position: type
    set_orientation: type


def pose_parts(handles: list[Any]) -> PoseParts:
    """The pose parts of scene node ``handles``."""
    impls = [_need(h, "_impl", "a viser scene node handle") for h in handles]
    for impl in impls:
        for name in ("position", "wxyz", "name", "removed"):
            _need(impl, name, "_SceneNodeHandleState")
    queues = [
        _need(_need(impl, "api", "_SceneNodeHandleState"), "_queue_scene_message", "SceneApi")
        for impl in impls
    ]
    messages = _messages()
    return PoseParts(
        impls,
        queues,
        _need(messages, "SetPositionMessage", "viser._messages"),
        _need(messages, "SetOrientationMessage", "viser._messages"),
    )


# --- plot data ----------------------------------------------------------------------------
def set_uplot_data(handle: Any, data: tuple[Any, ...]) -> None:
    """``handle.data = data`` for a uPlot handle as viser's setter does it (float64 arrays in
    the handle's props, a ``GuiUpdateMessage`` queued), minus its per-array type-hint casts.
    The arrays are the caller's to give away: each is stored and sent as it is (a contiguous
    float64 array is not copied)."""
    impl = _need(handle, "_impl", "a viser uPlot handle")
    if _need(impl, "removed", "_GuiHandleState"):
        raise RuntimeError("Cannot assign to 'data' on a removed GuiUplotHandle.")
    value = tuple(np.ascontiguousarray(x, dtype=np.float64) for x in data)
    _need(impl, "props", "_GuiHandleState").data = value
    _need(handle, "_queue_update", "GuiUplotHandle")("data", value)
