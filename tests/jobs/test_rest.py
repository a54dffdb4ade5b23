"""Batch jobs over REST: lifecycle, partial results, cancel, resume, idempotency, bad specs, limits, auth."""

from __future__ import annotations

import csv
import io
import sqlite3
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

import helidyn
from helidyn.batch import JobSpec, run_case
from tests.jobs.conftest import make_client, wait_for_status, wait_until

SWEEP = {"f_min_hz": 100.0, "f_max_hz": 4000.0, "n_points": 30, "outputs": ["z2", "y2"]}
FINAL = ("done", "failed", "cancelled", "interrupted")


def submit(client: TestClient, spec: dict[str, Any], **headers: str) -> dict[str, Any]:
    answer = client.post("/api/jobs", json=spec, headers=headers)
    assert answer.status_code == 202, answer.text
    body: dict[str, Any] = answer.json()
    return body


def results(client: TestClient, job_id: str, **params: Any) -> dict[str, Any]:
    answer = client.get(f"/api/jobs/{job_id}/results", params=params)
    assert answer.status_code == 200, answer.text
    body: dict[str, Any] = answer.json()
    return body


def expected_records(spec_data: dict[str, Any], indices: list[int]) -> list[dict[str, Any]]:
    """The cases computed here, by direct library calls."""
    spec = JobSpec.from_dict(spec_data)
    return [
        {"index": i, "parameters": spec.case(i), **run_case(spec.base, spec.case(i), spec.analyses)} for i in indices
    ]


def big_spec(n: int, seed: int = 3) -> dict[str, Any]:
    ranges = {"asymmetry": [0.0, 0.3], "helix_angle_deg": [15.0, 35.0]}
    return {"random": {"n": n, "seed": seed, "ranges": ranges}, "analyses": {"sweep": {"n_points": 200}}}


def test_lifecycle_with_a_failing_case(client: TestClient) -> None:
    spec = {
        "name": "lifecycle",
        "base": helidyn.three_pinion_stage().to_dict(),
        "cases": [
            {"input_torque_nm": 800},
            {"helix_angle_deg": 25.0, "gears.2.mass_kg": 5.0},
            {"damping_ratio": 1.5},
            {},
        ],
        "analyses": {"sweep": {**SWEEP, "outputs": ["z2", "u2"]}},
    }
    created = submit(client, spec)
    assert created["status"] == "queued" and created["total"] == 4 and len(created["id"]) == 32
    job = wait_for_status(client, created["id"], FINAL)
    assert job["status"] == "done"
    assert (job["done"], job["failed"], job["total"]) == (3, 1, 4)
    assert job["name"] == "lifecycle" and job["started_at"] and job["finished_at"] and job["error"] is None
    body = results(client, created["id"])
    assert body["cases"] == expected_records(spec, [0, 1, 2, 3])
    assert body["cases"][2]["status"] == "failed" and "damping_ratio" in body["cases"][2]["error"]
    assert body["cases"][1]["parameters"] == {"helix_angle_deg": 25.0, "gears.2.mass_kg": 5.0}
    listed = client.get("/api/jobs").json()
    assert [j["id"] for j in listed] == [created["id"]] and listed[0] == job
    assert client.get("/api/jobs", params={"status": "running"}).json() == []
    canonical = client.get(f"/api/jobs/{created['id']}/spec").json()
    assert JobSpec.from_dict(canonical).to_dict() == JobSpec.from_dict(spec).to_dict()


def test_results_as_csv_and_pages(client: TestClient) -> None:
    spec = {"grid": {"asymmetry": [0.0, 0.1, 0.2], "helix_angle_deg": [20, 30]}, "analyses": {"sweep": SWEEP}}
    job_id = submit(client, spec)["id"]
    wait_for_status(client, job_id, FINAL)
    answer = client.get(f"/api/jobs/{job_id}/results", params={"format": "csv"})
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(answer.text)))
    expected = expected_records(spec, list(range(6)))
    assert [int(r["index"]) for r in rows] == list(range(6))
    for row, record in zip(rows, expected, strict=True):
        assert float(row["helix_angle_deg"]) == record["parameters"]["helix_angle_deg"]
        assert float(row["peak_rms_z2_m"]) == record["peaks"]["rms_m"]["z2"]
        assert float(row["peak_frequency_y2_hz"]) == record["peaks"]["frequency_hz"]["y2"]
        assert float(row["max_dynamic_factor_3-2"]) == record["peaks"]["dynamic_factor"]["3-2"]
        assert float(row["mode_18_frequency_hz"]) == record["frequencies_hz"][17]
    page = results(client, job_id, offset=2, limit=3)
    assert page["offset"] == 2 and [c["index"] for c in page["cases"]] == [2, 3, 4]
    assert results(client, job_id, offset=10)["cases"] == []


