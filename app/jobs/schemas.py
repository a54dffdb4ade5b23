"""Request and response models of the batch-job endpoints (units and ranges in the descriptions).

As elsewhere in the API, the models give types and shapes; the job spec itself is validated
once, by :class:`helidyn.batch.JobSpec`, whose errors name the field (``grid.nope``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field

from ..schemas import Number, SystemModel, _Strict

__all__ = [
    "AnalysesModel",
    "CaseResultModel",
    "JobCreated",
    "JobResultsModel",
    "JobSpecModel",
    "JobStatusModel",
    "RandomModel",
    "StabilityModel",
    "SweepModel",
]

PARAMETER_HELP = (
    "Parameter names: asymmetry, input_torque_nm, helix_angle_deg, damping_ratio, pressure_angle_deg, "
    "mean_stiffness_n_per_m, stiffness_amplitude_n_per_m, ka_over_km, te_amplitude_m, stiffness_phase_deg, "
    "te_phase_deg (all meshes), support_stiffness_n_per_m.x|y|z|wx|wy|u and support_scale (all gears), "
    "gears.<name>.<field> (gears.2.mass_kg) and meshes.<index>.<field> (meshes.0.psi_deg). "
    "An unknown name is refused at submission."
)

ParameterName = Annotated[str, Field(min_length=1, max_length=200)]
#: A parameter value: integers stay integers (gears.<name>.teeth), other numbers are finite floats.
ParameterValue = Annotated[int, Field(strict=True)] | Number
JobStatusName = Literal["queued", "running", "done", "failed", "cancelled", "interrupted"]


# ----------------------------------------------------------------------------- the spec
class SweepModel(_Strict):
    """A harmonic-balance sweep per case, reduced to its peaks (and optionally kept whole)."""

    f_min_hz: Number = Field(10.0, description="Lowest mesh frequency, Hz (> 0).")
    f_max_hz: Number = Field(5000.0, description="Highest mesh frequency, Hz (> f_min_hz).")
    n_points: int = Field(200, ge=1, le=20_000, description="Number of frequencies, 1..20000 (linear spacing).")
    outputs: list[str] | None = Field(
        None, min_length=1, max_length=600, description="DOF names (default: z2, u2, y2, wy2 or the first gear's)."
    )
    harmonics: int | None = Field(None, ge=1, le=32, description="Fixed harmonic count 1..32; default automatic.")
    curves: bool = Field(False, description="Keep each case's RMS curves per output (m); large.")


class StabilityModel(_Strict):
    """Floquet stability per case: the largest spectral radius over mesh frequency × ka/km."""

    ka_ratios: list[Number] = Field(
        min_length=1, max_length=200, description="Values of ka/km in [0, 1]; ka = ratio × km on every mesh."
    )
    f_min_hz: Number = Field(100.0, description="Lowest mesh frequency, Hz (> 0).")
    f_max_hz: Number = Field(10000.0, description="Highest mesh frequency, Hz (> f_min_hz).")
    n_points: int = Field(100, ge=1, le=2000, description="Number of frequencies, 1..2000.")
    steps_per_period: int = Field(32, ge=16, le=1024, description="Least integration steps per mesh period.")


class AnalysesModel(_Strict):
    """What to compute for every case."""

    modes: bool = Field(True, description="Natural frequencies (Hz) of the mean-stiffness system.")
    sweep: SweepModel | None = Field(None, description="A sweep per case (needed by peaks and dynamic_factor).")
    peaks: bool = Field(True, description="With a sweep: the largest RMS (m) per output and its frequency (Hz).")
    dynamic_factor: bool = Field(
        True, description="With a sweep: the largest dynamic factor per mesh and its frequency (Hz)."
    )
    stability: StabilityModel | None = Field(None, description="Floquet stability per case.")


class RandomModel(_Strict):
    """A random design: ``n`` samples, each parameter uniform in [low, high], from numpy's default_rng(seed)."""

    n: int = Field(ge=1, description="Number of samples (cases); at most the server's case limit (100000).")
    seed: int | None = Field(
        None, ge=0, le=2**63 - 1, description="Seed; chosen (and kept in the job's spec) when omitted."
    )
    ranges: dict[ParameterName, Annotated[list[Number], Field(min_length=2, max_length=2)]] = Field(
        min_length=1, max_length=64, description="[low, high] per parameter. " + PARAMETER_HELP
    )


