"""The one place where library errors become HTTP answers.

Library errors carry the dotted path of the offending field
(``system.gears[1].mass_kg``); the answer gives it as a FastAPI-style ``loc``
list so that clients handle library and parsing errors alike.
"""

from __future__ import annotations

import math
import re
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match

from helidyn import ConvergenceError, HelidynError, ModelError

__all__ = [
    "ClientGoneError",
    "ComputeTimeoutError",
    "allowed_methods",
    "field_to_loc",
    "install_handlers",
    "method_not_allowed",
]


class ComputeTimeoutError(Exception):
    """A computation ran past the per-request time limit."""

    def __init__(self, limit_s: float) -> None:
        super().__init__(f"the computation took longer than the {limit_s:g} s limit; ask for less")
        self.limit_s = limit_s


class ClientGoneError(Exception):
    """The client disconnected while its computation ran; the computation was stopped."""


_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def field_to_loc(field: str | None) -> list[str | int]:
    """``"system.gears[1].mass_kg"`` -> ``["body", "system", "gears", 1, "mass_kg"]``."""
    loc: list[str | int] = ["body"]
    for name, index in _PART.findall(field or ""):
        loc.append(int(index) if index else name)
    return loc


def _json_safe(value: object, depth: int = 0) -> Any:
    """A JSON-encodable copy: non-finite floats become strings, unknown objects their repr."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if depth < 4 and isinstance(value, (list, tuple)):
        return [_json_safe(item, depth + 1) for item in value[:20]]
    if depth < 4 and isinstance(value, dict):
        return {str(k): _json_safe(v, depth + 1) for k, v in list(value.items())[:20]}
    return repr(value)[:200]


def allowed_methods(app: FastAPI, path: str) -> list[str]:
    """The methods that some route of ``app`` accepts at ``path`` (the catch-all dashboard excluded)."""
    allowed = []
    for method in ("GET", "POST", "PUT", "PATCH", "DELETE"):
        scope = {"type": "http", "path": path, "method": method, "root_path": ""}
        for route in app.router.routes:
            if getattr(route, "path", None) == "/{path:path}":
                continue
            if route.matches(scope)[0] == Match.FULL:
                allowed.append(method)
                break
    return allowed


def method_not_allowed(app: FastAPI, path: str) -> JSONResponse:
    """405 with every method the path accepts (or 404 if it accepts none)."""
    allowed = allowed_methods(app, path)
    if not allowed:
        return JSONResponse({"detail": "Not Found"}, status_code=404)
    return JSONResponse({"detail": "Method Not Allowed"}, status_code=405, headers={"Allow": ", ".join(allowed)})


def install_handlers(app: FastAPI) -> None:
    """Map helidyn's exception family (and time-outs) to JSON answers."""

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, error: StarletteHTTPException) -> JSONResponse:
        # Starlette's 405 names only the first matching route's methods; name them all.
        if error.status_code == 405:
            return method_not_allowed(app, request.url.path)
        return JSONResponse({"detail": error.detail}, status_code=error.status_code, headers=error.headers)

    @app.exception_handler(RequestValidationError)
    async def request_error(_: Request, error: RequestValidationError) -> JSONResponse:
        # FastAPI's own handler would echo NaN inputs back and fail to encode them.
        items = [
            {
                "loc": list(e.get("loc", ())),
                "msg": e.get("msg", ""),
                "type": e.get("type", ""),
                "input": _json_safe(e.get("input")),
            }
            for e in error.errors()
        ]
        return JSONResponse(status_code=422, content={"detail": items})

    @app.exception_handler(ModelError)
    async def model_error(_: Request, error: ModelError) -> JSONResponse:
        item = {
            "loc": field_to_loc(error.field),
            "msg": str(error),
            "type": "value_error",
            "input": _json_safe(error.value),
        }
        return JSONResponse(status_code=422, content={"detail": [item]})

    @app.exception_handler(ConvergenceError)
    async def convergence_error(_: Request, error: ConvergenceError) -> JSONResponse:
        item = {"loc": ["body"], "msg": str(error), "type": "convergence_error", "input": None}
        return JSONResponse(status_code=422, content={"detail": [item]})

    @app.exception_handler(HelidynError)
    async def other_error(_: Request, error: HelidynError) -> JSONResponse:
        item = {"loc": ["body"], "msg": str(error), "type": "helidyn_error", "input": None}
        return JSONResponse(status_code=422, content={"detail": [item]})

    @app.exception_handler(ClientGoneError)
    async def client_gone(_: Request, error: ClientGoneError) -> JSONResponse:
        # nobody reads this answer; 499 ("client closed request") keeps it apart in access logs
        return JSONResponse(status_code=499, content={"detail": "the client disconnected; the computation was stopped"})

    @app.exception_handler(ComputeTimeoutError)
    async def timeout(_: Request, error: ComputeTimeoutError) -> JSONResponse:
        return JSONResponse(status_code=503, content={"detail": str(error)}, headers={"Retry-After": "5"})
