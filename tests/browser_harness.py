"""A real headless Chromium (Debian's ``chromium``) driven by Playwright, network blocked.

Playwright drives the system browser (``executable_path``; Playwright's own browser
builds are never downloaded).  Every request that is not ``file:``, ``data:``,
``about:`` or to the loopback is aborted and recorded, so a test can assert that a page
tried none.  The console's messages, the page's uncaught errors and a PNG screenshot
are collected per visit; :func:`png_pixels` decodes the PNG (Pillow) so that a test
can see that something was drawn.

Where Chromium or Playwright is missing the browser tests skip, except under
``CI=true``, where they fail: CI installs Chromium (``.ci/run``).
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from urllib.parse import urlsplit

import numpy as np
import pytest

#: Launch flags: root needs --no-sandbox; the rest keep the browser from calling home.
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 1280, "height": 900}
_LOCAL_HOSTS = {"127.0.0.1", "localhost", "::1", "[::1]"}


def chromium_path() -> str:
    """The system Chromium; skips the test (fails it under ``CI=true``) when it or
    Playwright is missing."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    missing = None if path else "chromium is not installed (apt-get install -y chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing = missing or "the playwright package is not installed (pip install -e .[test])"
    if missing:
        if os.environ.get("CI") == "true":
            pytest.fail(f"browser tests need {missing}")
        pytest.skip(missing)
    return path


def is_local(url: str) -> bool:
    """Whether a request to ``url`` stays on this machine."""
    parts = urlsplit(url)
    if parts.scheme in ("file", "data", "about", "blob"):
        return True
    return parts.scheme in ("http", "https", "ws", "wss") and parts.hostname in _LOCAL_HOSTS


@dataclass
class Visit:
    """What loading one page gave."""

    url: str
    screenshot: bytes
    console: list[tuple[str, str]] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    blocked: list[str] = field(default_factory=list)
    requested: list[str] = field(default_factory=list)
    text: str = ""  # the body's text content (sections off screen are not laid out, so not innerText)

    @property
    def console_errors(self) -> list[str]:
        return [text for kind, text in self.console if kind == "error"]


class Browser:
    """One Chromium with a fresh profile; ``visit(url)`` loads a page in a new tab."""

    def __init__(self) -> None:
        from playwright.sync_api import sync_playwright

        self._profile = tempfile.mkdtemp(prefix="usd-xform-chromium-")
        self._playwright = sync_playwright().start()
        self.context = self._playwright.chromium.launch_persistent_context(
            self._profile, executable_path=chromium_path(), headless=True, args=FLAGS, viewport=VIEWPORT,
            service_workers="block",
        )

    def visit(self, url: str, wait_for: str | None = None, full_page: bool = False) -> Visit:
        page = self.context.new_page()
        visit = Visit(url=url, screenshot=b"")

        def route(r) -> None:
            visit.requested.append(r.request.url)
            if is_local(r.request.url):
                r.continue_()
            else:
                visit.blocked.append(r.request.url)
                r.abort("blockedbyclient")

        page.route("**/*", route)
        page.on("console", lambda message: visit.console.append((message.type, message.text)))
        page.on("pageerror", lambda error: visit.page_errors.append(str(error)))
        try:
            page.goto(url, wait_until="load")
            if wait_for:
                page.wait_for_selector(wait_for, timeout=30_000)
            page.wait_for_load_state("networkidle")
            visit.screenshot = page.screenshot(full_page=full_page)
            visit.text = page.text_content("body") or ""
        finally:
            page.close()
        return visit

    def close(self) -> None:
        self.context.close()
        self._playwright.stop()
        shutil.rmtree(self._profile, ignore_errors=True)


def png_pixels(data: bytes) -> np.ndarray:
    """A PNG screenshot as an (H, W, 3) uint8 RGB array."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as image:
        assert image.format == "PNG"
        return np.asarray(image.convert("RGB"))


def ink(pixels: np.ndarray) -> tuple[float, int]:
    """(fraction of pixels that are not near-white, number of distinct colours)."""
    rgb = pixels[..., :3].reshape(-1, 3)
    inked = float((rgb.min(axis=1) < 235).mean())
    colours = len(np.unique(rgb[:: max(1, len(rgb) // 200_000)], axis=0))
    return inked, colours
