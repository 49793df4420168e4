"""A page opened from disk in headless Chromium (Debian's package, driven by Playwright),
with everything it logged and asked the network for.

`ROBLINE_CHROMIUM` names another Chromium binary; without one and without
/usr/bin/chromium the tests fail, saying what to install (.ci/run installs it).
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pytest
from playwright.sync_api import Page, sync_playwright

#: how the browser starts: no GPU (SwiftShader's WebGL), no sandbox (root in CI), and none
#: of Chromium's own background connections
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
]
VIEWPORT = {"width": 1280, "height": 800}


def chromium() -> str:
    path = os.environ.get("ROBLINE_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(path).exists():
        pytest.fail(
            "no Chromium: install Debian's package `chromium` (.ci/run does) or set "
            "ROBLINE_CHROMIUM to a Chromium binary"
        )
    return path


@dataclass
class Opened:
    """The page, and what it logged (console errors, uncaught exceptions) and requested."""

    page: Page
    errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)

    def screenshot(self) -> np.ndarray:
        """The viewport as a BGR image (decoded by OpenCV)."""
        png = self.page.screenshot()
        img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
        assert img is not None, "the screenshot is not a PNG"
        return img


def wait_until(page: Page, expression: str, timeout: float) -> None:
    """Poll `expression` in the page until it is true, for at most `timeout` [s] (from here:
    the page's Content-Security-Policy forbids the eval of Playwright's own waiting)."""
    deadline = time.monotonic() + timeout
    while not page.evaluate(expression):
        assert time.monotonic() < deadline, f"the page never had {expression}"
        page.wait_for_timeout(100)


@contextmanager
def opened(path: Path) -> Iterator[Opened]:
    """`path` opened from disk (file://), once the page says it is ready."""
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium(), args=FLAGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)  # type: ignore[arg-type]
            out = Opened(page)
            page.on("console", lambda m: out.errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: out.errors.append(f"uncaught: {e}"))
            page.on("request", lambda r: out.requests.append(r.url))
            page.goto(path.resolve().as_uri())
            wait_until(page, "Boolean(window.roblineView && window.roblineView.ready)", 60.0)
            yield out
        finally:
            browser.close()
