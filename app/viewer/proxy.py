"""viser's prebuilt client at ``/viewer/`` and a websocket proxy to viser's own port.

The client opens its websocket at the page's address without the trailing slash
(``ws://host:port/viewer``), offering a ``viser-v<version>`` subprotocol.  The proxy accepts the
browser only after viser has accepted it, with the subprotocol viser chose, then copies frames
both ways unchanged (no size limit, no compression towards viser) until either side closes.
"""

from __future__ import annotations

import asyncio
import contextlib
from functools import cache
from importlib import resources
from pathlib import Path

import websockets
from fastapi import WebSocket, WebSocketDisconnect
from starlette.websockets import WebSocketState
from websockets.asyncio.client import connect
from websockets.typing import Subprotocol

__all__ = ["client_index_html", "proxy_websocket"]

DISABLED_PAGE = b"""<!doctype html><html lang="en"><meta charset="utf-8"><title>helidyn viewer</title>
<body style="font:14px system-ui,sans-serif;color:#555;display:grid;place-items:center;height:90vh;margin:0">
<p>The 3D viewer is switched off on this server (HELIDYN_VIEWER=0).</p></body></html>"""


@cache
def client_index_html() -> bytes:
    """viser's single-file client page, from inside the installed viser package."""
    path = Path(str(resources.files("viser") / "client" / "build" / "index.html"))
    return path.read_bytes()


async def proxy_websocket(browser: WebSocket, port: int) -> None:
    """Relay one browser websocket to viser on 127.0.0.1:``port``."""
    offered = [Subprotocol(p) for p in browser.scope.get("subprotocols", [])]
    try:
        upstream = await connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=offered or None,
            max_size=None,
            compression=None,
            open_timeout=5,
            ping_interval=None,
        )
    except (OSError, TimeoutError, websockets.WebSocketException):
        await browser.close(code=1011, reason="the viewer is not reachable")
        return
    await browser.accept(subprotocol=upstream.subprotocol)

    async def browser_to_viser() -> None:
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text") or "")

    async def viser_to_browser() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await browser.send_bytes(data)
            else:
                await browser.send_text(data)

    tasks = [asyncio.create_task(browser_to_viser()), asyncio.create_task(viser_to_browser())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            # Either side going away ends both directions; its error is the normal way out.
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        await upstream.close()
        if browser.client_state == WebSocketState.CONNECTED:
            with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                await browser.close(code=upstream.close_code or 1000)
