"""Analysis endpoints: parse, call helidyn in a worker thread, serialise."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

import helidyn
from helidyn import ModelError
from helidyn.response import as_frequencies, default_outputs, linear_frequencies

from ..schemas import (
    CampbellRequest,
    CampbellResponse,
    ErrorResponse,
    ModesRequest,
    ModesResponse,
    NonlinearSweepRequest,
    NonlinearSweepResponse,
    StabilityRequest,
    StabilityResponse,
    StaticRequest,
    StaticResponseModel,
    StudyRequest,
    StudyResponse,
    SweepRequest,
    SweepResponse,
    SystemCheckResponse,
    TimeHistoryRequest,
    TimeHistoryResponse,
)
from .common import computer, settings, system_of

router = APIRouter(prefix="/api", tags=["analyses"])

ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorResponse, "description": "The body could not be read as JSON."},
    413: {"model": ErrorResponse, "description": "The body exceeds the size limit (1 MB by default)."},
    422: {"model": ErrorResponse, "description": "Invalid input; `loc` names the field."},
    503: {"model": ErrorResponse, "description": "The computation exceeded the time limit."},
}


def _frequencies(body: SweepRequest | StabilityRequest | NonlinearSweepRequest) -> list[float]:
    """The request's explicit ``frequencies_hz`` (validated), else ``n_points`` from ``f_min_hz`` to ``f_max_hz``."""
    if body.frequencies_hz is not None:
        return as_frequencies(body.frequencies_hz).tolist()
    return linear_frequencies(body.f_min_hz, body.f_max_hz, body.n_points).tolist()


@router.post("/modes", response_model=ModesResponse, responses=ERRORS, summary="Natural frequencies and modes")
async def modes(body: ModesRequest, request: Request) -> JSONResponse:
    """Modal analysis of the mean-stiffness system: frequencies (Hz, ascending), mass-normalised shapes,
    class A/B, kind (rigid/bearing/mesh) and energy fractions per mode."""

    def work(progress: Any) -> dict[str, Any]:
        return helidyn.modal_analysis(system_of(body)).to_dict()

    return JSONResponse(await computer(request).run(work))


@router.post("/sweep", response_model=SweepResponse, responses=ERRORS, summary="Harmonic-balance sweep")
async def sweep(body: SweepRequest, request: Request) -> JSONResponse:
    """RMS response (mean removed, m) of the chosen DOFs, dynamic factor, dynamic transmission error and
    mesh-force RMS per mesh, over mesh frequencies: `frequencies_hz`, or `n_points` from `f_min_hz` to
    `f_max_hz`."""
    limits = settings(request)

    def work(progress: Any) -> dict[str, Any]:
        system = system_of(body)
        frequencies = _frequencies(body)
        if len(frequencies) > limits.max_sweep_points:
            raise ModelError(
                f"at most {limits.max_sweep_points} frequencies per request, got {len(frequencies)}",
                field="frequencies_hz",
                value=len(frequencies),
            )
        outputs = body.outputs or list(default_outputs(system))
        for name in outputs:
            system.dof_index(name)
        result = helidyn.forced_response(
            system, frequencies, harmonics=body.harmonics, progress=progress, chunk_size=1024
        )
        return result.to_dict(outputs)

    return JSONResponse(await computer(request).run(work))


