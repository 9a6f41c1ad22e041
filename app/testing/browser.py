"""Helpers for end-to-end tests of viser pages in headless Chromium (playwright, sync API).

Shared by the test suite (``tests/browser.py`` re-exports it) and the benchmarks in
``bench/``. Playwright, msgspec and websockets are imported only by the helpers that use them,
so importing this module needs neither the test extra nor a browser. Chromium is Debian's
``/usr/lib/chromium/chromium`` (CI installs it; a missing binary is an error, not a skip).
WebGL runs on SwiftShader, Chromium's CPU renderer.

Typical use::

    port = free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port)
    ...
    with chromium_page(f"http://127.0.0.1:{port}") as page:
        wait_for_canvas(page)
        png, stats = screenshot_nonblank(page)
"""

from __future__ import annotations

import io
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM = Path("/usr/lib/chromium/chromium")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    # WebGL without a GPU: SwiftShader (Chromium refuses the software fallback unless asked).
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free on ``host`` a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def listening_on(port: int) -> list[str]:
    """Local IPv4 addresses (dotted) with a socket listening on ``port``, from /proc/net/tcp.

    ``["127.0.0.1"]`` means loopback only; ``"0.0.0.0"`` would mean every interface.
    """
    found = []
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        fields = line.split()
        local, state = fields[1], fields[3]
        addr_hex, port_hex = local.split(":")
        if int(port_hex, 16) == port and state == "0A":  # 0A: TCP_LISTEN
            octets = bytes.fromhex(addr_hex)[::-1]  # little-endian on x86 / arm
            found.append(".".join(str(b) for b in octets))
    return found


def wait_for_http(url: str, timeout: float = 10.0) -> None:
    """Block until ``url`` answers an HTTP GET (the viser server is up)."""
    import urllib.request

    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=1.0):
                return
        except OSError:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{url} did not answer within {timeout} s") from None
            time.sleep(0.05)


@contextmanager
def chromium_page(url: str, width: int = 1280, height: int = 800) -> Iterator[object]:
    """A playwright ``Page`` in headless Chromium, opened at ``url``; closed on exit.

    Raises:
        RuntimeError: Chromium is not at :data:`CHROMIUM` (install Debian's ``chromium``;
            never ``playwright install``).
    """
    if not CHROMIUM.exists():
        raise RuntimeError(
            f"Chromium not found at {CHROMIUM}: install Debian's 'chromium' package "
            "(apt-get install chromium); the browser tests need it"
        )
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url, wait_until="domcontentloaded")
            yield page
        finally:
            browser.close()


# The middle of the 3D view, clear of viser's overlays (notifications top left, control panel
# top right, orientation gizmo bottom left): (x0, y0, x1, y1) as fractions of the viewport.
SCENE_BOX = (0.25, 0.2, 0.72, 1.0)


def wait_for_canvas(
    page: object,
    timeout: float = 20.0,
    *,
    box: tuple[float, float, float, float] = SCENE_BOX,
    min_std: float = 3.0,
) -> None:
    """Wait until the viser page has a sized WebGL canvas, the scene has been drawn (pixel
    standard deviation inside ``box`` at least ``min_std``, i.e. not the empty background) and
    the picture has settled.

    Drawing the first frame takes seconds in SwiftShader (shader compilation), far longer
    than the websocket connection, so "connected" is not enough.
    """
    # viser's page holds several canvases (some 0 x 0); wait for a sized one (the 3D view).
    page.wait_for_function(  # type: ignore[attr-defined]
        "() => [...document.querySelectorAll('canvas')].some(c => c.width > 0 && c.height > 0)",
        timeout=timeout * 1000,
    )
    wait_until_stable(page, lambda stats: stats.std >= min_std, box=box, timeout=timeout)


def hide_notifications(page: object) -> None:
    """Hide viser's toast notifications (e.g. "Software WebGL rendering detected") by CSS, so
    they stay out of screenshots."""
    page.add_style_tag(  # type: ignore[attr-defined]
        content=".mantine-Notifications-root { display: none !important; }"
    )


@dataclass(frozen=True)
class ImageStats:
    """Pixel statistics of a screenshot.

    Attributes:
        width / height: image size [px].
        distinct_colors: distinct RGB colours (8-bit).
        std: standard deviation of all RGB values (0..255).
        background: the most frequent colour (RGB, 8-bit).
        foreground_fraction: fraction of pixels differing from ``background`` by > 24 in any
            channel.
    """

    width: int
    height: int
    distinct_colors: int
    std: float
    background: tuple[int, int, int]
    foreground_fraction: float


def decode_png(png: bytes) -> np.ndarray:
    """PNG bytes -> H x W x 3 uint8 RGB array."""
    import matplotlib.image

    img = matplotlib.image.imread(io.BytesIO(png), format="png")
    if img.dtype != np.uint8:
        img = np.clip(np.rint(img * 255.0), 0, 255).astype(np.uint8)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return img[:, :, :3]


def image_stats(rgb: np.ndarray) -> ImageStats:
    """:class:`ImageStats` of an H x W x 3 uint8 image."""
    flat = rgb.reshape(-1, 3).astype(np.int64)
    codes = (flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2]
    values, counts = np.unique(codes, return_counts=True)
    mode = int(values[np.argmax(counts)])
    background = ((mode >> 16) & 255, (mode >> 8) & 255, mode & 255)
    fg = (np.abs(flat - np.array(background)) > 24).any(axis=1)
    return ImageStats(
        width=int(rgb.shape[1]),
        height=int(rgb.shape[0]),
        distinct_colors=int(len(values)),
        std=float(rgb.std()),
        background=background,
        foreground_fraction=float(fg.mean()),
    )


