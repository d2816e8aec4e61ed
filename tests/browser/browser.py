"""Headless Chromium for the browser tests and the benchmark: Debian's, driven by Playwright.

Playwright never downloads a browser here: it drives ``/usr/bin/chromium``
(``$FLIGHTLOG_CHROMIUM`` to use another) through ``executable_path``, with
the flags that work on a machine without network or GPU, and a fresh profile
per launch.  :func:`chromium_or_skip` gives the tests their one skip reason.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

CHROMIUM = os.environ.get("FLIGHTLOG_CHROMIUM", "/usr/bin/chromium")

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

RENDER_TIMEOUT_MS = 60_000
"""How long a page may take to draw every plot (a loaded CI machine)."""


def chromium_missing() -> str | None:
    """Why the browser tests cannot run, or None when they can."""
    if not (Path(CHROMIUM).is_file() or shutil.which(CHROMIUM)):
        return f"Chromium not installed ({CHROMIUM}; .ci/run installs Debian's chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed (pip install -e '.[dev]')"
    return None


@contextmanager
def launch() -> Iterator[Any]:
    """A headless Chromium with a fresh profile directory, closed afterwards."""
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="flightlog-chromium-")
    try:
        with sync_playwright() as pw:
            context = pw.chromium.launch_persistent_context(
                profile,
                executable_path=CHROMIUM,
                headless=True,
                args=FLAGS,
                viewport={"width": 1300, "height": 1000},
            )
            try:
                yield context
            finally:
                context.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def open_page(context: Any, path: Path) -> tuple[Any, list[str]]:
    """Open ``path`` from ``file://`` and wait until every plot has drawn.

    Returns the page and the console errors and uncaught exceptions seen so far
    (the list keeps filling while the page lives).
    """
    page = context.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.resolve().as_uri())
    if page.evaluate("!!document.querySelector('[data-fl-interactive]')"):
        page.wait_for_selector("body[data-rendered]", timeout=RENDER_TIMEOUT_MS)
    return page, errors
