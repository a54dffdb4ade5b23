"""Batch jobs: submit, follow, read results (JSON or CSV), cancel, resume.

The routes translate only: the spec is validated by :class:`helidyn.batch.JobSpec`, the
jobs are kept by :mod:`helidyn_app.jobs` (SQLite) and run in the background.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from collections.abc import Iterator
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Header, HTTPException, Query, Request
from fastapi.responses import JSONResponse, StreamingResponse

import helidyn
from helidyn import ModelError
from helidyn.batch import JobSpec, csv_header, csv_row

from ..jobs import JobService
from ..jobs.schemas import JobCreated, JobResultsModel, JobSpecModel, JobStatusModel
from ..jobs.store import ACTIVE, RESUMABLE, IdempotencyConflictError
from ..schemas import ErrorResponse
from ..settings import Settings
from .common import require_token, settings

__all__ = ["router"]

router = APIRouter(prefix="/api", tags=["jobs"])

#: Bytes per stored number, roughly (JSON text with keys), for the result-size limit.
BYTES_PER_VALUE = 24


def _error(description: str) -> dict[str, Any]:
    return {"model": ErrorResponse, "description": description}


UNAUTHORIZED: dict[int | str, dict[str, Any]] = {
    401: _error("A bearer token is required (when HELIDYN_API_TOKEN is set).")
}
NOT_FOUND: dict[int | str, dict[str, Any]] = {404: _error("No job with that id.")}


def jobs(request: Request) -> JobService:
    service: JobService = request.app.state.jobs
    return service


def _job_or_404(service: JobService, job_id: str) -> dict[str, Any]:
    job = service.store.get(job_id)
    if job is None:
        raise HTTPException(status_code=404, detail=f"no job {job_id!r}")
    return job.to_dict()


def _check_limits(spec: JobSpec, limits: Settings) -> None:
    """Service limits beyond the spec's own validity: 413 for size, 422 (naming the field) for cost per case."""
    if spec.total > limits.max_job_cases:
        raise HTTPException(
            status_code=413, detail=f"the job has {spec.total} cases, more than the limit of {limits.max_job_cases}"
        )
    size = spec.total * spec.values_per_case() * BYTES_PER_VALUE
    if size > limits.max_result_bytes:
        raise HTTPException(
            status_code=413,
            detail=f"the results would take about {size / 1e6:.0f} MB, more than the limit of "
            f"{limits.max_result_bytes / 1e6:.0f} MB; ask for fewer cases or no curves",
        )
    sweep = spec.analyses.sweep
    if sweep is not None and sweep.n_points > limits.max_sweep_points:
        raise ModelError(
            f"at most {limits.max_sweep_points} sweep frequencies per case, got {sweep.n_points}",
            field="analyses.sweep.n_points",
            value=sweep.n_points,
        )
    stability = spec.analyses.stability
    if stability is not None:
        cells = stability.n_points * len(stability.ka_ratios)
        if cells > limits.max_stability_cells:
            raise ModelError(
                f"at most {limits.max_stability_cells} stability grid cells per case, got {cells}",
                field="analyses.stability.n_points",
                value=stability.n_points,
            )
        top_hz = float(helidyn.modal_analysis(spec.base).frequencies_hz[-1])
        cycles = top_hz / stability.f_min_hz
        if cycles > limits.max_shooting_cycles / 20:
            raise ModelError(
                f"the lowest mesh frequency {stability.f_min_hz:g} Hz needs {cycles:.0f} cycles of the highest mode "
                f"({top_hz:.0f} Hz) per period; raise it",
                field="analyses.stability.f_min_hz",
                value=stability.f_min_hz,
            )