def screenshot(page: object) -> tuple[bytes, np.ndarray]:
    """A viewport screenshot: ``(png_bytes, H x W x 3 uint8)``."""
    png = page.screenshot(type="png")  # type: ignore[attr-defined]
    return png, decode_png(png)


def crop(rgb: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """The part of ``rgb`` inside ``box = (x0, y0, x1, y1)`` (fractions of width, height)."""
    h, w = rgb.shape[:2]
    x0, y0, x1, y1 = box
    return rgb[int(y0 * h) : int(y1 * h), int(x0 * w) : int(x1 * w)]


def wait_until_stable(
    page: object,
    ready: Callable[[ImageStats], bool] = lambda s: True,
    *,
    box: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 1.0),
    timeout: float = 20.0,
    interval: float = 0.2,
    tol: float = 1.0,
) -> tuple[bytes, np.ndarray]:
    """Screenshot until ``ready(stats of box)`` holds and two consecutive frames differ by at
    most ``tol`` (mean absolute difference, 0..255): the scene has arrived and stopped changing.

    Returns the last ``(png_bytes, rgb)`` (whole viewport). Raises TimeoutError.
    """
    deadline = time.monotonic() + timeout
    prev: np.ndarray | None = None
    while True:
        png, rgb = screenshot(page)
        stats = image_stats(crop(rgb, box))
        if ready(stats) and prev is not None and prev.shape == rgb.shape:
            if float(np.abs(rgb.astype(np.int16) - prev).mean()) <= tol:
                return png, rgb
        prev = rgb.astype(np.int16) if ready(stats) else None
        if time.monotonic() > deadline:
            raise TimeoutError(f"page did not settle within {timeout} s; last {stats}")
        time.sleep(interval)


def screenshot_nonblank(page: object, **kwargs: float) -> tuple[bytes, ImageStats]:
    """A settled screenshot that is not blank: ``(png_bytes, stats)``.

    Raises AssertionError if the image is a flat colour (fewer than 16 colours or std < 2).
    """
    png, rgb = wait_until_stable(page, **kwargs)
    stats = image_stats(rgb)
    assert stats.distinct_colors >= 16 and stats.std >= 2.0, f"blank screenshot: {stats}"
    return png, stats


def region_difference(
    a: np.ndarray, b: np.ndarray, box: tuple[float, float, float, float]
) -> float:
    """Fraction of pixels that differ (> 24 in any channel) between images ``a`` and ``b``
    inside ``box = (x0, y0, x1, y1)`` given as fractions of the width and height."""
    diff = np.abs(crop(a, box).astype(np.int16) - crop(b, box).astype(np.int16)) > 24
    return float(diff.any(axis=2).mean())


def wait_for_change(
    page: object,
    reference: np.ndarray,
    box: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 1.0),
    min_fraction: float = 0.01,
    *,
    timeout: float = 10.0,
) -> tuple[np.ndarray, float]:
    """Screenshot until the image differs from ``reference`` in at least ``min_fraction`` of
    ``box`` (see :func:`region_difference`), then until it settles.

    Returns ``(rgb, fraction)`` of the settled image. Raises TimeoutError.
    """
    deadline = time.monotonic() + timeout
    while True:
        _, rgb = screenshot(page)
        fraction = region_difference(reference, rgb, box)
        if fraction >= min_fraction:
            break
        if time.monotonic() > deadline:
            raise TimeoutError(f"image changed in only {fraction:.2%} of {box} in {timeout} s")
        time.sleep(0.1)
    _, rgb = wait_until_stable(page, timeout=max(1.0, deadline - time.monotonic()))
    return rgb, region_difference(reference, rgb, box)


# What a page sends first (a raw websocket client sends it too): the server then counts it as
# a client.
CAMERA_MESSAGE = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (1.0, 1.0, 1.0),
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 600,
    "image_width": 800,
    "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}


class RawBrowser:
    """A page's websocket as a browser opens it (its origin, viser's subprotocol, its cookie),
    its frames read and dropped by a thread (a page that reads nothing would stall the
    server's queue)."""

    def __init__(self, app: Any, browser_id: str | None) -> None:
        import msgspec
        import viser
        from websockets.sync.client import connect

        port = app.server.get_port()
        headers = {"Origin": f"http://127.0.0.1:{port}"}
        if browser_id is not None:
            headers["Cookie"] = f"wbmc_browser_{port}={browser_id}"
        before = set(app.server.get_clients())
        self.ws = connect(
            f"ws://127.0.0.1:{port}",
            additional_headers=headers,
            subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None,
        )
        self._encode = msgspec.msgpack.encode
        self.frames = 0
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.send(CAMERA_MESSAGE)  # what a page sends first
        deadline = time.monotonic() + 60.0
        while not (new := set(app.server.get_clients()) - before):
            if time.monotonic() > deadline:
                raise TimeoutError("the raw browser's client did not connect in 60 s")
            time.sleep(0.02)
        self.client_id = min(new)

    def _read(self) -> None:
        try:
            while True:
                self.ws.recv()
                self.frames += 1
        except Exception:
            return

    def send(self, message: dict) -> None:
        self.ws.send(self._encode(message))

    def set(self, handle: Any, value: Any) -> None:
        """The browser moves a control (a button: ``True`` is a click)."""
        from wbmc.app.viser_internals import handle_uuid  # (viser's private names live there)

        self.send(
            {"type": "GuiUpdateMessage", "uuid": handle_uuid(handle), "updates": {"value": value}}
        )

    def close(self) -> None:
        self.ws.close()
