"""The scene upload: refused as soon as it passes 64 KiB (raw websocket clients in
another process, the server's memory measured), naming only the models the server offers,
a bounded list of uploads under safe names, and the command line's own scene file.

Counts and memory, never wall-clock time (deadlines only to give up)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import psutil
import pytest
from browser import free_port, wait_for_http
from helpers import wait_until
from wbmc.app.playground.commands import Commands, Notices, SceneList
from wbmc.app.playground.uploads import (
    MAX_UPLOADED_SCENES,
    UPLOAD_MAX_BYTES,
    UploadGuardError,
    guard_uploads,
    safe_name,
)

from wbmc.scene import SCENES_DIR

REPO = Path(__file__).resolve().parent.parent
STAND = (REPO / "scenes" / "stand.toml").read_text()
ONE_LINK = (REPO / "scenes" / "one_link.toml").read_text()
MB = 1024 * 1024

# A raw viser client in its own process (so the server's memory is the test process's alone):
# argv: port, upload button uuid, a JSON list of uploads [file name, declared size, part count,
# part size in bytes, text content or null]. It says it is a page (a camera message), sends
# every upload's start and parts, says "sent", and stays connected until a line on its stdin
# (the test's condition met), then closes cleanly.
CLIENT = r"""
import asyncio, json, sys
import msgspec, viser, websockets

port, uuid, uploads = int(sys.argv[1]), sys.argv[2], json.loads(sys.argv[3])
camera = {"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0),
          "position": (1.0, 1.0, 1.0), "fov": 1.0, "near": 0.01, "far": 100.0,
          "image_height": 600, "image_width": 800, "look_at": (0.0, 0.0, 0.0),
          "up_direction": (0.0, 0.0, 1.0)}

async def main():
    async with websockets.connect(f"ws://127.0.0.1:{port}", max_size=None,
                                  subprotocols=[f"viser-v{viser.__version__}"]) as ws:
        await ws.send(msgspec.msgpack.encode(camera))
        for i, (name, size, parts, part_bytes, text) in enumerate(uploads):
            transfer = f"t{i}"
            await ws.send(msgspec.msgpack.encode({
                "type": "FileTransferStartUpload", "source_component_uuid": uuid,
                "transfer_uuid": transfer, "filename": name, "mime_type": "",
                "part_count": parts, "size_bytes": size}))
            content = text.encode() if text is not None else b"#" * part_bytes
            for k in range(parts):
                chunk = content if text is None else content[k * part_bytes:(k + 1) * part_bytes]
                await ws.send(msgspec.msgpack.encode({
                    "type": "FileTransferPart", "source_component_uuid": uuid,
                    "transfer_uuid": transfer, "part_index": k, "content": chunk}))
        print("sent", flush=True)
        await asyncio.get_running_loop().run_in_executor(None, sys.stdin.readline)

asyncio.run(main())
"""


def upload(
    app: Any, uploads: list[tuple[str, int, int, int, str | None]], until: Any, what: str = ""
) -> None:
    """``uploads`` from a raw client in its own process, connected until ``until()`` holds
    (asserted, within 60 s of the last part sent)."""
    uuid = app.gui.upload._impl.uuid
    args = [str(app.server.get_port()), uuid, json.dumps(uploads)]
    client = subprocess.Popen(
        [sys.executable, "-c", CLIENT, *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert client.stdout is not None and client.stdin is not None
        assert client.stdout.readline() == "sent\n"
        assert wait_until(until, 60.0), what or uploads[0][0]
        client.stdin.write("done\n")
        client.stdin.flush()
        assert client.wait(timeout=60) == 0
    finally:
        if client.poll() is None:
            client.kill()
            client.wait(timeout=30)


class ViserHeld:
    """The bytes viser holds for uploads in flight, looked at after each part is handled (a
    handler of the test's own, after viser's): :attr:`peak`, the most at any part."""

    def __init__(self, app: Any) -> None:
        from viser import _messages

        self.gui = app.server.gui
        self.handlers = self.gui._websock_interface._incoming_handlers[_messages.FileTransferPart]
        self.peak = 0
        self.parts = 0

    def _look(self, client_id: Any, message: Any) -> None:
        self.parts += 1
        held = sum(
            len(c) for st in list(self.gui._current_file_upload_states.values())
            for c in list(st["parts"].values())
        )  # fmt: skip
        self.peak = max(self.peak, held)

    def __enter__(self) -> ViserHeld:
        self.handlers.append(self._look)
        return self

    def __exit__(self, *exc: object) -> None:
        self.handlers.remove(self._look)


class PeakRss:
    """This process's resident memory [bytes]: sampled every 5 ms while inside."""

    def __enter__(self) -> PeakRss:
        self._proc = psutil.Process()
        self.before = self.peak = self._proc.memory_info().rss
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def _sample(self) -> None:
        while not self._stop.wait(0.005):
            self.peak = max(self.peak, self._proc.memory_info().rss)

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self.after = self._proc.memory_info().rss

    @property
    def grew_mb(self) -> float:
        return (max(self.peak, self.after) - self.before) / MB


