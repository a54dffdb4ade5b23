"""Request and response models of the REST API.

The models give types, units and allowed ranges (in the descriptions, for
``/docs``); the values themselves are validated once, by the library, whose
errors come back as 422 answers naming the field.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

import helidyn

REFERENCE = helidyn.reference_stage().to_dict()
NAME_PATTERN = r"^[A-Za-z0-9_\-]{1,32}$"
MAX_GEARS = 32
MAX_MESHES = 64

# Every float in a request must be finite: NaN and infinities are refused at parsing.
Number = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


# ----------------------------------------------------------------------------- the system
class SupportStiffnessModel(_Strict):
    """Bearing stiffness of one gear per coordinate, N/m, each >= 0."""

    x: Number = Field(description="Radial support in x, N/m (>= 0).", examples=[2.7e8])
    y: Number = Field(description="Radial support in y (the line-of-action direction at ψ = 0), N/m (>= 0).")
    z: Number = Field(description="Axial support, N/m (>= 0).")
    wx: Number = Field(description="Tilt support on wx = r·θx, N/m (>= 0); angular stiffness wx·r² N·m/rad.")
    wy: Number = Field(description="Tilt support on wy = r·θy, N/m (>= 0).")
    u: Number = Field(0.0, description="Torsional support on u = r·θz, N/m (>= 0); 0 leaves the train free to turn.")


class GearModel(_Strict):
    """One gear: a rigid body with six DOF (x, y, z, wx, wy, u)."""

    name: str = Field(
        pattern=NAME_PATTERN, description="Unique name; DOF names are coordinate + name (u2).", examples=["2"]
    )
    mass_kg: Number = Field(description="Mass, kg (> 0).", examples=[4.14])
    polar_inertia_kg_m2: Number = Field(description="Polar moment of inertia J, kg·m² (> 0).", examples=[0.0116])
    diametral_inertia_kg_m2: Number = Field(description="Diametral moment of inertia I, kg·m² (> 0).")
    base_radius_m: Number = Field(description="Base-circle radius r, m (> 0).", examples=[0.075])
    support_stiffness_n_per_m: SupportStiffnessModel
    torque_nm: Number = Field(
        0.0,
        description="Driving torque of an input gear, N·m (positive compresses its mesh). Must be 0 for "
        "driven gears: their torque is computed from the balance.",
    )
    teeth: int | None = Field(None, description="Number of teeth, 3..1000 (geometry and mesh orders only).")
    face_width_m: Number | None = Field(None, description="Face width, m (> 0; geometry only).")


class TEHarmonicModel(_Strict):
    """A higher transmission-error harmonic A·sin(p·ωt + φ)."""

    order: int = Field(ge=2, le=16, description="Harmonic order p, 2..16 (order 1 is te_amplitude_m).")
    amplitude_m: Number = Field(description="Amplitude A, m (>= 0).")
    phase_deg: Number = Field(0.0, description="Phase φ, degrees.")


class MeshModel(_Strict):
    """A helical mesh: k(t) = km + ka·sin(ωt + φk), e(t) = E·sin(ωt + φe), ω = 2π·f_mesh."""

    driver: str = Field(pattern=NAME_PATTERN, description="Name of the driving gear.", examples=["1"])
    driven: str = Field(pattern=NAME_PATTERN, description="Name of the driven gear (not the driver).", examples=["2"])
    psi_deg: Number = Field(description="Angle ψ of the pair about the driven gear's axis, degrees.", examples=[0.0])
    mean_stiffness_n_per_m: Number = Field(description="Mean mesh stiffness km, N/m (> 0).", examples=[2.0e8])
    stiffness_amplitude_n_per_m: Number = Field(0.0, description="Amplitude ka, N/m, 0 <= ka <= km.")
    te_amplitude_m: Number = Field(0.0, description="Transmission-error amplitude E, m (>= 0).")
    stiffness_phase_deg: Number = Field(0.0, description="Phase φk of the stiffness variation, degrees.")
    te_phase_deg: Number = Field(0.0, description="Phase φe of the transmission error, degrees.")
    te_harmonics: list[TEHarmonicModel] = Field(
        default_factory=list, max_length=15, description="Higher transmission-error harmonics (distinct orders)."
    )
    backlash_m: Number = Field(
        0.0,
        description="Total backlash b along the line of action, m (>= 0; 0 = the linear model). Only the nonlinear "
        "sweep and time integration model tooth separation.",
    )


class SystemModel(_Strict):
    """A gear stage in SI units (the same JSON as the CLI and saved files)."""

    model_config = ConfigDict(
        extra="forbid", allow_inf_nan=False, strict=True, json_schema_extra={"examples": [REFERENCE]}
    )

    name: str = Field("custom", max_length=64, description="A label.")
    helix_angle_deg: Number = Field(description="Helix angle β, degrees, 0 <= β < 60.", examples=[30.0])
    damping_ratio: Number = Field(0.02, description="Modal damping ratio ζ of every mode, 0 <= ζ < 1.")
    pressure_angle_deg: Number = Field(20.0, description="Normal pressure angle α, degrees, 0 < α < 45 (geometry).")
    gears: list[GearModel] = Field(min_length=1, max_length=MAX_GEARS, description="The gears (unique names).")
    meshes: list[MeshModel] = Field(max_length=MAX_MESHES, description="The meshes, between existing gears.")


class AnalysisRequest(_Strict):
    """Common fields: the system (default: the reference stage) and a torque asymmetry."""

    system: SystemModel | None = Field(None, description="The stage; omitted: the reference stage (Table 1).")
    asymmetry: Number | None = Field(
        None,
        description="Torque asymmetry e in [0, 1]: the second input's torque becomes (1 - e) x the first's "
        "(two-input stages only).",
        examples=[0.1],
    )


class ModesRequest(AnalysisRequest):
    """Modal analysis of the mean-stiffness system."""


class StaticRequest(AnalysisRequest):
    """Static mesh deflections and forces."""


class SweepRequest(AnalysisRequest):
    """Harmonic-balance sweep over mesh frequencies."""

    f_min_hz: Number = Field(10.0, description="Lowest mesh frequency, Hz (> 0).")
    f_max_hz: Number = Field(5000.0, description="Highest mesh frequency, Hz (> f_min_hz).")
    n_points: int = Field(500, ge=1, le=20_000, description="Number of frequencies, 1..20000 (linear spacing).")
    frequencies_hz: list[Number] | None = Field(
        None, max_length=20_000, description="Explicit mesh frequencies, Hz; overrides f_min/f_max/n_points."
    )
    outputs: list[str] | None = Field(
        None, max_length=600, description="DOF names to return (default: z2, u2, y2, wy2 or the first gear's)."
    )
    harmonics: int | None = Field(
        None, ge=1, le=32, description="Fixed harmonic count 1..32; default: automatic to tol (1e-8)."
    )


class TimeHistoryRequest(AnalysisRequest):
    """The periodic steady state sampled over whole mesh periods."""

    f_mesh_hz: Number = Field(2160.0, description="Mesh frequency, Hz (> 0).")
    periods: int = Field(2, ge=1, le=100, description="Mesh periods, 1..100.")
    samples_per_period: int = Field(64, ge=4, le=4096, description="Samples per period, 4..4096.")
    outputs: list[str] | None = Field(None, max_length=600, description="DOF names (default as for the sweep).")
    method: Literal["harmonic-balance", "shooting"] = Field(
        "harmonic-balance",
        description="harmonic-balance (fast) or shooting (time integration of the periodic state, slower).",
    )


class StabilityRequest(AnalysisRequest):
    """Floquet stability map: spectral radius of the monodromy matrix over mesh frequency × ka/km."""

    f_min_hz: Number = Field(100.0, description="Lowest mesh frequency, Hz (> 0).")
    f_max_hz: Number = Field(10000.0, description="Highest mesh frequency, Hz (> f_min_hz).")
    n_points: int = Field(200, ge=1, le=2000, description="Number of frequencies, 1..2000.")
    frequencies_hz: list[Number] | None = Field(None, max_length=2000, description="Explicit mesh frequencies, Hz.")
    ka_ratios: list[Number] = Field(
        default_factory=lambda: [0.025, 0.1, 0.2, 0.3],
        min_length=1,
        max_length=200,
        description="Values of ka/km in [0, 1]; ka = ratio × km on every mesh.",
    )
    steps_per_period: int = Field(32, ge=16, le=1024, description="Least integration steps per mesh period.")


Direction = Literal["up", "down"]


def _both_directions() -> list[Direction]:
    return ["up", "down"]


class NonlinearSweepRequest(AnalysisRequest):
    """Steady states with tooth separation and backlash over mesh frequency, swept up and/or down."""

    f_min_hz: Number = Field(10.0, description="Lowest mesh frequency, Hz (> 0).")
    f_max_hz: Number = Field(5000.0, description="Highest mesh frequency, Hz (> f_min_hz).")
    n_points: int = Field(
        50,
        ge=1,
        le=4000,
        description="Number of frequencies (linear spacing), 1..4000; frequencies × directions must be at most "
        "400 per request (the server's max_nonlinear_points).",
    )
    frequencies_hz: list[Number] | None = Field(
        None, max_length=4000, description="Explicit mesh frequencies, Hz (sorted ascending); overrides the range."
    )
    directions: list[Direction] = Field(
        default_factory=_both_directions,
        min_length=1,
        max_length=2,
        description='Sweep directions, "up" and/or "down"; each continues every point from the previous one, so '
        "where solutions coexist the two follow different branches (hysteresis).",
    )
    outputs: list[str] | None = Field(
        None, max_length=600, description="DOF names to return (default: z2, u2, y2, wy2 or the first gear's)."
    )
    steps_per_period: int = Field(
        128, ge=16, le=1024, description="Integration steps per mesh period, 16..1024 (128: about 1e-7 relative)."
    )
    backlash_m: Number | None = Field(
        None,
        description="Total backlash b, m (>= 0), set on every mesh; omitted: each mesh's own backlash_m.",
        examples=[40e-6],
    )


StudyAnalysis = Literal["modes", "peaks"]


def _modes_only() -> list[StudyAnalysis]:
    return ["modes"]


class StudyRequest(AnalysisRequest):
    """One-parameter study: modes tracked by MAC, optionally the response peaks."""

    parameter: str = Field(
        description="helix_angle_deg, asymmetry, input_torque_nm, damping_ratio, mean_stiffness_n_per_m, "
        "stiffness_amplitude_n_per_m, ka_over_km, te_amplitude_m, support_stiffness_n_per_m.x|y|z|wx|wy|u, "
        "support_scale, gears.<name>.<field>, meshes.<index>.<field> (e.g. meshes.1.phase_deg).",
        examples=["helix_angle_deg"],
    )
    values: list[Number] = Field(min_length=1, max_length=200, description="Parameter values, in order.")
    analyses: list[StudyAnalysis] = Field(default_factory=_modes_only, max_length=2, description="modes and/or peaks.")
    f_min_hz: Number = Field(10.0, description="Sweep for peaks: lowest mesh frequency, Hz.")
    f_max_hz: Number = Field(5000.0, description="Sweep for peaks: highest mesh frequency, Hz.")
    n_points: int = Field(300, ge=1, le=5000, description="Sweep for peaks: number of frequencies.")
    outputs: list[str] | None = Field(None, max_length=600, description="DOFs for peaks.")


class CampbellRequest(AnalysisRequest):
    """Campbell diagram over an input-speed range (needs `teeth` on every gear)."""

    speed_min_rpm: Number = Field(100.0, description="Lowest input (first pinion) speed, rpm (> 0).")
    speed_max_rpm: Number = Field(8000.0, description="Highest input speed, rpm.")
    orders: list[int] = Field(
        default_factory=lambda: [1, 2, 3], min_length=1, max_length=20, description="Mesh orders 1..20."
    )
    n_points: int = Field(200, ge=2, le=5000, description="Speed points of the order lines.")


# ----------------------------------------------------------------------------- responses
class Health(BaseModel):
    status: Literal["ok"]
    version: str


class PresetInfo(BaseModel):
    name: str
    description: str
    gears: int
    meshes: int


class ModeModel(BaseModel):
    index: int
    frequency_hz: float
    symmetry: Literal["A", "B"] | None = Field(description="Type A (antisymmetric) / B (symmetric), or null.")
    kind: Literal["rigid", "bearing", "mesh"]
    mesh_energy_fraction: dict[str, float]
    kinetic_energy_by_gear: dict[str, float]
    kinetic_energy_by_dof: list[float]
    support_energy_by_dof: list[float]
    dominant_dofs: list[str]
    shape: list[float] = Field(description="Mass-normalised mode shape, in dof_names order.")


class ModesResponse(BaseModel):
    dof_names: list[str]
    gear_names: list[str]
    mesh_names: list[str]
    frequencies_hz: list[float]
    modes: list[ModeModel]


class SweepResponse(BaseModel):
    frequency_hz: list[float]
    rms_m: dict[str, list[float]] = Field(description="RMS (mean removed) per output DOF, m.")
    dynamic_factor: dict[str, list[float | None]] = Field(description="Max / static mesh force per mesh.")
    dte_rms_m: dict[str, list[float | None]] = Field(description="RMS dynamic transmission error per mesh, m.")
    mesh_force_rms_n: dict[str, list[float | None]] = Field(description="RMS dynamic mesh force per mesh, N.")
    static_mesh_force_n: dict[str, float]
    natural_frequencies_hz: list[float]
    harmonics: list[int] = Field(description="Harmonic count used at each frequency.")


class TimeHistoryResponse(BaseModel):
    f_mesh_hz: float
    method: str
    t_s: list[float]
    displacement_m: dict[str, list[float]]
    mesh_deflection_m: dict[str, list[float]] = Field(description="δ = Vᵀ X − e(t) per mesh, m.")
    mesh_force_n: dict[str, list[float]] = Field(description="k(t)·δ per mesh, N (positive: compression).")


class NonlinearBranchModel(BaseModel):
    rms_m: dict[str, list[float]] = Field(description="RMS (mean removed) per output DOF, m, ascending frequency.")
    dte_rms_m: dict[str, list[float | None]] = Field(description="RMS of the mesh deflection δ per mesh, m.")
    dynamic_factor: dict[str, list[float | None]] = Field(description="Largest / static mesh force per mesh.")
    loss_of_contact_fraction: dict[str, list[float | None]] = Field(
        description="Fraction of the time each mesh has its teeth apart, 0..1."
    )
    back_contact_fraction: dict[str, list[float | None]] = Field(
        description="Fraction of the time each mesh is in contact on the back flank, 0..1."
    )
    period_multiple: list[int] = Field(
        description="1: periodic at the mesh period; k = 2..8: subharmonic of k periods; 0: not periodic."
    )
    stable: list[bool] = Field(description="Every Floquet multiplier inside the unit circle (false if not periodic).")
    max_multiplier: list[float | None] = Field(description="Largest Floquet multiplier modulus (null if not periodic).")


class NonlinearSweepResponse(BaseModel):
    frequency_hz: list[float] = Field(description="Mesh frequencies, Hz, ascending (both branches).")
    steps_per_period: int
    static_mesh_force_n: dict[str, float]
    branches: dict[Direction, NonlinearBranchModel]


class TongueModel(BaseModel):
    ka_over_km: float
    f_low_hz: float
    f_high_hz: float
    max_spectral_radius: float
    origin: str = Field(description="Nearest candidate: 2·fi (principal), fi+fj (combination), /k for sub-harmonics.")
    origin_frequency_hz: float


class CandidateModel(BaseModel):
    origin: str
    frequency_hz: float


class StabilityResponse(BaseModel):
    frequency_hz: list[float]
    ka_over_km: list[float]
    spectral_radius: list[list[float]] = Field(description="One row per ka/km; > 1 means parametrically unstable.")
    tongues: list[TongueModel]
    candidates: list[CandidateModel]


class StudyResponse(BaseModel):
    parameter: str
    values: list[float]
    frequencies_hz: list[list[float]] = Field(description="Per value, the modes tracked by MAC from the first value.")
    sorted_frequencies_hz: list[list[float]]
    mac: list[list[float]]
    symmetry: list[list[Literal["A", "B"] | None]]
    kind: list[list[str]]
    peak_rms_m: dict[str, list[float | None]]
    peak_frequency_hz: dict[str, list[float | None]]
    max_dynamic_factor: dict[str, list[float | None]]


class CrossingModel(BaseModel):
    source: str
    order: int
    speed_rpm: float
    frequency_hz: float
    mode_index: int
    symmetry: Literal["A", "B"] | None
    kind: str
    mesh_energy_fraction: float
    excitation_n: float = Field(description="RMS mesh force this mode carries at that order there, N.")


class CampbellResponse(BaseModel):
    speed_rpm: list[float]
    natural_frequencies_hz: list[float]
    symmetry: list[Literal["A", "B"] | None]
    kind: list[str]
    mesh_order_hz: dict[str, list[float]]
    shaft_order_hz: dict[str, list[float]]
    crossings: list[CrossingModel]


class StaticResponseModel(BaseModel):
    dof_names: list[str]
    mesh_names: list[str]
    displacement_m: dict[str, float]
    mesh_deflection_m: dict[str, float]
    mesh_force_n: dict[str, float]
    torques_nm: dict[str, float]


class SystemCheckResponse(BaseModel):
    valid: Literal[True]
    dof_names: list[str]
    mesh_names: list[str]
    input_gears: list[str]
    torques_nm: dict[str, float]
    symmetric: bool = Field(description="Whether the stage has the 180° symmetry that defines classes A/B.")


class ErrorItem(BaseModel):
    loc: list[str | int]
    msg: str
    type: str
    input: Any = None


class ErrorResponse(BaseModel):
    detail: list[ErrorItem] | str
