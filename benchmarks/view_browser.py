"""Drive ``camplace view`` in headless Chromium (Debian's, with Playwright's own driver).

The app of a :class:`~camplace.app.session.ViewSession` served on 127.0.0.1 in a thread
(:func:`served`), a fresh browser profile (:func:`browser_page`), and the page loaded
until its 3-D scene is drawn (:func:`load`).  Used by ``benchmarks/bench_view.py
--browser`` (the round trip it times) and ``tests/test_view_browser.py``.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
from contextlib import contextmanager

#: Headless Chromium without its background traffic (this network is closed), software
#: WebGL for the 3-D scene, and a fresh profile every time.
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-default-apps",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)


def chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


@contextmanager
def served(session):
    """The app of ``session`` on a free port of 127.0.0.1, in a thread; yields the URL."""
    from werkzeug.serving import make_server

    from camplace.app import build_app

    app = build_app(session)
    server = make_server("127.0.0.1", 0, app.server, threaded=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.port}/"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(10)


@contextmanager
def browser_page(executable: str, width: int = 1500, height: int = 900):
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="camplace-chromium-")
    try:
        with sync_playwright() as p:
            context = p.chromium.launch_persistent_context(
                profile,
                executable_path=executable,
                headless=True,
                args=list(CHROMIUM_FLAGS),
                viewport={"width": width, "height": height},
            )
            try:
                page = context.new_page()
                yield page
            finally:
                context.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def load(page, url: str, timeout_ms: float = 120_000) -> list[str]:
    """Open the view and wait until the scene is drawn; returns every URL the page asked for."""
    asked: list[str] = []
    page.on("request", lambda r: asked.append(r.url))
    page.add_init_script(INFLIGHT)
    page.goto(url, timeout=timeout_ms)
    page.wait_for_selector("#camera-table", timeout=timeout_ms)
    page.wait_for_function(
        "() => { const g = document.querySelector('#scene .js-plotly-plot');"
        " return g && g._fullLayout && g._fullLayout.scene && g._fullLayout.scene._scene; }",
        timeout=timeout_ms,
    )
    page.wait_for_timeout(1500)
    return asked


# Counts the page's requests in flight (Dash calls its server with fetch), so a test can
# wait until no callback is pending.
INFLIGHT = """
(() => { window.__inflight = 0; const f = window.fetch;
  window.fetch = (...a) => { window.__inflight++;
    return f(...a).finally(() => { window.__inflight--; }); }; })();
"""