@router.post(
    "/jobs",
    status_code=202,
    response_model=JobCreated,
    dependencies=[Depends(require_token)],
    responses={
        400: _error("The body could not be read as JSON."),
        **UNAUTHORIZED,
        409: _error("The Idempotency-Key was used before with a different spec."),
        413: _error("The body, the number of cases or the expected results exceed a limit."),
        422: _error("Invalid spec; `loc` and `msg` name the field, e.g. an unknown parameter name."),
        429: _error("Too many jobs are queued or running; retry later."),
    },
    summary="Submit a batch job",
)
def submit(
    body: JobSpecModel,
    request: Request,
    idempotency_key: Annotated[
        str | None,
        Header(
            alias="Idempotency-Key",
            max_length=200,
            description="Any unique string: a retried POST with the same key and spec returns the same job.",
        ),
    ] = None,
) -> JSONResponse:
    """Queue a job of cases (an explicit `cases` list, a full-factorial `grid` or a `random` design) on a base
    system, each running the `analyses`: natural frequencies, a sweep reduced to peaks (max RMS per output and
    its frequency, max dynamic factor per mesh) and Floquet stability.  Answers 202 with the job id; follow it at
    `GET /api/jobs/{id}`, read results at `GET /api/jobs/{id}/results`.  Cases that fail record their error; the
    job goes on."""
    service = jobs(request)
    limits = settings(request)
    data = body.model_dump(exclude_none=True)
    if "base" in data:
        data["base"] = body.base.model_dump() if body.base is not None else None
    spec = JobSpec.from_dict(data, max_cases=None)
    _check_limits(spec, limits)
    request_hash = hashlib.sha256(body.model_dump_json().encode()).hexdigest()
    replay = idempotency_key is not None and service.store.has_key(idempotency_key)
    if not replay and service.store.count(ACTIVE) >= limits.max_queued_jobs:
        raise HTTPException(
            status_code=429,
            detail=f"{limits.max_queued_jobs} jobs are queued or running; retry later",
            headers={"Retry-After": "30"},
        )
    try:
        job, created = service.store.create(
            spec.to_json(), spec.total, name=spec.name, idempotency_key=idempotency_key, request_hash=request_hash
        )
    except IdempotencyConflictError as error:
        raise HTTPException(status_code=409, detail=str(error)) from None
    if created:
        service.ensure_started()
    headers = {"Location": f"/api/jobs/{job.id}"}
    if not created:
        headers["Idempotent-Replayed"] = "true"
    return JSONResponse({"id": job.id, "status": job.status, "total": job.total}, status_code=202, headers=headers)


@router.get("/jobs", response_model=list[JobStatusModel], summary="List jobs")
def list_jobs(
    request: Request,
    status: Annotated[
        Literal["queued", "running", "done", "failed", "cancelled", "interrupted"] | None,
        Query(description="Only jobs with this status."),
    ] = None,
    limit: Annotated[int, Query(ge=1, le=1000, description="At most this many, newest first.")] = 100,
) -> list[dict[str, Any]]:
    return [job.to_dict() for job in jobs(request).store.jobs(limit=limit, status=status)]


@router.get("/jobs/{job_id}", response_model=JobStatusModel, responses=NOT_FOUND, summary="A job's progress")
def job_status(job_id: str, request: Request) -> dict[str, Any]:
    """Status and counts: `done` cases computed, `failed` cases that recorded an error, of `total`."""
    return _job_or_404(jobs(request), job_id)


@router.get("/jobs/{job_id}/spec", response_model=JobSpecModel, responses=NOT_FOUND, summary="A job's spec")
def job_spec(job_id: str, request: Request) -> dict[str, Any]:
    """The canonical spec the job runs: defaults filled in, the base system in full, the random seed fixed."""
    text = jobs(request).store.spec(job_id)
    if text is None:
        raise HTTPException(status_code=404, detail=f"no job {job_id!r}")
    data: dict[str, Any] = json.loads(text)
    return data


def _json_results(job: dict[str, Any], rows: Iterator[str], offset: int) -> Iterator[bytes]:
    head = {key: job[key] for key in ("id", "status", "done", "failed", "total")}
    head["offset"] = offset
    yield (json.dumps(head)[:-1] + ',"cases":[').encode()
    batch: list[str] = []
    first = True
    for text in rows:
        batch.append(text)
        if len(batch) >= 256:
            yield (("" if first else ",") + ",".join(batch)).encode()
            batch, first = [], False
    if batch:
        yield (("" if first else ",") + ",".join(batch)).encode()
    yield b"]}"