class JobSpecModel(_Strict):
    """A batch job: a base system, its cases (exactly one of cases, grid, random) and the analyses per case."""

    name: str = Field("", max_length=200, description="A label.")
    base: SystemModel | None = Field(None, description="The base stage; omitted: the reference stage (Table 1).")
    cases: list[dict[ParameterName, ParameterValue]] | None = Field(
        None, min_length=1, description="Explicit cases: parameter overrides of the base. " + PARAMETER_HELP
    )
    grid: dict[ParameterName, Annotated[list[ParameterValue], Field(min_length=1)]] | None = Field(
        None,
        min_length=1,
        max_length=32,
        description="Full factorial of value lists (the last name varies fastest). " + PARAMETER_HELP,
    )
    random: RandomModel | None = Field(None, description="A uniform random design.")
    analyses: AnalysesModel = Field(
        default_factory=lambda: AnalysesModel.model_validate({}), description="What to compute per case."
    )


# ----------------------------------------------------------------------------- answers
class JobCreated(BaseModel):
    id: str
    status: JobStatusName
    total: int = Field(description="Number of cases.")


class JobStatusModel(BaseModel):
    id: str
    name: str
    status: JobStatusName = Field(
        description="queued, running, done, failed (the job itself, see error), cancelled, or interrupted "
        "(it was running when the server stopped; it resumes at the next start)."
    )
    done: int = Field(description="Cases computed.")
    failed: int = Field(description="Cases that recorded an error (done + failed = total when the job is done).")
    total: int
    created_at: str = Field(description="ISO 8601, UTC.")
    started_at: str | None
    finished_at: str | None
    error: str | None = Field(description="Why the job failed, if it did.")


class PeaksModel(BaseModel):
    rms_m: dict[str, float] | None = Field(None, description="Largest RMS (mean removed) per output, m.")
    frequency_hz: dict[str, float] | None = Field(None, description="Mesh frequency of that largest RMS, Hz.")
    dynamic_factor: dict[str, float | None] | None = Field(
        None, description="Largest dynamic factor per mesh (null without static load)."
    )
    dynamic_factor_frequency_hz: dict[str, float | None] | None = Field(
        None, description="Mesh frequency of that largest dynamic factor, Hz."
    )


class CurvesModel(BaseModel):
    rms_m: dict[str, list[float]] = Field(description="RMS per output at every sweep frequency, m.")


class StabilityResultModel(BaseModel):
    max_spectral_radius: float = Field(description="> 1: parametrically unstable somewhere on the grid.")
    frequency_hz: float
    ka_over_km: float
    unstable: bool
    unstable_fraction: float = Field(description="Share of the grid points with spectral radius > 1.")


class CaseResultModel(BaseModel):
    index: int = Field(description="0-based case number (grids vary their last name fastest).")
    parameters: dict[str, float] = Field(description="The overrides of this case.")
    status: Literal["done", "failed"]
    error: str | None = Field(description="Why the case failed (e.g. an invalid combination).")
    frequencies_hz: list[float] | None = Field(None, description="Natural frequencies, Hz (modes).")
    peaks: PeaksModel | None = None
    curves: CurvesModel | None = None
    stability: StabilityResultModel | None = None


class JobResultsModel(BaseModel):
    id: str
    status: JobStatusName
    done: int
    failed: int
    total: int
    offset: int = Field(description="Finished cases skipped before the first one listed.")
    cases: list[CaseResultModel] = Field(description="Finished cases so far, by index.")