@router.post(
    "/nonlinear-sweep",
    response_model=NonlinearSweepResponse,
    responses=ERRORS,
    summary="Sweep with tooth separation and backlash",
)
async def nonlinear_sweep(body: NonlinearSweepRequest, request: Request) -> JSONResponse:
    """Periodic steady states by time integration with backlash (teeth may separate and hit the back flank),
    over mesh frequencies swept up and/or down, each point continued from the previous one: per branch the
    RMS of the chosen DOFs (m), per mesh the RMS of δ, dynamic factor, loss-of-contact and back-contact
    fractions, and per point the period multiple (0: not periodic) and Floquet stability.  `backlash_m`
    sets every mesh's backlash; without it each mesh keeps its own.  About 10–200 ms per point, more where
    the motion is not periodic."""
    limits = settings(request)

    def work(progress: Any) -> dict[str, Any]:
        system = system_of(body)
        if body.backlash_m is not None:
            system = system.with_meshes(backlash_m=body.backlash_m)
        frequencies = _frequencies(body)
        points = len(frequencies) * len(set(body.directions))
        if points > limits.max_nonlinear_points:
            raise ModelError(
                f"at most {limits.max_nonlinear_points} frequencies × directions per request, got "
                f"{len(frequencies)} × {len(set(body.directions))} = {points}",
                field="frequencies_hz" if body.frequencies_hz is not None else "n_points",
                value=len(frequencies),
            )
        outputs = body.outputs or list(default_outputs(system))
        for name in outputs:
            system.dof_index(name)
        if not system.damping_ratio > 0:
            raise ModelError(
                "a nonlinear steady state needs damping: damping_ratio must be > 0",
                field="system.damping_ratio",
                value=system.damping_ratio,
            )
        result = helidyn.nonlinear_sweep(
            system, frequencies, directions=body.directions, steps_per_period=body.steps_per_period, progress=progress
        )
        return result.to_dict(outputs)

    return JSONResponse(await computer(request).run(work))


@router.post(
    "/time-history", response_model=TimeHistoryResponse, responses=ERRORS, summary="Periodic steady state in time"
)
async def time_history(body: TimeHistoryRequest, request: Request) -> JSONResponse:
    """DOF displacements, mesh deflections δ and mesh forces over `periods` mesh periods of the steady state,
    by harmonic balance or by time integration (shooting)."""
    limits = settings(request)

    def work(progress: Any) -> dict[str, Any]:
        system = system_of(body)
        samples = body.periods * body.samples_per_period
        if samples > limits.max_time_samples:
            raise ModelError(
                f"periods x samples_per_period must be at most {limits.max_time_samples}, got {samples}",
                field="samples_per_period",
                value=body.samples_per_period,
            )
        outputs = body.outputs or list(default_outputs(system))
        for name in outputs:
            system.dof_index(name)
        if body.method == "shooting":
            f_mesh_hz = float(as_frequencies(body.f_mesh_hz, "f_mesh_hz")[0])
            top_hz = float(helidyn.modal_analysis(system).frequencies_hz[-1])
            cycles = top_hz / f_mesh_hz * body.periods
            if cycles > limits.max_shooting_cycles:
                raise ModelError(
                    f"time integration over {body.periods} period(s) at {body.f_mesh_hz:g} Hz spans {cycles:.0f} "
                    f"cycles of the highest mode ({top_hz:.0f} Hz), more than {limits.max_shooting_cycles}; "
                    "raise f_mesh_hz or use method 'harmonic-balance'",
                    field="f_mesh_hz",
                    value=body.f_mesh_hz,
                )
            history = helidyn.simulate(
                system,
                body.f_mesh_hz,
                periods=body.periods,
                samples_per_period=body.samples_per_period,
                progress=progress,
            )
        else:
            response = helidyn.forced_response(system, [body.f_mesh_hz])
            history = response.time_history(
                body.f_mesh_hz, periods=body.periods, samples_per_period=body.samples_per_period
            )
        return history.to_dict(outputs)

    return JSONResponse(await computer(request).run(work))


