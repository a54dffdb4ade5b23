"""The 3D viewer in a real browser: gears render, the mode animates, the API changes the motion.

Each test opens its own small page and closes it (an open 3D page keeps rendering in software).
"""

from __future__ import annotations

import io
import time
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import numpy as np
import pytest
from PIL import Image

from helidyn_app import Settings
from helidyn_app.viewer.scene import CLASS_COLOURS
from tests.live_server import live_server

VIEWPORT = {"width": 640, "height": 420}
WAIT_S = 20.0


@pytest.fixture(scope="module")
def viewer_url() -> Iterator[str]:
    with live_server(Settings(viewer=True)) as url:
        yield url


@pytest.fixture
def page(browser: Any, viewer_url: str) -> Iterator[Any]:
    show(viewer_url, {"view": "mode", "mode_index": 1, "playing": True, "speed": 1.0, "amplitude": 0.1})
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(WAIT_S * 1000)
    try:
        yield page
    finally:
        page.close()


def show(url: str, body: dict[str, Any]) -> dict[str, Any]:
    answer = httpx.post(f"{url}/api/viewer/state", json=body, timeout=10)
    assert answer.status_code == 200, answer.text
    result: dict[str, Any] = answer.json()
    return result


def pixels(page: Any) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def hue_count(image: np.ndarray, colour: tuple[int, int, int], tolerance_deg: float = 12.0) -> int:
    """Pixels of the hue of ``colour`` (any shade of it), saturated enough not to be background or steel."""
    rgb = image / 255.0
    top, bottom = rgb.max(axis=-1), rgb.min(axis=-1)
    chroma = top - bottom
    saturated = (chroma > 0.25) & (top > 0.2)

    def hue(r: np.ndarray, g: np.ndarray, b: np.ndarray, c: np.ndarray, m: np.ndarray) -> np.ndarray:
        safe = np.where(c > 0, c, 1.0)
        h = np.where(m == r, ((g - b) / safe) % 6, np.where(m == g, (b - r) / safe + 2, (r - g) / safe + 4))
        return np.asarray(60.0 * h)

    pixel_hue = hue(rgb[..., 0], rgb[..., 1], rgb[..., 2], chroma, top)
    c = np.array(colour, dtype=float)[None, None, :] / 255.0
    target = float(hue(c[..., 0], c[..., 1], c[..., 2], c.max(-1) - c.min(-1), c.max(-1))[0, 0])
    distance = np.abs((pixel_hue - target + 180.0) % 360.0 - 180.0)
    return int((saturated & (distance < tolerance_deg)).sum())


def wait_until(condition: Callable[[], bool], timeout_s: float = WAIT_S, step_s: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(step_s)
    return condition()


MIN_GEAR_PIXELS = 0.03 * VIEWPORT["width"] * VIEWPORT["height"]


def open_viewer(page: Any, url: str) -> float:
    started = time.monotonic()
    page.goto(f"{url}/viewer/")
    page.wait_for_selector("canvas")
    # Software WebGL gets a notice over the top-left corner: close it if it is there.
    notice = page.locator(".mantine-Notification-closeButton")
    if wait_until(lambda: notice.count() > 0, timeout_s=3.0):
        notice.first.click(timeout=5000)
    assert wait_until(lambda: hue_count(pixels(page), CLASS_COLOURS["A"]) > MIN_GEAR_PIXELS), "no gears drawn"
    return time.monotonic() - started


def changed_pixels(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a - b).sum(axis=-1) > 30).sum())


def motion(page: Any, shots: int = 4, interval_s: float = 0.2) -> int:
    """Most pixels changed between the first of a few screenshots a fraction of a second apart and the others."""
    first = pixels(page)
    changes = []
    for _ in range(shots - 1):
        time.sleep(interval_s)
        changes.append(changed_pixels(first, pixels(page)))
    return max(changes)


def test_viewer_renders_the_gears(page: Any, viewer_url: str) -> None:
    seconds = open_viewer(page, viewer_url)
    image = pixels(page)
    assert hue_count(image, CLASS_COLOURS["A"]) > MIN_GEAR_PIXELS  # Type A mode: orange gears
    assert hue_count(image, CLASS_COLOURS["B"]) < 0.1 * hue_count(image, CLASS_COLOURS["A"])
    print(f"viewer showed the gears {seconds:.1f} s after navigation")
    assert seconds < WAIT_S


def test_the_mode_animates(page: Any, viewer_url: str) -> None:
    open_viewer(page, viewer_url)
    first = pixels(page)
    time.sleep(0.25)
    second = pixels(page)
    assert changed_pixels(first, second) > 300 or motion(page) > 300


def test_choosing_another_mode_changes_the_motion(page: Any, viewer_url: str) -> None:
    open_viewer(page, viewer_url)
    # Mode 2 (891.5 Hz) is Type B: an axial/torsional mode, drawn blue.
    state = show(viewer_url, {"view": "mode", "mode_index": 2})
    assert state["symmetry"] == "B"

    def blue_not_orange() -> bool:
        image = pixels(page)
        return (
            hue_count(image, CLASS_COLOURS["B"]) > MIN_GEAR_PIXELS
            and hue_count(image, CLASS_COLOURS["A"]) < 0.1 * MIN_GEAR_PIXELS
        )

    assert wait_until(blue_not_orange)
    assert motion(page) > 300  # the new mode moves

    # Paused, the picture holds still; playing again, it moves.
    show(viewer_url, {"view": "mode", "mode_index": 2, "playing": False})
    time.sleep(0.5)

    def still() -> bool:
        first = pixels(page)
        time.sleep(0.2)
        return changed_pixels(first, pixels(page)) == 0

    assert wait_until(still, timeout_s=10.0)
    show(viewer_url, {"view": "operating", "f_mesh_hz": 2160.0, "asymmetry": 0.3, "playing": True})
    assert wait_until(lambda: hue_count(pixels(page), CLASS_COLOURS[None]) > 0.3 * MIN_GEAR_PIXELS)
    assert motion(page) > 300


def test_the_panel_mode_chooser_changes_the_mode(page: Any, viewer_url: str) -> None:
    open_viewer(page, viewer_url)
    page.get_by_text("Show", exact=True).click()
    page.locator("input[role=combobox][value^='1: 612.1 Hz']").click()
    page.get_by_role("option", name="2: 891.5 Hz B mesh").click()
    assert wait_until(lambda: httpx.get(f"{viewer_url}/api/viewer/state", timeout=10).json()["mode_index"] == 2)
    assert wait_until(lambda: hue_count(pixels(page), CLASS_COLOURS["B"]) > MIN_GEAR_PIXELS)
