"""Helpers shared by the routes: the system of a request, the computer, auth."""

from __future__ import annotations

import hmac
from collections.abc import Callable
from typing import TypeVar

from fastapi import HTTPException, Request

import helidyn
from helidyn import GearSystem, ModelError

from ..compute import Computer, Progress
from ..schemas import AnalysisRequest
from ..settings import Settings

__all__ = ["computer", "require_token", "settings", "system_of"]

T = TypeVar("T")


def system_of(body: AnalysisRequest) -> GearSystem:
    """The validated system of a request (default: the reference stage), with its asymmetry."""
    if body.system is None:
        system = helidyn.reference_stage()
    else:
        try:
            system = GearSystem.from_dict(body.system.model_dump())
        except ModelError as error:
            raise ModelError(
                str(error), field=f"system.{error.field}" if error.field else "system", value=error.value
            ) from None
    if body.asymmetry is not None:
        system = system.with_asymmetry(body.asymmetry)
    return system


class _RequestComputer:
    """The app's computer, bound to one request: its call stops when the client disconnects."""

    def __init__(self, computer: Computer, request: Request) -> None:
        self._computer = computer
        self._request = request

    async def run(self, function: Callable[[Progress], T]) -> T:
        return await self._computer.run(function, disconnected=self._request.is_disconnected)


def computer(request: Request) -> _RequestComputer:
    app_computer: Computer = request.app.state.computer
    return _RequestComputer(app_computer, request)


def settings(request: Request) -> Settings:
    result: Settings = request.app.state.settings
    return result


def require_token(request: Request) -> None:
    """When ``HELIDYN_API_TOKEN`` is set, demand ``Authorization: Bearer <token>`` (constant-time compare)."""
    expected = settings(request).api_token
    if not expected:
        return
    header = request.headers.get("authorization", "")
    scheme, _, given = header.partition(" ")
    if scheme.lower() != "bearer" or not hmac.compare_digest(given.strip().encode(), expected.encode()):
        raise HTTPException(
            status_code=401, detail="a valid bearer token is required", headers={"WWW-Authenticate": "Bearer"}
        )