def _csv_results(spec: JobSpec, rows: Iterator[str]) -> Iterator[bytes]:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(csv_header(spec))
    for number, text in enumerate(rows):
        writer.writerow(csv_row(spec, json.loads(text)))
        if number % 256 == 255:
            yield buffer.getvalue().encode()
            buffer.seek(0)
            buffer.truncate()
    yield buffer.getvalue().encode()


@router.get(
    "/jobs/{job_id}/results",
    response_model=JobResultsModel,
    responses={
        200: {
            "content": {"text/csv": {"schema": {"type": "string"}}},
            "description": "JSON (`format=json`) or CSV (`format=csv`: one row per case, units in the column names).",
        },
        **NOT_FOUND,
        422: _error("Invalid query parameters."),
    },
    summary="A job's finished cases so far",
)
def job_results(
    job_id: str,
    request: Request,
    format: Annotated[Literal["json", "csv"], Query(description="json or csv.")] = "json",
    offset: Annotated[int, Query(ge=0, le=10**9, description="Skip this many finished cases (by index).")] = 0,
    limit: Annotated[int | None, Query(ge=1, le=10**9, description="At most this many cases.")] = None,
) -> StreamingResponse:
    """Every case finished so far, by index: its parameters, status, error and results (SI units).  The counts
    and the cases come from one consistent snapshot."""
    service = jobs(request)
    try:
        job, rows = service.store.read_results(job_id, offset=offset, limit=limit)
    except KeyError:
        raise HTTPException(status_code=404, detail=f"no job {job_id!r}") from None
    if format == "csv":
        text = service.store.spec(job_id)
        assert text is not None
        spec = JobSpec.from_dict(json.loads(text), max_cases=None)
        return StreamingResponse(
            _csv_results(spec, rows),
            media_type="text/csv; charset=utf-8",
            headers={"Content-Disposition": f'attachment; filename="job-{job_id}.csv"'},
        )
    return StreamingResponse(_json_results(job.to_dict(), rows, offset), media_type="application/json")


@router.delete(
    "/jobs/{job_id}",
    response_model=JobStatusModel,
    dependencies=[Depends(require_token)],
    responses={**UNAUTHORIZED, **NOT_FOUND, 409: _error("The job is done or failed: nothing to cancel.")},
    summary="Cancel a job",
)
def cancel(job_id: str, request: Request) -> dict[str, Any]:
    """Stop a queued, running or interrupted job; its finished cases stay readable (and `resume` continues it)."""
    service = jobs(request)
    current = _job_or_404(service, job_id)
    if current["status"] in ("done", "failed"):
        raise HTTPException(status_code=409, detail=f"job {job_id} is {current['status']}: nothing to cancel")
    job = service.runner.cancel(job_id)
    assert job is not None
    return job.to_dict()


@router.post(
    "/jobs/{job_id}/resume",
    status_code=202,
    response_model=JobStatusModel,
    dependencies=[Depends(require_token)],
    responses={
        **UNAUTHORIZED,
        **NOT_FOUND,
        409: _error("Only interrupted, cancelled or failed jobs can be resumed."),
    },
    summary="Resume a job",
)
def resume(job_id: str, request: Request) -> JSONResponse:
    """Queue an interrupted, cancelled or failed job again; only its unfinished cases are computed."""
    service = jobs(request)
    current = _job_or_404(service, job_id)
    if not service.runner.resume(job_id):
        raise HTTPException(
            status_code=409,
            detail=f"job {job_id} is {current['status']}; only {', '.join(RESUMABLE)} jobs can be resumed",
        )
    service.ensure_started()
    return JSONResponse(_job_or_404(service, job_id), status_code=202)
