"""The FastAPI application: routes, error mapping, limits, static files."""

from __future__ import annotations

import os
import stat as stat_module
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path

from fastapi import FastAPI, HTTPException, Request, Response
from fastapi.middleware.cors import CORSMiddleware
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

import helidyn

from . import viewer
from .compute import Computer
from .errors import install_handlers, method_not_allowed
from .jobs import JobService
from .middleware import BodySizeLimit, ServerTiming
from .routes import analyses, jobs, meta
from .settings import Settings

__all__ = ["create_app", "static_dir"]

DESCRIPTION = """
Vibration dynamics of helical-gear power-combining stages.

All quantities are SI with the unit in the field name (`mass_kg`, `mean_stiffness_n_per_m`, `rms_m`).
Every analysis takes an optional `system` (default: the seed document's reference stage, see
`GET /api/presets/reference`) and an optional torque `asymmetry` e.  Invalid input gets a 422 answer
whose `detail[].loc` names the field, e.g. `["body", "system", "gears", 1, "mass_kg"]`.
"""


def static_dir() -> Path:
    """The dashboard's files, inside the installed package."""
    return Path(str(resources.files("helidyn_app.static")))


class DashboardFiles(StaticFiles):
    """The dashboard's web files; anything else in the folder (such as ``__init__.py``) is not served."""

    SUFFIXES = (".html", ".js", ".css", ".svg", ".png", ".ico", ".json", ".map")

    def lookup_path(self, path: str) -> tuple[str, os.stat_result | None]:
        full, stat = super().lookup_path(path)
        if stat is not None and stat_module.S_ISREG(stat.st_mode) and not full.endswith(self.SUFFIXES):
            return "", None
        return full, stat


def plotly_js() -> Path:
    """plotly.js as shipped inside the plotly package (no CDN is needed)."""
    return Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the app; ``settings`` default to the environment (:meth:`Settings.from_env`)."""
    settings = settings or Settings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        viewer.start(app, settings.viewer)  # viser in its own thread (if switched on)
        app.state.jobs.start()  # batch jobs: resume interrupted ones (if the settings say so)
        try:
            yield
        finally:
            app.state.jobs.stop()
            viewer.stop(app)
            app.state.computer.close()

    app = FastAPI(
        title="helidyn",
        version=helidyn.__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        docs_url="/docs",
        redoc_url=None,
    )
    app.state.settings = settings
    # Created here, not in the lifespan, so that the app also works where no lifespan runs.
    app.state.computer = Computer(settings.workers, settings.time_limit_s)
    app.state.jobs = JobService(settings)  # the job store opens on first use; the runner starts with the lifespan
    install_handlers(app)
    app.include_router(meta.router)
    app.include_router(analyses.router)
    app.include_router(jobs.router)
    viewer.install(app)  # /viewer/, its websocket, /api/viewer/state

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    async def plotly_script() -> FileResponse:
        path = plotly_js()
        if not path.is_file():
            raise HTTPException(status_code=404, detail="plotly is not installed")
        return FileResponse(path, media_type="text/javascript", headers={"Cache-Control": "public, max-age=86400"})

    # The dashboard: files of the installed package only (StaticFiles refuses paths outside it).
    # A GET route rather than a mount at "/", so that a wrong method on an API path still
    # gets the API's 405 and Allow header.  Keep it the last route: it matches every path.
    files = DashboardFiles(directory=static_dir(), html=True)

    @app.api_route("/{path:path}", methods=["GET", "HEAD"], include_in_schema=False)
    async def dashboard(path: str, request: Request) -> Response:
        if path.startswith("api/"):
            return method_not_allowed(app, "/" + path)
        return await files.get_response(path, request.scope)

    # Level 1: a sweep answer (~115 kB of numbers) compresses to 53 kB in ~1 ms, against 50 kB in
    # ~12 ms at Starlette's default level 9 -- on a slider drag the time matters more than 3 kB.
    app.add_middleware(GZipMiddleware, minimum_size=1024, compresslevel=1)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Idempotency-Key"],
        )
    app.add_middleware(BodySizeLimit, limit=settings.max_body_bytes)
    app.add_middleware(ServerTiming)
    return app