def test_partial_results_while_running_then_cancel_and_resume(client: TestClient, tmp_path: Path) -> None:
    spec = big_spec(600)
    job_id = submit(client, spec)["id"]

    def partial() -> dict[str, Any] | None:
        body = results(client, job_id)
        return body if body["status"] == "running" and 0 < len(body["cases"]) < 600 else None

    body = wait_until(partial)
    assert body["done"] + body["failed"] == len(body["cases"])  # one snapshot
    indices = [case["index"] for case in body["cases"]]
    assert indices == sorted(set(indices))
    some = body["cases"][:3]
    assert some == expected_records(spec, [c["index"] for c in some])

    answer = client.delete(f"/api/jobs/{job_id}")
    assert answer.status_code == 200 and answer.json()["status"] == "cancelled"
    assert answer.json()["finished_at"] is not None
    assert client.delete(f"/api/jobs/{job_id}").status_code == 200  # cancelling twice is harmless

    # No case is added once the job thread has seen the cancellation.
    wait_until(lambda: job_id not in client.app.state.jobs.runner.running())  # type: ignore[attr-defined]
    stopped = client.get(f"/api/jobs/{job_id}").json()
    assert stopped["status"] == "cancelled" and stopped["done"] < 600
    assert len(results(client, job_id)["cases"]) == stopped["done"] + stopped["failed"]

    answer = client.post(f"/api/jobs/{job_id}/resume")
    assert answer.status_code == 202 and answer.json()["status"] == "queued"
    job = wait_for_status(client, job_id, FINAL)
    assert job["status"] == "done" and job["done"] + job["failed"] == 600
    cases = results(client, job_id)["cases"]
    assert [c["index"] for c in cases] == list(range(600))
    check = [0, 299, 599, *(c["index"] for c in some)]
    assert [cases[i] for i in check] == expected_records(spec, check)
    # The resumed run computed only what the first one had not: two runs, each case stored once, and
    # every case of the first run's snapshot still from that run.
    with sqlite3.connect(tmp_path / "jobs.sqlite3") as db:
        runs = dict(db.execute("SELECT idx, run FROM cases WHERE job_id = ?", (job_id,)).fetchall())
        assert db.execute("SELECT runs FROM jobs WHERE id = ?", (job_id,)).fetchone()[0] == 2
    assert len(runs) == 600 and all(runs[i] == 1 for i in indices)
    assert client.post(f"/api/jobs/{job_id}/resume").status_code == 409  # done
    assert client.delete(f"/api/jobs/{job_id}").status_code == 409


def test_idempotent_post(client: TestClient) -> None:
    spec = {"cases": [{"asymmetry": 0.1}]}
    first = submit(client, spec, **{"Idempotency-Key": "retry-1"})
    again = client.post("/api/jobs", json=spec, headers={"Idempotency-Key": "retry-1"})
    assert again.status_code == 202 and again.json()["id"] == first["id"]
    assert again.headers["Idempotent-Replayed"] == "true"
    other = client.post("/api/jobs", json={"cases": [{"asymmetry": 0.2}]}, headers={"Idempotency-Key": "retry-1"})
    assert other.status_code == 409 and first["id"] in other.json()["detail"]
    fresh = submit(client, spec)
    assert fresh["id"] != first["id"]
    assert len(client.get("/api/jobs").json()) == 2


@pytest.mark.parametrize(
    ("spec", "loc", "name"),
    [
        ({"grid": {"helix_angle_deg": [20.0], "nope": [1.0]}}, ["body", "grid", "nope"], "nope"),
        (
            {"cases": [{"asymmetry": 0.1}, {"gears.2.mas_kg": 1.0}]},
            ["body", "cases", 1, "gears", "2", "mas_kg"],
            "mas_kg",
        ),
        ({"random": {"n": 3, "ranges": {"meshes.5.psi_deg": [0, 1]}}}, ["body", "random", "ranges"], "meshes.5"),
        ({"cases": [{}], "analyses": {"sweep": {"outputs": ["q9"]}}}, ["body", "analyses", "sweep", "outputs"], "q9"),
        ({"cases": [{}], "grid": {"asymmetry": [0.1]}}, ["body", "cases"], "exactly one"),
    ],
)
def test_bad_specs_are_refused_naming_the_field(
    client: TestClient, spec: dict[str, Any], loc: list[Any], name: str
) -> None:
    answer = client.post("/api/jobs", json=spec)
    assert answer.status_code == 422, answer.text
    item = answer.json()["detail"][0]
    assert item["loc"][: len(loc)] == loc
    assert name in item["msg"]
    assert client.get("/api/jobs").json() == []


