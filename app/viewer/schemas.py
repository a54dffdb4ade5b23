"""Request and answer of ``/api/viewer/state`` (what the 3D viewer shows)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from ..schemas import AnalysisRequest, Number

__all__ = ["ViewerModeInfo", "ViewerState", "ViewerStateRequest"]


class ViewerStateRequest(AnalysisRequest):
    """Choose what the viewer shows: a mode shape or the operating deflection shape at a mesh frequency.

    `system` (default: the reference stage), `asymmetry`, `view`, `mode_index` and `f_mesh_hz`
    describe the picture completely (omitted ones take their defaults); the display settings
    `amplitude`, `speed`, `playing`, `colour_by` and `trails` keep their current values when omitted.
    """

    view: Literal["mode", "operating"] = Field(
        "mode", description="mode: a mode shape swinging; operating: the steady state at f_mesh_hz."
    )
    mode_index: int | None = Field(
        None, description="Mode to show (view=mode), 0-based in ascending frequency as in /api/modes; default 1."
    )
    f_mesh_hz: Number | None = Field(None, description="Mesh frequency, Hz (> 0; view=operating); default 2160.")
    amplitude: Number | None = Field(
        None,
        description="Largest displayed displacement (translation or r·θ of any gear) as a fraction of the "
        "largest base radius, 0..0.5; default 0.1.",
    )
    speed: Number | None = Field(None, description="Animation cycles per second, 0.05..5; default 0.5.")
    playing: bool | None = Field(None, description="Animate (true) or hold the current pose (false).")
    colour_by: Literal["class", "energy"] | None = Field(
        None, description="class: Type A / B colours; energy: kinetic energy share of each gear in the mode."
    )
    trails: bool | None = Field(None, description="Draw the paths of marked points over one cycle.")


class ViewerModeInfo(BaseModel):
    index: int
    frequency_hz: float
    symmetry: Literal["A", "B"] | None
    kind: Literal["rigid", "bearing", "mesh"]


class ViewerState(BaseModel):
    """What the viewer shows now."""

    live: bool = Field(description="Whether the 3D viewer is running (false: HELIDYN_VIEWER=0).")
    clients: int = Field(description="Browsers connected to the viewer.")
    view: Literal["mode", "operating"]
    system_name: str
    gear_names: list[str]
    asymmetry: float | None
    mode_index: int | None = Field(description="The mode shown (view=mode), else null.")
    frequency_hz: float | None = Field(description="Natural frequency of the mode shown, Hz.")
    symmetry: Literal["A", "B"] | None = Field(description="Class of the mode shown.")
    kind: Literal["rigid", "bearing", "mesh"] | None
    f_mesh_hz: float | None = Field(description="Mesh frequency of the operating shape shown, Hz.")
    peak_displacement_m: float | None = Field(
        description="Largest displacement about the mean in the operating shape, m (view=operating)."
    )
    magnification: float = Field(description="Displayed / true displacement (mass-normalised shape for modes).")
    amplitude: float
    speed: float
    playing: bool
    colour_by: Literal["class", "energy"]
    trails: bool
    energy_by_gear: dict[str, float] | None = Field(description="Kinetic energy share per gear (view=mode).")
    label: str = Field(description="A one-line caption of what is shown.")
    modes: list[ViewerModeInfo] = Field(description="The modes of the system, for a chooser.")
