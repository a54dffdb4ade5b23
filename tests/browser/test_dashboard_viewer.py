"""The dashboard with the 3D viewer switched on: the panel embeds /viewer/ and a chosen mode reaches the viewer.

The viewer's own answer (GET /api/viewer/state) is the independent witness.  The page is closed at
the end of the test: an open 3D page keeps rendering in software.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest

from helidyn_app import Settings
from tests.live_server import live_server

WAIT_MS = 30_000


@pytest.fixture(scope="module")
def viewer_url() -> Iterator[str]:
    with live_server(Settings(viewer=True)) as url:
        yield url


def viewer_state(url: str) -> dict[str, Any]:
    answer = httpx.get(f"{url}/api/viewer/state", timeout=WAIT_MS / 1000)
    assert answer.status_code == 200, answer.text
    result: dict[str, Any] = answer.json()
    return result


def until(page: Any, predicate: Any, what: str) -> None:
    deadline = time.monotonic() + WAIT_MS / 1000
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        page.wait_for_timeout(50)


def test_chosen_mode_and_operating_shape_reach_the_viewer(browser: Any, viewer_url: str) -> None:
    assert httpx.get(f"{viewer_url}/viewer/", timeout=WAIT_MS / 1000).status_code == 200
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(WAIT_MS)
    try:
        page.goto(viewer_url + "/", timeout=WAIT_MS)
        page.wait_for_function("() => window.helidyn && window.helidyn.viewer === true", timeout=WAIT_MS)
        assert page.is_visible("#viewer-panel")
        assert page.get_attribute("#viewer-frame", "src") == "/viewer/"
        page.wait_for_function("() => window.helidyn.renders.modes > 0", timeout=WAIT_MS)

        page.fill("#asymmetry", "0.1")
        page.wait_for_function("() => window.helidyn.lastSweepRequest.asymmetry === 0.1", timeout=WAIT_MS)
        page.click("#mode-table tbody tr[data-index='10']")
        until(page, lambda: viewer_state(viewer_url).get("mode_index") == 10, "the viewer to show mode 11")
        shown = viewer_state(viewer_url)
        assert shown["view"] == "mode"
        assert shown["system_name"] == "reference"
        assert shown["asymmetry"] == pytest.approx(0.1)
        assert shown["frequency_hz"] == pytest.approx(2154.2, abs=0.05)  # Table 2, mode 11
        assert shown["symmetry"] == "A"

        page.click("#show-operating")
        until(page, lambda: viewer_state(viewer_url).get("view") == "operating", "the operating shape")
        assert viewer_state(viewer_url)["f_mesh_hz"] == pytest.approx(2160.0)
    finally:
        page.close()