def refused_since(app: Any, n: int) -> list[str]:
    return [x for x in list(app.notices)[n:] if x.startswith("Scene file refused")]


# ------------------------------------------------------------------ refused as it arrives
def test_the_guard_fits_this_viser() -> None:
    """The guard finds viser's upload handlers (a viser release that renames them fails
    here, loudly), and refuses to guard what it does not know."""
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        guard_uploads(server, lambda name, what: None)
        handlers = server.gui._websock_interface._incoming_handlers
        from viser import _messages

        for cls in (_messages.FileTransferStartUpload, _messages.FileTransferPart):
            assert [h.__name__ for h in handlers[cls]] == [
                "on_start" if cls is _messages.FileTransferStartUpload else "on_part"
            ]
        with pytest.raises(UploadGuardError, match="registers no"):
            guard_uploads(server, lambda name, what: None)  # the originals are gone now
    finally:
        server.stop()
    fake = type("Server", (), {"gui": object()})()
    with pytest.raises(UploadGuardError, match="_current_file_upload_states"):
        guard_uploads(fake, lambda name, what: None)


@pytest.mark.parametrize(
    ("declared", "what"),
    [(40 * MB, "declares 40 MB"), (1000, "declares 1000 bytes and sends 40 MB")],
)
def test_a_40_mb_upload_is_refused_as_it_arrives(app: Any, declared: int, what: str) -> None:
    """40 MB in 1 MB parts (declared honestly, or as 1000 bytes): the server never buffers it;
    one notice names the limit; no transfer is left in viser's buffers."""
    n = len(app.notices)
    resets = app.loop.snapshot().resets
    with PeakRss() as rss, ViserHeld(app) as held:
        upload(app, [("big.toml", declared, 40, MB, None)], lambda: refused_since(app, n), what)
    # counted, not timed: viser holds no byte of it at any part (40 MB before; 80 with the
    # join); the RSS bound is far above what an idle playground grows meanwhile
    assert held.parts >= 1 and held.peak == 0, (what, held.parts, held.peak)
    assert rss.grew_mb < 60.0, (what, rss.grew_mb)
    (notice,) = refused_since(app, n)
    assert "'big.toml'" in notice
    # declared: refused at the start; else at the first part (1 MB already past the limit)
    got = declared if declared > UPLOAD_MAX_BYTES else MB
    assert f"{got} bytes; a scene file must be at most 65536 bytes (64 KiB)" in notice
    print(f"{what}: RSS {rss.before / MB:.0f} MB -> peak {rss.peak / MB:.0f}, after "
          f"{rss.after / MB:.0f} MB")  # fmt: skip
    assert wait_until(lambda: not app.server.gui._current_file_upload_states, 10.0)
    assert app.loop.snapshot().resets == resets  # the running scene went on