def test_schema_errors_and_unknown_jobs(client: TestClient) -> None:
    answer = client.post("/api/jobs", json={"grid": {"asymmetry": ["high"]}})
    assert answer.status_code == 422 and answer.json()["detail"][0]["loc"][:3] == ["body", "grid", "asymmetry"]
    answer = client.post("/api/jobs", content=b"{nope", headers={"content-type": "application/json"})
    assert answer.status_code in (400, 422)
    for method, path in [
        ("GET", "/api/jobs/nope"),
        ("GET", "/api/jobs/nope/results"),
        ("GET", "/api/jobs/nope/spec"),
        ("DELETE", "/api/jobs/nope"),
        ("POST", "/api/jobs/nope/resume"),
    ]:
        assert client.request(method, path).status_code == 404, (method, path)
    assert client.get("/api/jobs/nope/results", params={"format": "xml"}).status_code == 422


def test_limits(tmp_path: Path) -> None:
    with make_client(tmp_path, max_job_cases=50, max_queued_jobs=1, max_result_bytes=200_000) as client:
        answer = client.post("/api/jobs", json={"grid": {"asymmetry": [0.0] * 10, "helix_angle_deg": [20.0] * 6}})
        assert answer.status_code == 413 and "60 cases" in answer.json()["detail"]
        curves = {"random": {"n": 50, "ranges": {"asymmetry": [0, 0.2]}}, "analyses": {"sweep": {"curves": True}}}
        answer = client.post("/api/jobs", json=curves)
        assert answer.status_code == 413 and "MB" in answer.json()["detail"]
        answer = client.post(
            "/api/jobs", json={"cases": [{}], "analyses": {"stability": {"ka_ratios": [0.1], "f_min_hz": 1.0}}}
        )
        assert answer.status_code == 422 and answer.json()["detail"][0]["loc"][-1] == "f_min_hz"
        job_id = submit(client, big_spec(50))["id"]
        answer = client.post("/api/jobs", json={"cases": [{}]})
        assert answer.status_code == 429 and answer.headers["Retry-After"]
        client.delete(f"/api/jobs/{job_id}")
        assert client.post("/api/jobs", json={"cases": [{}]}).status_code == 202


def test_token_protects_submit_cancel_and_resume(tmp_path: Path) -> None:
    with make_client(tmp_path, api_token="s3cret") as client:
        spec = {"cases": [{}]}
        assert client.post("/api/jobs", json=spec).status_code == 401
        good = {"Authorization": "Bearer s3cret"}
        job_id = client.post("/api/jobs", json=spec, headers=good).json()["id"]
        assert client.get(f"/api/jobs/{job_id}").status_code == 200  # reading needs no token
        assert client.delete(f"/api/jobs/{job_id}").status_code == 401
        assert client.post(f"/api/jobs/{job_id}/resume", headers={"Authorization": "Bearer nope"}).status_code == 401
        wait_for_status(client, job_id, FINAL)
        assert client.delete(f"/api/jobs/{job_id}", headers=good).status_code == 409


def test_a_stopped_server_interrupts_its_jobs_and_resume_continues_them(tmp_path: Path) -> None:
    spec = big_spec(400, seed=5)
    with make_client(tmp_path) as client:
        job_id = submit(client, spec)["id"]
        wait_until(lambda: client.get(f"/api/jobs/{job_id}").json()["done"] > 0)
    # The lifespan ended while the job was running (or just after it finished).
    with make_client(tmp_path) as client:  # resume_jobs is off in a bare Settings
        job = client.get(f"/api/jobs/{job_id}").json()
        if job["status"] != "done":
            assert job["status"] == "interrupted"
            before = job["done"] + job["failed"]
            assert client.post(f"/api/jobs/{job_id}/resume").status_code == 202
            job = wait_for_status(client, job_id, FINAL)
            assert before < 400
        assert job["status"] == "done" and job["done"] + job["failed"] == 400
        cases = results(client, job_id)["cases"]
        assert [c["index"] for c in cases] == list(range(400))
        assert [cases[i] for i in (0, 123, 399)] == expected_records(spec, [0, 123, 399])


def test_interrupted_jobs_resume_by_themselves_when_the_settings_say_so(tmp_path: Path) -> None:
    spec = big_spec(300, seed=9)
    with make_client(tmp_path) as client:
        job_id = submit(client, spec)["id"]
        wait_until(lambda: client.get(f"/api/jobs/{job_id}").json()["done"] > 0)
    with make_client(tmp_path, resume_jobs=True) as client:
        job = wait_for_status(client, job_id, FINAL)
        assert job["status"] == "done" and job["done"] + job["failed"] == 300
        assert [c["index"] for c in results(client, job_id)["cases"]] == list(range(300))
