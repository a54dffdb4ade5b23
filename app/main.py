"""The FastAPI application: routes, error mapping, limits, static files."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.middleware.gzip import GZipMiddleware

import helidyn

from .compute import Computer
from .errors import install_handlers
from .middleware import BodySizeLimit
from .routes import analyses, meta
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
    return Path(str(resources.files("helidyn_app") / "static"))


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the app; ``settings`` default to the environment (:meth:`Settings.from_env`)."""
    settings = settings or Settings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.computer = Computer(settings.workers, settings.time_limit_s)
        try:
            yield
        finally:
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
    install_handlers(app)
    app.include_router(meta.router)
    app.include_router(analyses.router)
    app.add_middleware(GZipMiddleware, minimum_size=1024)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "Idempotency-Key"],
        )
    app.add_middleware(BodySizeLimit, limit=settings.max_body_bytes)
    return app
