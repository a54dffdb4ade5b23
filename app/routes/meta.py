"""Health and presets."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException

import helidyn

from ..schemas import ErrorResponse, Health, PresetInfo, SystemModel

router = APIRouter(prefix="/api", tags=["meta"])


@router.get("/health", response_model=Health, summary="Liveness")
async def health() -> dict[str, str]:
    return {"status": "ok", "version": helidyn.__version__}


@router.get("/presets", response_model=list[PresetInfo], summary="Ready-made stages")
async def presets() -> list[dict[str, Any]]:
    out = []
    for name, build in helidyn.PRESETS.items():
        system = build()
        description = (build.__doc__ or "").strip().splitlines()[0]
        out.append({"name": name, "description": description, "gears": len(system.gears), "meshes": len(system.meshes)})
    return out


@router.get(
    "/presets/{name}",
    response_model=SystemModel,
    responses={404: {"model": ErrorResponse, "description": "No preset of that name."}},
    summary="One preset's system JSON",
)
async def preset(name: str) -> dict[str, Any]:
    if name not in helidyn.PRESETS:
        raise HTTPException(
            status_code=404, detail=f"unknown preset {name!r}; presets are {', '.join(helidyn.PRESETS)}"
        )
    return helidyn.preset(name).to_dict()
