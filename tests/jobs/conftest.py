"""Shared helpers of the batch-job tests: an app on a temporary data folder, bounded polling."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from helidyn_app import Settings, create_app

#: Every wait of these tests ends after this many seconds.
TIMEOUT_S = 180.0


def wait_until(check: Callable[[], Any], timeout_s: float = TIMEOUT_S, interval_s: float = 0.05) -> Any:
    """Call ``check`` until it returns something truthy (bounded in time); return that."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s")
        time.sleep(interval_s)


def wait_for_status(
    client: Any, job_id: str, statuses: tuple[str, ...], timeout_s: float = TIMEOUT_S
) -> dict[str, Any]:
    """Poll ``GET /api/jobs/{id}`` until its status is one of ``statuses``."""

    def check() -> dict[str, Any] | None:
        answer = client.get(f"/api/jobs/{job_id}")
        assert answer.status_code == 200, answer.text
        body: dict[str, Any] = answer.json()
        return body if body["status"] in statuses else None

    result: dict[str, Any] = wait_until(check, timeout_s)
    return result


def make_client(data_dir: Path, **changes: Any) -> TestClient:
    settings = Settings(data_dir=str(data_dir), batch_workers=2, **changes)
    return TestClient(create_app(settings))


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    with make_client(tmp_path) as test_client:
        yield test_client