@router.post("/stability", response_model=StabilityResponse, responses=ERRORS, summary="Floquet stability map")
async def stability(body: StabilityRequest, request: Request) -> JSONResponse:
    """Spectral radius of the monodromy matrix over one mesh period, over the elastic modes, on a grid of
    mesh frequencies × ka/km (ka = ratio × km on every mesh); > 1 means parametrically unstable.  Unstable
    intervals come labelled by their likely origin (2·fi/k or (fi + fj)/k)."""
    limits = settings(request)

    def work(progress: Any) -> dict[str, Any]:
        system = system_of(body)
        frequencies = _frequencies(body)
        cells = len(frequencies) * len(body.ka_ratios)
        if cells > limits.max_stability_cells:
            raise ModelError(
                f"at most {limits.max_stability_cells} grid cells (frequencies × ka_ratios) per request, got {cells}",
                field="ka_ratios",
                value=len(body.ka_ratios),
            )
        top_hz = float(helidyn.modal_analysis(system).frequencies_hz[-1])
        cycles = top_hz / min(frequencies)
        if cycles > limits.max_shooting_cycles / 20:
            raise ModelError(
                f"the lowest mesh frequency {min(frequencies):g} Hz needs {cycles:.0f} cycles of the highest mode "
                f"({top_hz:.0f} Hz) per period; raise it",
                field="frequencies_hz" if body.frequencies_hz is not None else "f_min_hz",
                value=min(frequencies),
            )
        result = helidyn.floquet_stability(system, frequencies, body.ka_ratios, steps_per_period=body.steps_per_period)
        return result.to_dict()

    return JSONResponse(await computer(request).run(work))


@router.post("/study", response_model=StudyResponse, responses=ERRORS, summary="One-parameter study")
async def study(body: StudyRequest, request: Request) -> JSONResponse:
    """Vary one parameter: natural frequencies with the modes tracked by MAC through crossings and veering,
    and with `analyses` containing "peaks", the largest RMS per output and dynamic factor per mesh."""

    def work(progress: Any) -> dict[str, Any]:
        system = system_of(body)
        frequencies = linear_frequencies(body.f_min_hz, body.f_max_hz, body.n_points)
        if "peaks" in body.analyses and len(body.values) * body.n_points > 200_000:
            raise ModelError("values × n_points must be at most 200000", field="n_points", value=body.n_points)
        result = helidyn.study(
            system,
            body.parameter,
            body.values,
            analyses=body.analyses,
            frequencies_hz=frequencies,
            outputs=body.outputs,
            progress=progress,
        )
        return result.to_dict()

    return JSONResponse(await computer(request).run(work))


@router.post("/campbell", response_model=CampbellResponse, responses=ERRORS, summary="Campbell diagram")
async def campbell(body: CampbellRequest, request: Request) -> JSONResponse:
    """Natural frequencies against input speed with mesh orders k·N·n/60 and shaft orders; the crossings,
    ranked by the mesh force the crossing mode carries there (zero for modes no mesh excites)."""

    def work(progress: Any) -> dict[str, Any]:
        diagram = helidyn.campbell(
            system_of(body), body.speed_min_rpm, body.speed_max_rpm, orders=body.orders, n_points=body.n_points
        )
        return diagram.to_dict()

    return JSONResponse(await computer(request).run(work))


@router.post("/static", response_model=StaticResponseModel, responses=ERRORS, summary="Static mesh forces")
async def static(body: StaticRequest, request: Request) -> JSONResponse:
    """Static deflections under the torques and the mean mesh stiffness; mesh forces along the line of action
    (positive: compression) and the torque on every gear."""

    def work(progress: Any) -> dict[str, Any]:
        return helidyn.static_response(system_of(body)).to_dict()

    return JSONResponse(await computer(request).run(work))


@router.post("/system/check", response_model=SystemCheckResponse, responses=ERRORS, summary="Validate a system")
async def check(body: StaticRequest, request: Request) -> JSONResponse:
    """Validate a system (and asymmetry) without analysing it; answers its DOF names, meshes and torques."""

    def work(progress: Any) -> dict[str, Any]:
        system = system_of(body)
        return {
            "valid": True,
            "dof_names": list(system.dof_names),
            "mesh_names": list(system.mesh_names),
            "input_gears": list(system.input_gears),
            "torques_nm": system.torques_nm(),
            "symmetric": system.assembly.symmetry_perm is not None,
        }

    return JSONResponse(await computer(request).run(work))
