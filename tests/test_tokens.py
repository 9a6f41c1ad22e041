"""Network exposure: a token as Jupyter does it (every websocket, loopback clients
included), a view-only link, the Origin check accepting the page's own address, and the Rerun
ports on loopback unless asked, the embedded panel at the address the browser used.

Every test talks to 127.0.0.1: a browser that opened the page as ``192.168.1.5`` is a
connection to 127.0.0.1 whose handshake says ``Host: 192.168.1.5:PORT``."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import threading
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

import msgspec
import pytest
import viser
import websockets
import zstandard
from browser import free_port, listening_on
from helpers import CAMERA_MESSAGE, wait_until
from wbmc.app.cli import main as wbmc_main
from wbmc.app.playground import Playground, PlaygroundConfig
from wbmc.app.playground.security import Access, Gate
from wbmc.app.playground.views.rerun import rerun_host_for
from wbmc.app.recording.server import serve_urls

REPO = Path(__file__).resolve().parent.parent
FULL_T, VIEW_T = "full-token-0123", "view-token-4567"
ELSEWHERE = "192.168.1.5"  # an address a browser may use for the page (never dialled)
CAMERA = CAMERA_MESSAGE


@pytest.fixture(scope="module")
def guarded() -> Any:
    """The playground with a token and a view token, Rerun off, on loopback."""
    app = Playground(
        PlaygroundConfig(port=free_port(), rerun="off", token=FULL_T, view_token=VIEW_T)
    )
    app.start()
    try:
        assert wait_until(lambda: app.loop.snapshot().sim_time > 0.2, 60.0)
        yield app
    finally:
        app.stop()


def _ws(
    port: int,
    *,
    token: str | None = None,
    cookie: str | None = None,
    origin: str | None = None,
    host: str | None = None,
) -> Any:
    """A raw client to 127.0.0.1:``port`` whose handshake names ``host`` (default
    127.0.0.1:port), with ``?token=``, a Cookie header and an Origin as given."""
    sock = socket.create_connection(("127.0.0.1", port))
    query = f"?token={token}" if token else ""
    return websockets.connect(
        f"ws://{host or f'127.0.0.1:{port}'}/{query}",
        sock=sock,
        origin=origin,  # type: ignore[arg-type]
        additional_headers={"Cookie": cookie} if cookie else {},
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        max_size=None,
        open_timeout=30,
    )


def _attempt(port: int, **kw: Any) -> str | int:
    async def run() -> str | int:
        try:
            async with _ws(port, **kw):
                return "open"
        except websockets.InvalidStatus as exc:
            return exc.response.status_code

    return asyncio.run(run())


def _messages(frame: bytes) -> list[dict]:
    """The messages in one of the server's frames (zstd-compressed msgpack)."""
    size, packed = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + packed], max_output_size=size)
    return list(msgspec.msgpack.decode(inner)["messages"])


async def _received(ws: Any, seconds: float) -> list[dict]:
    out: list[dict] = []
    try:
        async with asyncio.timeout(seconds):
            while True:
                raw = await ws.recv()
                if isinstance(raw, bytes):
                    out += _messages(raw)
    except TimeoutError:
        pass
    return out


def _gui(uuid: str, value: Any) -> bytes:
    return msgspec.msgpack.encode(
        {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}}
    )


# ------------------------------------------------------------------------------ tokens
def test_every_websocket_needs_the_token_loopback_included(guarded) -> None:
    port = guarded.server.get_port()
    assert _attempt(port) == 403
    assert _attempt(port, token="wrong-token-000") == 403
    assert _attempt(port, token=FULL_T[:-1]) == 403  # a prefix is not the token
    assert _attempt(port, cookie=f"wbmc_token_{port + 1}={FULL_T}") == 403  # another port's
    assert _attempt(port, token=FULL_T) == "open"
    assert _attempt(port, token=VIEW_T) == "open"
    assert _attempt(port, cookie=f"wbmc_token_{port}={FULL_T}") == "open"  # what the page sets


def test_the_page_asks_for_the_token_and_sets_the_cookie(guarded) -> None:
    port = guarded.server.get_port()
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10)
    assert info.value.code == 403 and b"token" in info.value.read()
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/?token={FULL_T}", timeout=10) as r:
        assert r.status == 200 and b"<html" in r.read(2000).lower()
        cookie = r.headers["Set-Cookie"]
    assert cookie.startswith(f"wbmc_token_{port}={FULL_T};")
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie


