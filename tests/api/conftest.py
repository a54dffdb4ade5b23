from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from helidyn_app import Settings, create_app


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings())) as test_client:
        yield test_client
