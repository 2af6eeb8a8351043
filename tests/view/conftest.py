"""Fixtures of the viewer's tests: a server on a free port, headless Chromium through Playwright.

Chromium is Debian's (/usr/bin/chromium; CI installs it); Playwright only drives it (its own
browser downloads are never used). The browser tests skip, saying why, where either is missing.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]


class LiveServer:
    """The viewer's app served by uvicorn on a thread of this process, on a free port."""

    def __init__(self, defaults: dict, **options) -> None:
        from swarmcomm.view.server import bind, create_app, make_server

        self.app = create_app(defaults, **options)
        self.runner = self.app.state.runner
        self.token = self.app.state.token  # what the page sends with every /api/ request
        self.sock = bind("127.0.0.1", 0)
        self.port = self.sock.getsockname()[1]
        self.url = f"http://127.0.0.1:{self.port}/"
        self.server = make_server(self.app)  # the limits `swarmcomm view` serves with
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]},
                                       daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the viewer's server did not start")
            time.sleep(0.02)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)
        self.sock.close()


@pytest.fixture(scope="module")
def live_server():
    pytest.importorskip("starlette", reason="the viewer needs starlette (pip install .[view])")
    pytest.importorskip("uvicorn", reason="the viewer needs uvicorn (pip install .[view])")
    server = LiveServer({"task": "flock", "model": "visual", "N": 60, "steps": 80, "seed": 3})
    yield server
    server.stop()


@pytest.fixture(scope="module")
def browser():
    if not (CHROMIUM.exists() and os.access(CHROMIUM, os.X_OK)):
        pytest.skip("headless browser tests need Debian's Chromium at /usr/bin/chromium "
                    "(apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api",
                                   reason="the browser tests need playwright (pip install .[test])")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True,
                               args=CHROMIUM_ARGS)
        yield b
        b.close()


def open_viewer(browser, **context):
    """A new browser context (``context``: its options, e.g. ``offline=True``) and a page in
    it; the page's errors and console errors are collected in ``page.errors``."""
    ctx = browser.new_context(viewport={"width": 1200, "height": 800}, **context)
    page = ctx.new_page()
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    page.on("console", lambda m: page.errors.append(m.text) if m.type == "error" else None)
    return ctx, page
