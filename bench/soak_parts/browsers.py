"""The browsers: pages of the playground in one headless Chromium, open for the whole run."""

from __future__ import annotations

import threading
import time
import traceback
from collections import Counter
from typing import Any

from wbmc.app.testing.browser import (
    CHROMIUM,
    CHROMIUM_ARGS,
    crop,
    decode_png,
    image_stats,
    wait_for_canvas,
)

from .settings import SAMPLE_PERIOD_S


class Browsers(threading.Thread):
    """``n`` pages of the playground in one headless Chromium, open for the whole run.

    Counts page errors (uncaught JS exceptions), console errors, crashes, and the animation
    frame rate of the first page (a ``requestAnimationFrame`` counter).
    """

    def __init__(self, url: str, n: int, stop: threading.Event) -> None:
        super().__init__(name="soak-browser", daemon=True)
        self.url, self.n, self.stop_event = url, n, stop
        self.ready = threading.Event()
        self.error: str | None = None
        self.lock = threading.Lock()
        self.page_errors: list[str] = []
        self.console_errors: Counter[str] = Counter()
        self.crashes = 0
        self.fps: float | None = None
        self.final: list[dict[str, Any]] = []
        self.drawn_after_s: float | None = None

    def _on_console(self, msg: Any) -> None:
        if msg.type == "error":
            with self.lock:
                self.console_errors[str(msg.text)[:120]] += 1

    def _on_page_error(self, err: Any) -> None:
        with self.lock:
            self.page_errors.append(str(err)[:500])

    def _on_crash(self, _page: Any) -> None:
        with self.lock:
            self.crashes += 1

    def run(self) -> None:
        try:
            self._run()
        except Exception as exc:
            self.error = f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"
            print(f"[soak] browser thread failed: {type(exc).__name__}: {exc}", flush=True)
        finally:
            self.ready.set()

    def _run(self) -> None:
        if not CHROMIUM.exists():
            raise RuntimeError(f"Chromium not found at {CHROMIUM}")
        from playwright.sync_api import sync_playwright

        t0 = time.perf_counter()
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=list(CHROMIUM_ARGS))
            try:
                pages = []
                for _ in range(self.n):
                    page = browser.new_context(viewport={"width": 1280, "height": 800}).new_page()
                    page.on("console", self._on_console)
                    page.on("pageerror", self._on_page_error)
                    page.on("crash", self._on_crash)
                    page.goto(self.url, wait_until="domcontentloaded")
                    pages.append(page)
                for page in pages:
                    wait_for_canvas(page, timeout=120.0)
                    page.evaluate(
                        "() => { window.__soakFrames = 0; const f = () => "
                        "{ window.__soakFrames++; requestAnimationFrame(f); }; "
                        "requestAnimationFrame(f); }"
                    )
                self.drawn_after_s = time.perf_counter() - t0
                self.ready.set()
                last_t, last_frames = time.perf_counter(), 0
                while not self.stop_event.is_set():
                    pages[0].wait_for_timeout(1000)  # lets playwright deliver page events
                    now = time.perf_counter()
                    if now - last_t >= SAMPLE_PERIOD_S:
                        frames = int(pages[0].evaluate("() => window.__soakFrames"))
                        self.fps = (frames - last_frames) / (now - last_t)
                        last_t, last_frames = now, frames
                for page in pages:
                    png = page.screenshot(type="png")
                    stats = image_stats(crop(decode_png(png), (0.25, 0.2, 0.72, 1.0)))
                    self.final.append(
                        {
                            "std": round(stats.std, 2),
                            "distinct_colors": stats.distinct_colors,
                            "nonblank": stats.std >= 3.0 and stats.distinct_colors >= 16,
                        }
                    )
            finally:
                browser.close()