def test_an_upload_under_the_limit_runs_under_a_safe_marked_name(app: Any) -> None:
    """Through the guard, a real upload in two parts: it runs; its name ``stand\\u200b/x``
    shows in the safe characters with the uploaded mark (dropdown and status line)."""
    text = STAND.replace('name = "stand"', 'name = "stand\\u200b/x\\nY"')
    size = len(text.encode())
    resets = app.loop.snapshot().resets
    upload(
        app, [("odd\u200b/name.toml", size, 2, size // 2 + 1, text)],
        lambda: app.loop.snapshot().resets > resets,
    )  # fmt: skip
    label = "stand__x_Y (uploaded)"
    assert wait_until(lambda: app.gui.scene.value == label, 30.0)
    assert label in app.gui.scene.options and "stand" in app.gui.scene.options
    assert wait_until(lambda: r"stand\_\_x\_Y \(uploaded\)" in app.gui.status.content, 30.0)
    for shown in (*app.gui.scene.options, app.gui.status.content):
        assert "\u200b" not in shown and "/" not in shown and "\n" not in shown.split("  \n")[0]
    client = type("Client", (), {"files": []})()
    client.send_file_download = lambda name, content, save_immediately: client.files.append(name)
    app.commands.save_scene(client)
    assert wait_until(lambda: client.files, 30.0)
    assert client.files == ["stand__x_Y_saved.toml"]
    assert app.load_scene("stand")


# ------------------------------------------------------------------ the models a client may name
def _refusal(app: Any, text: str) -> str:
    n = len(app.notices)
    assert not app.commands.load_scene_file("s.toml", text.encode())
    (notice,) = refused_since(app, n)
    return notice


def test_an_uploaded_scene_names_only_the_models_the_server_offers(app: Any, tmp_path) -> None:
    """A copy of one_link.xml outside the repository, a system file, a path out of assets/:
    each refused with the same words, listing the offered models by their repository names,
    never a server path nor whether the path exists; MuJoCo opens none of them."""
    copy = tmp_path / "one_link.xml"
    shutil.copy(REPO / "assets" / "one_link" / "one_link.xml", copy)
    running = app.scene_path
    shown = {}
    for model in (str(copy), str(tmp_path / "absent.xml"), "/etc/passwd", "../../etc/shadow",
                  "assets/../scenes/stand.toml", str(REPO / "scenes" / "stand.toml")):  # fmt: skip
        notice = _refusal(app, ONE_LINK.replace("assets/one_link/one_link.xml", model))
        shown[model] = re.sub(r"model: .* is not one", "model: <the client's> is not one", notice)
        assert str(tmp_path) not in shown[model] and str(REPO) not in notice
        assert "is not one of the models this server offers" in notice
        assert "assets/one_link/one_link.xml, assets/quadruped/quadruped.xml" in notice
    assert len(set(shown.values())) == 1, shown  # the same words whatever the path
    assert app.scene_path == running
    ok = ONE_LINK.replace('name = "one_link"', 'name = "mine"')
    assert app.commands.load_scene_file("mine.toml", ok.encode())  # an offered model runs
    assert wait_until(lambda: app.gui.scene.value == "mine (uploaded)", 60.0)
    assert app.load_scene("stand")


def _model_dir(tmp_path: Path, include: str) -> Path:
    """A --model-dir with one_link.xml changed to include ``include`` (or asset lines)."""
    folder = tmp_path / "models"
    folder.mkdir()
    xml = (REPO / "assets" / "one_link" / "one_link.xml").read_text()
    (folder / "arm.xml").write_text(xml.replace("<worldbody>", include + "\n  <worldbody>", 1))
    return folder


@pytest.mark.parametrize(
    ("lines", "words"),
    [
        ('<include file="/etc/shadow"/>', "<include file>"),
        ('<include file="../../../../../etc/passwd"/>', "<include file>"),
        ('<compiler meshdir="/etc"/>', "<compiler meshdir>"),
        ('<compiler texturedir="../.."/>', "<compiler texturedir>"),
        ('<asset><mesh name="m" file="../../../../etc/hostname"/></asset>', "<mesh.file>"),
        ('<asset><texture name="t" type="cube" fileleft="/etc/hostname"/></asset>',
         "<texture.fileleft>"),
    ],
)  # fmt: skip
def test_a_model_reaching_out_of_the_folders_is_never_opened(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, lines: str, words: str
) -> None:
    """An offered model (a --model-dir's) whose include, compiler folder or asset file leaves
    the folders: refused on its XML text, before MuJoCo or pinocchio opens anything."""
    import mujoco
    import pinocchio

    from wbmc.scene.schema import default_model_info

    default_model_info()  # the server's own COMAN, loaded when it starts
    opened: list[str] = []  # by this thread (the module's playground may load in its own)
    me = threading.get_ident()

    def record(path: Any, *args: Any, **kwargs: Any) -> None:
        if threading.get_ident() == me:
            opened.append(str(path))

    for mod, name in ((mujoco.MjModel, "from_xml_path"), (pinocchio, "buildModelFromMJCF")):
        monkeypatch.setattr(mod, name, record)
    commands = Commands(_FakeLoop(), Notices(), SCENES_DIR / "stand.toml", SCENES_DIR,
                        (_model_dir(tmp_path, lines),))  # fmt: skip
    scene = ONE_LINK.replace("assets/one_link/one_link.xml", "arm.xml")
    assert not commands.load_scene_file("s.toml", scene.encode())
    notice = list(commands.notices)[-1]
    assert words in notice and str(tmp_path) not in notice and "/etc" not in notice
    assert opened == []


def test_a_model_dir_offers_its_models_by_their_names_there(tmp_path: Path) -> None:
    """``--model-dir DIR``: DIR's models may be named as ``<path in DIR>``, and are listed so;
    one with a DOCTYPE (entities) is refused on its text."""
    folder = _model_dir(tmp_path, "")
    (folder / "bomb.xml").write_text('<?xml version="1.0"?><!DOCTYPE m [<!ENTITY a "aaaa">]>'
                                     "<mujoco>&a;</mujoco>")  # fmt: skip
    commands = Commands(_FakeLoop(), Notices(), SCENES_DIR / "stand.toml", SCENES_DIR, (folder,))
    scene = ONE_LINK.replace("assets/one_link/one_link.xml", "arm.xml")
    assert commands.load_scene_file("s.toml", scene.encode())
    assert commands.scene_name == "one_link (uploaded)"
    assert not commands.load_scene_file("s.toml", scene.replace("arm.xml", "bomb.xml").encode())
    assert "DOCTYPE" in list(commands.notices)[-1]
    assert not commands.load_scene_file("s.toml", scene.replace("arm.xml", "nope.xml").encode())
    notice = list(commands.notices)[-1]
    assert "arm.xml, assets/coman/coman.xml" in notice and str(tmp_path) not in notice


class _FakeLoop:
    """A loop that takes simulations and forgets them (Commands without a running app)."""

    def replace_simulation(self, sim: Any) -> None:
        self.sim = sim


# ------------------------------------------------------------------ a bounded list, safe names
def test_uploads_are_bounded_oldest_dropped(app: Any) -> None:
    for i in range(MAX_UPLOADED_SCENES + 5):
        text = STAND.replace('name = "stand"', f'name = "up{i:02d}"')
        assert app.commands.load_scene_file(f"{i}.toml", text.encode())
    names = app.commands.scene_names()
    uploaded = [n for n in names if n.endswith(" (uploaded)")]
    assert len(uploaded) <= MAX_UPLOADED_SCENES
    assert f"up{MAX_UPLOADED_SCENES + 4:02d} (uploaded)" in uploaded
    assert "up00 (uploaded)" not in uploaded and "up04 (uploaded)" not in uploaded
    assert wait_until(lambda: tuple(app.gui.scene.options) == tuple(names), 30.0)
    assert app.load_scene("stand")


def test_scene_list_keeps_the_running_upload() -> None:
    start = SCENES_DIR / "stand.toml"
    scenes = SceneList(SCENES_DIR, start, max_uploaded=2)
    scenes.current = scenes.add_upload("a", object())  # type: ignore[arg-type]
    scenes.add_upload("b", object())  # type: ignore[arg-type]
    scenes.add_upload("c", object())  # type: ignore[arg-type]
    assert list(scenes.uploaded) == ["a (uploaded)", "c (uploaded)"]  # b went, a runs


@pytest.mark.parametrize(
    ("raw", "safe"),
    [("stand\u200b", "stand_"), ("a/b", "a_b"), ("x\ny", "x_y"), ("../up", "_up"),
     ("", "scene"), ("é" * 50, "_" * 40), ("ok-1.2_x", "ok-1.2_x")],
)  # fmt: skip
def test_safe_names(raw: str, safe: str) -> None:
    assert safe_name(raw) == safe


# ------------------------------------------------------------------ the command line's own file
def test_the_command_lines_scene_file_outside_scenes_runs(tmp_path: Path) -> None:
    """``--scene FILE`` outside scenes/ (even one named like a scene there): the playground
    starts with it in the dropdown, and it can be chosen again after another scene."""
    from wbmc.app.playground import Playground, PlaygroundConfig

    mine = tmp_path / "stand.toml"
    mine.write_text(STAND.replace('name = "stand"', 'name = "mine"'))
    app = Playground(PlaygroundConfig(port=free_port(), rerun="off", scene=str(mine)))
    app.start()
    try:
        wait_for_http(app.url)
        own = "stand (stand.toml)"
        assert app.gui.scene.value == own and own in app.gui.scene.options
        assert "stand" in app.gui.scene.options  # the folder's stand too
        assert app.load_scene("stand")
        assert wait_until(lambda: app.gui.scene.value == "stand", 30.0)
        assert app.load_scene(own) and app.scene_path == mine
        assert wait_until(lambda: app.gui.scene.value == own, 30.0)
    finally:
        app.stop()


# ------------------------------------------------------------------ the guard's limits, edges
class _Guarded:
    """A bare viser server with an upload button behind :func:`guard_uploads` (its default
    limit), its handlers called directly: what each client's start and parts leave in viser's
    buffers, and the refusals (file name, what)."""

    def __init__(self) -> None:
        import viser
        from viser import _messages

        self.m = _messages
        self.server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
        self.uuid = self.server.gui.add_upload_button("Upload")._impl.uuid
        self.refused: list[tuple[str, str]] = []
        guard_uploads(self.server, lambda name, what: self.refused.append((name, what)))
        self.handlers = self.server.gui._websock_interface._incoming_handlers
        self.states = self.server.gui._current_file_upload_states

    def _handle(self, client: int, message: Any) -> None:
        for handler in self.handlers[type(message)]:
            handler(client, message)

    def start(self, client: int, transfer: str, size: int, parts: int) -> None:
        self._handle(client, self.m.FileTransferStartUpload(
            source_component_uuid=self.uuid, transfer_uuid=transfer, filename=f"{transfer}.toml",
            mime_type="", part_count=parts, size_bytes=size))  # fmt: skip

    def part(self, client: int, transfer: str, index: int, nbytes: int) -> None:
        self._handle(client, self.m.FileTransferPart(
            source_component_uuid=self.uuid, transfer_uuid=transfer, part_index=index,
            content=b"#" * nbytes))  # fmt: skip


@pytest.fixture
def guarded_server() -> Any:
    g = _Guarded()
    try:
        yield g
    finally:
        g.server.stop()


def test_a_client_past_its_transfers_in_flight_is_refused(guarded_server: Any) -> None:
    """A client with 2 uploads in flight is refused a third (nothing kept for it); another
    client is not; a finished upload frees its place. (The per-client limit is a count of
    transfers in flight; there is no limit on a client's bytes over time.)"""
    g = guarded_server
    g.start(1, "a", 100, 2)
    g.start(1, "b", 100, 2)
    assert set(g.states) == {"a", "b"} and g.refused == []
    g.start(1, "c", 100, 2)
    assert "c" not in g.states and len(g.refused) == 1
    assert "too many uploads at once" in g.refused[0][1]
    g.part(1, "c", 0, 50)  # its parts are dropped: nothing kept
    assert "c" not in g.states
    g.start(2, "d", 100, 2)  # another client's own two
    assert "d" in g.states
    g.part(1, "a", 0, 50)
    g.part(1, "a", 1, 50)  # "a" complete: its place is free again
    assert "a" not in g.states
    g.start(1, "e", 100, 2)
    assert "e" in g.states and len(g.refused) == 1


def test_an_upload_sending_more_than_it_declared_is_refused_at_that_part(
    guarded_server: Any,
) -> None:
    """Declares 1000 bytes in 3 parts, sends 400 each: the first two are kept, the third
    (1200 bytes, past what it declared though under 64 KiB) drops the transfer, buffer
    released, one refusal naming the declared size."""
    g = guarded_server
    g.start(1, "liar", 1000, 3)
    g.part(1, "liar", 0, 400)
    g.part(1, "liar", 1, 400)
    assert "liar" in g.states and g.refused == []
    assert sum(len(c) for c in g.states["liar"]["parts"].values()) == 800
    g.part(1, "liar", 2, 400)
    assert "liar" not in g.states
    assert g.refused == [("liar.toml", "more bytes than the 1000 it declared")]


def test_the_limit_is_64_kib_exactly(guarded_server: Any) -> None:
    """65536 bytes (declared and sent, in two parts) are taken; 65537 declared are refused at
    the start, and 65536 declared with 65537 sent at the part past them."""
    g = guarded_server
    assert UPLOAD_MAX_BYTES == 65536
    g.start(1, "edge", 65536, 2)
    assert "edge" in g.states
    g.part(1, "edge", 0, 32768)
    g.part(1, "edge", 1, 32768)
    assert g.refused == [] and "edge" not in g.states  # complete, taken whole
    g.start(1, "over", 65537, 2)
    assert "over" not in g.states and len(g.refused) == 1
    assert "65537 bytes; a scene file must be at most 65536 bytes (64 KiB)" in g.refused[0][1]
    g.refused.clear()
    g.start(2, "sly", 65536, 2)  # another client: no refusal notice held back for it
    g.part(2, "sly", 0, 32768)
    assert "sly" in g.states
    g.part(2, "sly", 1, 32769)
    assert "sly" not in g.states and len(g.refused) == 1
