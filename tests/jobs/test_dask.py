"""The Dask executor on a LocalCluster of 2 workers: the same results as the local pool; a lost worker."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from helidyn.batch import DaskExecutor, JobSpec, LocalExecutor, run_case, run_job
from tests.jobs.conftest import make_client, wait_for_status

distributed = pytest.importorskip("distributed")

SPEC = {
    "random": {"n": 160, "seed": 42, "ranges": {"asymmetry": [0.0, 0.3], "support_stiffness_n_per_m.y": [1e8, 3e8]}},
    "analyses": {"sweep": {"n_points": 150, "outputs": ["z2", "u2", "y2", "wy2"]}},
}


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as local_cluster:
        yield local_cluster


def direct(spec: JobSpec, index: int) -> dict[str, Any]:
    return {"index": index, "parameters": spec.case(index), **run_case(spec.base, spec.case(index), spec.analyses)}


def test_dask_gives_the_results_of_the_local_pool(cluster: Any) -> None:
    spec = JobSpec.from_dict(SPEC)
    with DaskExecutor(cluster.scheduler_address) as executor:
        assert executor.capacity == 2
        on_dask = run_job(spec, executor)
    with LocalExecutor(workers=2) as executor:
        local = run_job(spec, executor)
    assert [r["index"] for r in on_dask] == list(range(160))
    assert on_dask == local
    assert [on_dask[i] for i in (0, 77, 159)] == [direct(spec, i) for i in (0, 77, 159)]


def test_a_worker_killed_mid_job_costs_only_a_retry(cluster: Any) -> None:
    spec = JobSpec.from_dict(SPEC)
    records: list[dict[str, Any]] = []
    with DaskExecutor(cluster.scheduler_address) as executor:
        pids = executor.client.run(os.getpid)
        assert len(pids) == 2
        killed = False
        for chunk in executor.run(spec, chunk_size=4):
            records.extend(chunk)
            if not killed:
                os.kill(next(iter(pids.values())), signal.SIGKILL)
                killed = True
        assert killed
        # The nanny restarts the worker; the cluster is whole again for the next test.
        executor.client.wait_for_workers(2, timeout=60)
    assert sorted(r["index"] for r in records) == list(range(160))  # each case exactly once
    assert all(r["status"] == "done" for r in records)
    by_index = {r["index"]: r for r in records}
    assert [by_index[i] for i in range(0, 160, 9)] == [direct(spec, i) for i in range(0, 160, 9)]


def test_rest_jobs_on_dask(cluster: Any, tmp_path: Path) -> None:
    with make_client(tmp_path, executor="dask", dask_scheduler=cluster.scheduler_address) as client:
        small = {**SPEC, "random": {**SPEC["random"], "n": 40}}
        job_id = client.post("/api/jobs", json=small).json()["id"]
        job = wait_for_status(client, job_id, ("done", "failed", "cancelled"))
        assert job["status"] == "done" and job["done"] == 40
        cases = client.get(f"/api/jobs/{job_id}/results").json()["cases"]
    spec = JobSpec.from_dict(small)
    assert cases == [direct(spec, i) for i in range(40)]


def test_unreachable_scheduler_fails_the_job_with_a_message(tmp_path: Path) -> None:
    with make_client(tmp_path, executor="dask", dask_scheduler="tcp://127.0.0.1:9") as client:
        job_id = client.post("/api/jobs", json={"cases": [{}]}).json()["id"]
        job = wait_for_status(client, job_id, ("done", "failed"), timeout_s=120)
    assert job["status"] == "failed" and "scheduler" in job["error"]
