"""HTTP side of the viewer: the client page, the websocket proxy and ``/api/viewer/state``."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import JSONResponse, RedirectResponse, Response

from ..routes.analyses import ERRORS
from ..routes.common import computer, system_of
from .proxy import DISABLED_PAGE, client_index_html, proxy_websocket
from .schemas import ViewerState, ViewerStateRequest
from .service import Viewer

__all__ = ["api_router", "page_router"]

api_router = APIRouter(prefix="/api", tags=["viewer"])
page_router = APIRouter(include_in_schema=False)


def viewer_of(app_state: Any) -> Viewer:
    result: Viewer = app_state.viewer
    return result


@api_router.get("/viewer/state", response_model=ViewerState, summary="What the 3D viewer shows")
async def get_state(request: Request) -> dict[str, Any]:
    """The picture of the viewer at `/viewer/`: view, mode or mesh frequency, display settings."""
    return viewer_of(request.app.state).model.describe()


@api_router.post("/viewer/state", response_model=ViewerState, responses=ERRORS, summary="Choose what the viewer shows")
async def post_state(body: ViewerStateRequest, request: Request) -> JSONResponse:
    """Show a mode shape (`view` = mode, `mode_index`) or the operating deflection shape at `f_mesh_hz`
    (`view` = operating) of `system` with `asymmetry`, in every browser showing `/viewer/`."""
    viewer = viewer_of(request.app.state)

    def work(progress: Any) -> dict[str, Any]:
        base = system_of(body.model_copy(update={"asymmetry": None}))
        return viewer.model.show(
            base,
            body.view,
            mode_index=body.mode_index,
            f_mesh_hz=body.f_mesh_hz,
            asymmetry=body.asymmetry,
            amplitude=body.amplitude,
            speed=body.speed,
            playing=body.playing,
            colour_by=body.colour_by,
            trails=body.trails,
        )

    return JSONResponse(await computer(request).run(work))


@page_router.get("/viewer")
async def viewer_no_slash() -> RedirectResponse:
    return RedirectResponse("/viewer/", status_code=307)


@page_router.api_route("/viewer/", methods=["GET", "HEAD"])
async def viewer_page(request: Request) -> Response:
    if viewer_of(request.app.state).port is None:
        return Response(DISABLED_PAGE, status_code=503, media_type="text/html")
    return Response(client_index_html(), media_type="text/html", headers={"Cache-Control": "no-cache"})


@page_router.websocket("/viewer")
async def viewer_socket(websocket: WebSocket) -> None:
    port = viewer_of(websocket.app.state).port
    if port is None:
        await websocket.close(code=1013, reason="the viewer is switched off")
        return
    await proxy_websocket(websocket, port)