def _raw(port: int, head: str) -> tuple[int, bytes]:
    """Send ``head`` (request line and headers, CRLF-separated, no blank line) to 127.0.0.1
    as it is; the response's status and what came with it."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.sendall(head.encode() + b"\r\n\r\n")
        got = b""
        while b"\r\n\r\n" not in got:
            part = sock.recv(65536)
            if not part:
                break
            got += part
        sock.settimeout(2.0)
        try:  # the body, as far as it came with the headers or right after
            while len(got) < 200_000 and (part := sock.recv(65536)):
                got += part
        except TimeoutError:
            pass
    return int(got.split(b" ", 2)[1]), got


# every spelling of the page's path viser resolves to index.html, and other paths
PAGE_SPELLINGS = ["/", "//", "/./", "/index.html", "/index.html/", "/%69ndex.html",
                  "/.//index.html", "/%2e/index.html", "/%2Findex.html", "/INDEX.HTML",
                  "/index.html?x=1", "/nothing-here", "/favicon.ico"]  # fmt: skip


@pytest.mark.parametrize("path", PAGE_SPELLINGS)
def test_nothing_is_served_without_the_token_whatever_the_path(guarded, path: str) -> None:
    port = guarded.server.get_port()
    status, got = _raw(port, f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}")
    assert status == 403 and b"<html" not in got.lower(), got[:300]
    cookie = f"Cookie: wbmc_token_{port}={VIEW_T}"  # with a token, the page is there
    status, got = _raw(port, f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{cookie}")
    assert status in (200, 404), got[:300]


@pytest.mark.parametrize("name", ["Host", "Origin", "Cookie"])
@pytest.mark.parametrize("upgrade", [False, True], ids=["page", "websocket"])
def test_a_header_given_twice_is_refused_not_an_error(guarded, name: str, upgrade: bool) -> None:
    port = guarded.server.get_port()
    values = {
        "Host": (f"127.0.0.1:{port}", f"{ELSEWHERE}:{port}"),
        "Origin": (f"http://127.0.0.1:{port}", "http://evil.example"),
        "Cookie": (f"wbmc_token_{port}={FULL_T}", f"wbmc_token_{port}=wrong-token-000"),
    }
    lines = [f"GET /?token={FULL_T} HTTP/1.1"]
    if name != "Host":
        lines.append(f"Host: 127.0.0.1:{port}")
    lines += [f"{name}: {value}" for value in values[name]]
    if upgrade:
        lines += ["Upgrade: websocket", "Connection: Upgrade", "Sec-WebSocket-Version: 13",
                  "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
                  f"Sec-WebSocket-Protocol: viser-v{viser.__version__}"]  # fmt: skip
    status, got = _raw(port, "\r\n".join(lines))
    assert status in (400, 403), got[:300]
    assert _attempt(port, token=FULL_T) == "open"  # and the server goes on


def test_tokens_generated_beyond_loopback_and_checked(capsys) -> None:
    exposed = Access.resolve("0.0.0.0", None, None)
    assert exposed.token and exposed.view_token and exposed.token != exposed.view_token
    assert len(exposed.token) >= 32 and exposed.role(exposed.token) == "full"
    assert exposed.role(exposed.view_token) == "view" and exposed.role(None) is None
    assert Access.resolve("127.0.0.1", None, None) == Access()  # loopback: as before
    assert Access().role(None) == "full"
    with_view = Access.resolve("127.0.0.1", None, VIEW_T)  # a view link needs a token
    assert with_view.token and with_view.view_token == VIEW_T
    with pytest.raises(ValueError, match="--view-token: must differ"):
        Access.resolve("127.0.0.1", FULL_T, FULL_T)
    for bad in ("short", "has space in it", "x" * 300):
        code = wbmc_main(["playground", "--port", str(free_port()), "--token", bad])
        err = capsys.readouterr().err
        assert code == 2 and "--token" in err and "Traceback" not in err, err
        assert bad not in err  # a secret is not echoed


# ------------------------------------------------------------------------------ origin
def test_the_page_opened_by_another_address_may_connect(guarded) -> None:
    port = guarded.server.get_port()
    page = f"{ELSEWHERE}:{port}"
    assert _attempt(port, host=page, origin=f"http://{page}", token=FULL_T) == "open"
    assert _attempt(port, host=page, origin="http://evil.example", token=FULL_T) == 403
    assert _attempt(port, host=page, origin=f"http://{ELSEWHERE}:1", token=FULL_T) == 403
    assert _attempt(port, host=page, origin=f"http://{page}") == 403  # still no token
    # without a token (loopback), Origin == Host is no proof: a DNS-rebinding page has both
    loopback = Gate("127.0.0.1", port, Access(), ())
    assert not loopback.origin_ok(f"http://evil.example:{port}", f"evil.example:{port}")
    assert loopback.origin_ok(f"http://localhost:{port}", f"localhost:{port}")


# ------------------------------------------------------------------------------ view-only
def test_a_view_only_client_sees_everything_and_changes_nothing(guarded) -> None:
    app = guarded
    port = app.server.get_port()
    weight = app.gui.weight["mom_j"]
    before, wanted = float(weight.value), float(weight.min + 0.3 * (weight.max - weight.min))
    assert before != wanted
    pushes: list[int] = []

    async def view() -> list[dict]:
        async with _ws(port, token=VIEW_T) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA))
            await _received(ws, 1.0)  # the page's state
            await ws.send(_gui(weight._impl.uuid, wanted))
            await ws.send(_gui(app.gui.pause._impl.uuid, True))
            await ws.send(_gui(app.gui.push._impl.uuid, "left"))
            return await _received(ws, 1.5)

    got = asyncio.run(view())
    app.loop.submit(lambda s: pushes.append(len(s.pushes)), wait=True)
    assert float(weight.value) == before and not app.loop.paused and pushes == [0]
    shown = repr(got)
    assert shown.count("View-only link") == 1  # one notice for three refused changes
    reverted = [
        m for m in got if m.get("type") == "GuiUpdateMessage" and m["uuid"] == weight._impl.uuid
    ]
    assert reverted and reverted[-1]["updates"]["value"] == pytest.approx(before)

    async def full() -> None:  # the same change with the full token is applied
        async with _ws(port, token=FULL_T) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA))
            await ws.send(_gui(weight._impl.uuid, wanted))
            assert wait_until(lambda: float(weight.value) == pytest.approx(wanted), 10.0)

    asyncio.run(full())


# ------------------------------------------------------------------------------ Rerun
def test_rerun_urls_at_the_browsers_address() -> None:
    assert rerun_host_for("0.0.0.0", ELSEWHERE) == ELSEWHERE
    assert rerun_host_for("0.0.0.0", None) == "127.0.0.1"
    assert rerun_host_for("127.0.0.1", "localhost") == "127.0.0.1"
    assert rerun_host_for("127.0.0.1", ELSEWHERE) is None  # Rerun not reachable from there
    assert rerun_host_for("10.0.0.7", ELSEWHERE) == "10.0.0.7"
    urls = serve_urls("0.0.0.0", 9876, 9090)
    assert urls.grpc == "rerun+http://127.0.0.1:9876/proxy"  # never 0.0.0.0
    there = urls.at(ELSEWHERE)
    assert (
        there.web == f"http://{ELSEWHERE}:9090/?url=rerun%2Bhttp%3A%2F%2F{ELSEWHERE}%3A9876%2Fproxy"
    )


def test_the_embedded_panel_uses_the_address_the_browser_used(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    grpc, web = free_port(), free_port()
    cfg = PlaygroundConfig(
        port=free_port(), rerun_host="0.0.0.0", rerun_grpc_port=grpc, rerun_web_port=web
    )
    app = Playground(cfg)
    app.start()
    try:
        port = app.server.get_port()
        assert "0.0.0.0" not in app.rerun_urls.web  # the printed link

        async def panel(host: str) -> str:
            async with _ws(port, host=f"{host}:{port}") as ws:
                await ws.send(msgspec.msgpack.encode(CAMERA))
                return repr(await _received(ws, 2.0))

        there, here = asyncio.run(panel(ELSEWHERE)), asyncio.run(panel("127.0.0.1"))
        assert (
            f'src="http://{ELSEWHERE}:{web}/?url=rerun%2Bhttp%3A%2F%2F{ELSEWHERE}%3A{grpc}' in there
        )
        assert f'src="http://127.0.0.1:{web}/' in here and ELSEWHERE not in here
        assert "0.0.0.0" not in there + here
    finally:
        app.stop()


def test_beyond_loopback_a_token_is_printed_and_rerun_stays_on_loopback(tmp_path) -> None:
    """A real ``wbmc playground --host 0.0.0.0``: the printed URL has a token, a websocket
    without it is refused (from loopback too), and the Rerun ports listen on 127.0.0.1."""
    ports = {"--port": free_port(), "--rerun-grpc-port": free_port()}
    ports["--rerun-web-port"] = free_port()
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp_path / "xdg"), TMPDIR=str(tmp_path))
    args = [a for kv in ports.items() for a in (kv[0], str(kv[1]))]
    proc = subprocess.Popen(
        [sys.executable, "-m", "wbmc.app.cli", "playground", "--host", "0.0.0.0", *args],
        cwd=REPO,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        lines.extend(iter(proc.stdout.readline, ""))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert wait_until(lambda: any("view-only link" in x for x in lines), 120.0), (
            lines,
            proc.poll(),
        )
        opened = next(x for x in lines if x.startswith("wbmc playground: open "))
        token = opened.split("?token=")[1].split()[0]
        port = ports["--port"]
        assert listening_on(port) == ["0.0.0.0"]
        for flag in ("--rerun-grpc-port", "--rerun-web-port"):
            assert listening_on(ports[flag]) == ["127.0.0.1"], flag
        assert _attempt(port) == 403
        assert _attempt(port, token=token) == "open"
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    assert proc.stderr is not None and "Traceback" not in proc.stderr.read()


def _msg(kind: str, **fields: Any) -> bytes:
    return msgspec.msgpack.encode({"type": kind, **fields})


def test_a_view_only_client_cannot_drag_click_or_upload(guarded) -> None:
    """A view-only client's gizmo drag, scene clicks and a scene upload never reach viser's
    handlers (a spy of the test's own after them sees none, while the allowed message sent
    after them arrives, in order): the targets, the running scene and the dropdown stay."""
    from viser import _messages

    app = guarded
    port = app.server.get_port()
    targets = app.view("targets")
    assert targets.handles, "the scene has a hand target to drag"
    name, gizmo = next(iter(targets.handles.items()))
    before = tuple(float(x) for x in gizmo.position)
    away = (before[0] + 0.05, before[1], before[2] + 0.05)
    stand = (REPO / "scenes" / "stand.toml").read_text().replace('name = "stand"', 'name = "vo"')
    content = stand.encode()
    kinds = ["TransformControlsUpdateMessage", "SceneNodeClickMessage", "ScenePointerMessage",
             "FileTransferStartUpload", "FileTransferPart", "FileTransferPartAck"]  # fmt: skip
    handlers = app.server.gui._websock_interface._incoming_handlers
    seen: list[str] = []
    spies = {k: (lambda client_id, message: seen.append(type(message).__name__)) for k in kinds}
    for kind, spy in spies.items():
        handlers.setdefault(getattr(_messages, kind), []).append(spy)
    resets, options = app.loop.snapshot().resets, tuple(app.gui.scene.options)
    upload_uuid = app.gui.upload._impl.uuid
    refused = [
        _msg("TransformControlsUpdateMessage", name=gizmo.name, wxyz=(1.0, 0.0, 0.0, 0.0),
             position=away, owner=""),
        _msg("SceneNodeClickMessage", name="/robot", instance_index=None,
             ray_origin=(1.0, 1.0, 1.0), ray_direction=(-1.0, -1.0, -1.0),
             screen_pos=(0.5, 0.5), modifier=None, owner=""),
        _msg("ScenePointerMessage", event_type="click", ray_origin=(1.0, 1.0, 1.0),
             ray_direction=(-1.0, -1.0, -1.0), screen_pos=((0.5, 0.5),), modifier=None),
        _msg("FileTransferStartUpload", source_component_uuid=upload_uuid,
             transfer_uuid="vo", filename="vo.toml", mime_type="", part_count=1,
             size_bytes=len(content)),
        _msg("FileTransferPart", source_component_uuid=upload_uuid, transfer_uuid="vo",
             part_index=0, content=content),
    ]  # fmt: skip
    sentinel = _msg("FileTransferPartAck", source_component_uuid=None, transfer_uuid="none",
                    transferred_bytes=0, total_bytes=0)  # fmt: skip

    async def view() -> None:
        async with _ws(port, token=VIEW_T) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA))
            for frame in refused:
                await ws.send(frame)
            await ws.send(sentinel)  # allowed: handled after the ones before it
            for _ in range(600):
                if "FileTransferPartAck" in seen:
                    break
                await asyncio.sleep(0.05)

    try:
        asyncio.run(view())
    finally:
        for kind, spy in spies.items():
            handlers[getattr(_messages, kind)].remove(spy)
    assert seen == ["FileTransferPartAck"], seen
    assert tuple(float(x) for x in gizmo.position) == pytest.approx(before)
    assert targets.handles.get(name) is gizmo
    assert not app.server.gui._current_file_upload_states
    assert app.loop.snapshot().resets == resets and tuple(app.gui.scene.options) == options
    assert "vo (uploaded)" not in app.gui.scene.options
