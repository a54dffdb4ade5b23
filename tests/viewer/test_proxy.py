"""The viewer served by the app itself: client page, websocket proxy to viser, start and stop."""

from __future__ import annotations

import asyncio
import socket
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
import viser
from fastapi.testclient import TestClient
from websockets.asyncio.client import connect
from websockets.typing import Subprotocol

from helidyn_app import Settings, create_app
from tests.live_server import live_server


@pytest.fixture(scope="module")
def viewer_url() -> Iterator[str]:
    with live_server(Settings(viewer=True)) as url:
        yield url


def test_client_page_is_viser_build(viewer_url: str) -> None:
    page = httpx.get(f"{viewer_url}/viewer/", timeout=10)
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert len(page.content) > 100_000 and b"<title>" in page.content
    assert httpx.get(f"{viewer_url}/viewer", timeout=10, follow_redirects=False).headers["location"] == "/viewer/"


async def _first_messages(url: str, protocol: str) -> tuple[str | None, int]:
    async with connect(url, subprotocols=[Subprotocol(protocol)], max_size=None, open_timeout=10) as ws:
        total = 0
        deadline = time.monotonic() + 10
        while total < 1000 and time.monotonic() < deadline:
            message = await asyncio.wait_for(ws.recv(), timeout=10)
            assert isinstance(message, bytes)
            total += len(message)
        return ws.subprotocol, total


def test_websocket_proxy_passes_the_subprotocol_and_the_scene(viewer_url: str) -> None:
    protocol = f"viser-v{viser.__version__}"
    url = viewer_url.replace("http", "ws") + "/viewer"
    # In a thread of its own: playwright's sync API may hold an event loop in this one.
    with ThreadPoolExecutor(1) as pool:
        chosen, received = pool.submit(asyncio.run, _first_messages(url, protocol)).result(timeout=60)
    assert chosen == protocol
    assert received > 100_000  # the gear meshes arrive through the proxy, unlimited in size


def test_state_reports_live(viewer_url: str) -> None:
    state = httpx.get(f"{viewer_url}/api/viewer/state", timeout=10).json()
    assert state["live"] is True


def test_viser_runs_on_loopback_and_stops_with_the_app() -> None:
    app = create_app(Settings(viewer=True))
    with TestClient(app):  # runs the lifespan: startup, then shutdown
        server = app.state.viewer.server
        port = app.state.viewer.port
        assert port is not None and server.get_host() == "127.0.0.1"
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
    assert app.state.viewer.server is None and app.state.viewer.port is None
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=2):
        pass


def test_app_serves_on_when_viser_cannot_start(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: object, **kwargs: object) -> None:
        raise OSError("no port for you")

    monkeypatch.setattr(viser, "ViserServer", refuse)
    with TestClient(create_app(Settings(viewer=True))) as client:
        assert client.get("/api/health").status_code == 200
        assert client.get("/viewer/").status_code == 503
        assert client.get("/api/viewer/state").json()["live"] is False
