"""Real-browser fixtures: Debian's chromium driven by playwright, against a live server.

Never run ``playwright install``: it downloads a browser, and these machines are offline.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from helidyn_app import Settings
from tests.browser.dashboard_page import VIEWPORT, WAIT_MS
from tests.live_server import live_server

CHROMIUM = os.environ.get("HELIDYN_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    if not (os.path.exists(CHROMIUM) or shutil.which("chromium")):
        pytest.fail("chromium is not installed (.ci/run installs it with apt-get)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        instance = playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            yield instance
        finally:
            instance.close()


@pytest.fixture(scope="module")
def live_url() -> Iterator[str]:
    with live_server(Settings()) as url:
        yield url


@pytest.fixture
def api(live_url: str) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=live_url, timeout=WAIT_MS / 1000) as client:
        yield client


@pytest.fixture
def reference(api: httpx.Client) -> dict[str, Any]:
    answer = api.get("/api/presets/reference")
    answer.raise_for_status()
    result: dict[str, Any] = answer.json()
    return result


@pytest.fixture(scope="module")
def context(browser: Any) -> Iterator[Any]:
    """One browser context per module: its HTTP cache keeps plotly.js (pages are still one per test)."""
    instance = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    try:
        yield instance
    finally:
        instance.close()
