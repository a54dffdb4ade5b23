"""The one place where library errors become HTTP answers.

Library errors carry the dotted path of the offending field
(``system.gears[1].mass_kg``); the answer gives it as a FastAPI-style ``loc``
list so that clients handle library and parsing errors alike.
"""

from __future__ import annotations

import re

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from helidyn import ConvergenceError, HelidynError, ModelError

__all__ = ["ComputeTimeoutError", "field_to_loc", "install_handlers"]


class ComputeTimeoutError(Exception):
    """A computation ran past the per-request time limit."""

    def __init__(self, limit_s: float) -> None:
        super().__init__(f"the computation took longer than the {limit_s:g} s limit; ask for less")
        self.limit_s = limit_s


_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def field_to_loc(field: str | None) -> list[str | int]:
    """``"system.gears[1].mass_kg"`` -> ``["body", "system", "gears", 1, "mass_kg"]``."""
    loc: list[str | int] = ["body"]
    for name, index in _PART.findall(field or ""):
        loc.append(int(index) if index else name)
    return loc


def _json_safe(value: object) -> object:
    if isinstance(value, float) and value != value:  # NaN is not JSON
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def install_handlers(app: FastAPI) -> None:
    """Map helidyn's exception family (and time-outs) to JSON answers."""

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

    @app.exception_handler(ComputeTimeoutError)
    async def timeout(_: Request, error: ComputeTimeoutError) -> JSONResponse:
        return JSONResponse(status_code=503, content={"detail": str(error)}, headers={"Retry-After": "5"})
