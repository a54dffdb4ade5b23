"""A real server killed with SIGKILL in the middle of a job, restarted on the same data folder.

The job completes by itself after the restart; every case is stored exactly once; the cases
finished before the kill are kept as they were (not computed again); all values equal direct
``run_case`` calls.
"""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from helidyn.batch import JobSpec, run_case
from tests.jobs.conftest import TIMEOUT_S, wait_until

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")

N_CASES = 300
SPEC = {
    "name": "durability",
    "random": {"n": N_CASES, "seed": 2024, "ranges": {"asymmetry": [0.0, 0.3], "helix_angle_deg": [15.0, 35.0]}},
    "analyses": {"sweep": {"f_min_hz": 10.0, "f_max_hz": 5000.0, "n_points": 300}},
}


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def start_server(data_dir: Path, log: Path) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    env = {name: value for name, value in os.environ.items() if not name.startswith("HELIDYN_")}
    env.update(HELIDYN_DATA_DIR=str(data_dir), HELIDYN_VIEWER="0", HELIDYN_BATCH_WORKERS="2")
    with log.open("ab") as sink:
        process = subprocess.Popen(
            [sys.executable, "-m", "helidyn", "serve", "--host", "127.0.0.1", "--port", str(port)],
            env=env,
            stdout=sink,
            stderr=subprocess.STDOUT,
        )
    url = f"http://127.0.0.1:{port}"

    def healthy() -> bool:
        if process.poll() is not None:
            raise AssertionError(f"the server exited: {log.read_text()[-2000:]}")
        try:
            return httpx.get(f"{url}/api/health", timeout=2.0).status_code == 200
        except httpx.HTTPError:
            return False

    wait_until(healthy, timeout_s=60.0, interval_s=0.1)
    return process, url


def children(pid: int) -> list[Any] | None:
    """The processes a server started (its pool's workers), if psutil is at hand."""
    try:
        import psutil
    except ImportError:
        return None
    result: list[Any] = psutil.Process(pid).children(recursive=True)
    return result


def alive(process: Any) -> bool:
    import psutil

    try:
        return bool(process.is_running() and process.status() != psutil.STATUS_ZOMBIE)
    except psutil.NoSuchProcess:
        return False


def stored(data_dir: Path, job_id: str) -> dict[int, tuple[int, str]]:
    """Index -> (run, stored JSON) of the finished cases, read from the database itself."""
    with sqlite3.connect(data_dir / "jobs.sqlite3") as db:
        rows = db.execute("SELECT idx, run, result FROM cases WHERE job_id = ?", (job_id,)).fetchall()
        counts = db.execute("SELECT COUNT(*) FROM cases WHERE job_id = ? GROUP BY idx", (job_id,)).fetchall()
    assert all(count == 1 for (count,) in counts)
    return {idx: (run, text) for idx, run, text in rows}


@pytest.fixture
def servers() -> Iterator[list[subprocess.Popen[bytes]]]:
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for process in started:
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


def test_sigkill_mid_job_then_restart(tmp_path: Path, servers: list[subprocess.Popen[bytes]]) -> None:
    log = tmp_path / "server.log"
    first, url = start_server(tmp_path, log)
    servers.append(first)
    with httpx.Client(base_url=url, timeout=30.0) as http:
        answer = http.post("/api/jobs", json=SPEC)
        assert answer.status_code == 202, answer.text
        job_id = answer.json()["id"]

        def some_done() -> dict[str, Any] | None:
            job: dict[str, Any] = http.get(f"/api/jobs/{job_id}").json()
            return job if job["done"] + job["failed"] > 0 else None

        wait_until(some_done, interval_s=0.02)
        workers = children(first.pid)
        os.kill(first.pid, signal.SIGKILL)
        first.wait(timeout=10)

    before = stored(tmp_path, job_id)
    assert 0 < len(before) < N_CASES, "the job must be killed in the middle"
    assert {run for run, _ in before.values()} == {1}
    # The killed server's worker processes notice and exit.
    assert workers is None or len(workers) >= 2
    wait_until(lambda: workers is None or not any(alive(w) for w in workers), 30.0, 0.2)

    second, url = start_server(tmp_path, log)
    servers.append(second)
    with httpx.Client(base_url=url, timeout=60.0) as http:

        def finished() -> dict[str, Any] | None:
            job: dict[str, Any] = http.get(f"/api/jobs/{job_id}").json()
            return job if job["status"] not in ("queued", "running", "interrupted") else None

        job = wait_until(finished, timeout_s=TIMEOUT_S, interval_s=0.2)
        assert job["status"] == "done", job
        assert job["done"] + job["failed"] == N_CASES
        cases = http.get(f"/api/jobs/{job_id}/results").json()["cases"]

    after = stored(tmp_path, job_id)
    assert sorted(after) == list(range(N_CASES))  # every case exactly once
    assert [case["index"] for case in cases] == list(range(N_CASES))
    for index, (run, text) in before.items():
        assert after[index] == (run, text)  # kept, not computed again
    assert {run for run, _ in after.values()} == {1, 2}

    spec = JobSpec.from_dict(SPEC)
    for case in cases:
        i = case["index"]
        assert case == {"index": i, "parameters": spec.case(i), **run_case(spec.base, spec.case(i), spec.analyses)}
