"""The 3D viewer (issue 5): a viser scene of the gear stage, animating mode and operating shapes.

Served by the app itself: viser's client page at ``/viewer/`` and a websocket proxy at
``/viewer`` to viser's own port (127.0.0.1, chosen by the OS); ``/api/viewer/state`` chooses
what it shows.  ``Settings.viewer`` (``HELIDYN_VIEWER=0`` turns it off) decides whether viser
runs; the state endpoint works either way.
"""

from __future__ import annotations

from fastapi import FastAPI

from .service import Viewer

__all__ = ["Viewer", "install", "start", "stop"]


def install(app: FastAPI) -> None:
    """Add the viewer's routes (before any catch-all mount) and its state to ``app``."""
    from .routes import api_router, page_router

    app.state.viewer = Viewer()
    app.include_router(api_router)
    app.include_router(page_router)


def start(app: FastAPI, enabled: bool) -> None:
    """In the app's lifespan: start viser if ``enabled``."""
    if enabled:
        app.state.viewer.start()


def stop(app: FastAPI) -> None:
    """In the app's lifespan: stop viser and the update loop."""
    app.state.viewer.stop()
