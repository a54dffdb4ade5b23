"""Real-browser fixtures: Debian's chromium driven by playwright, against a live server.

Never run ``playwright install``: it downloads a browser, and these machines are offline.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator

import pytest

from helidyn_app import Settings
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
