"""Bad input gets a 4xx answer naming the field; limits; security switches."""

from __future__ import annotations

import copy
import time
from typing import Any

import pytest
from fastapi import Depends, FastAPI
from fastapi.testclient import TestClient

import helidyn
from helidyn_app import Settings, create_app
from helidyn_app.routes.common import require_token


def reference() -> dict[str, Any]:
    return copy.deepcopy(helidyn.reference_stage().to_dict())


def with_change(path: list[str | int], value: Any) -> dict[str, Any]:
    data = reference()
    target: Any = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "fragment"),
    [
        (["gears", 1, "mass_kg"], -4.14, "must be positive"),
        (["gears", 0, "base_radius_m"], 0.0, "must be positive"),
        (["helix_angle_deg"], 60.0, "[0, 60)"),
        (["helix_angle_deg"], -0.5, "[0, 60)"),
        (["meshes", 0, "driver"], "9", "does not exist"),
        (["meshes", 1, "stiffness_amplitude_n_per_m"], 9e8, "exceed"),
        (["gears", 2, "support_stiffness_n_per_m", "x"], 0.0, "unsupported"),
        (["gears", 2, "name"], "1", "already used"),
    ],
)
def test_physics_errors_name_the_field(client: TestClient, path: list[str | int], value: Any, fragment: str) -> None:
    answer = client.post("/api/modes", json={"system": with_change(path, value)})
    assert answer.status_code == 422
    item = answer.json()["detail"][0]
    assert fragment in item["msg"]
    assert item["loc"][:2] == ["body", "system"]
    if fragment != "unsupported":
        assert item["loc"][2:] == path


def test_nan_and_infinity_are_refused(client: TestClient) -> None:
    for bad in ("NaN", "Infinity", "-Infinity"):
        text = '{"asymmetry": ' + bad + "}"
        answer = client.post("/api/modes", content=text, headers={"content-type": "application/json"})
        assert answer.status_code == 422, bad
    text = '{"frequencies_hz": [100.0, Infinity]}'
    answer = client.post("/api/sweep", content=text, headers={"content-type": "application/json"})
    assert answer.status_code == 422


@pytest.mark.parametrize(
    ("body", "loc", "fragment"),
    [
        ({"outputs": ["q7"]}, ["body", "outputs"], "unknown DOF"),
        ({"asymmetry": 1.5}, ["body", "asymmetry"], "[0, 1]"),
        ({"f_min_hz": 500, "f_max_hz": 100}, ["body", "f_max_hz"], "must exceed"),
        ({"frequencies_hz": [-1.0]}, ["body", "frequencies_hz"], "positive"),
        ({"n_points": 20001}, ["body", "n_points"], "less than or equal"),
        ({"harmonics": 33}, ["body", "harmonics"], "less than or equal"),
        ({"frequencies_hz": [100.0] * 20001}, ["body", "frequencies_hz"], "at most"),
        ({"n_points": "many"}, ["body", "n_points"], "integer"),
        ({"colour": "red"}, ["body", "colour"], "Extra inputs"),
    ],
)
def test_sweep_parameter_errors(client: TestClient, body: dict[str, Any], loc: list[str], fragment: str) -> None:
    answer = client.post("/api/sweep", json=body)
    assert answer.status_code == 422
    item = answer.json()["detail"][0]
    assert item["loc"] == loc and fragment in item["msg"]


def test_asymmetry_needs_two_inputs(client: TestClient) -> None:
    answer = client.post("/api/modes", json={"system": helidyn.three_pinion_stage().to_dict(), "asymmetry": 0.1})
    assert answer.status_code == 422 and "two input gears" in answer.json()["detail"][0]["msg"]


def test_malformed_json_and_wrong_types(client: TestClient) -> None:
    answer = client.post("/api/modes", content=b"{oops", headers={"content-type": "application/json"})
    assert answer.status_code == 422
    answer = client.post("/api/modes", json={"system": {"helix_angle_deg": "steep", "gears": [], "meshes": []}})
    assert answer.status_code == 422
    answer = client.post("/api/modes", json=[1, 2, 3])
    assert answer.status_code == 422


def test_time_history_sample_limit(client: TestClient) -> None:
    answer = client.post("/api/time-history", json={"periods": 100, "samples_per_period": 4096})
    assert answer.status_code == 422 and answer.json()["detail"][0]["loc"] == ["body", "samples_per_period"]


def test_body_over_one_megabyte_is_413(client: TestClient) -> None:
    big = b'{"frequencies_hz": [' + b",".join([b"1000.000000"] * 120_000) + b"]}"
    assert len(big) > 1_048_576
    answer = client.post("/api/sweep", content=big, headers={"content-type": "application/json"})
    assert answer.status_code == 413
    assert client.get("/api/health").status_code == 200  # and the server goes on


def test_chunked_body_over_limit_is_413(client: TestClient) -> None:
    def chunks() -> Any:
        yield b'{"frequencies_hz": ['
        for _ in range(300):
            yield b"1000.0," * 1000
        yield b"1000.0]}"

    answer = client.post("/api/sweep", content=chunks(), headers={"content-type": "application/json"})
    assert answer.status_code == 413


def test_time_limit_gives_503() -> None:
    settings = Settings(time_limit_s=0.05)
    with TestClient(create_app(settings)) as slow:
        started = time.monotonic()
        answer = slow.post("/api/time-history", json={"f_mesh_hz": 5.0, "method": "shooting", "periods": 1})
        assert answer.status_code == 503
        assert "limit" in answer.json()["detail"]
        assert time.monotonic() - started < 10.0
        assert slow.get("/api/health").status_code == 200


def test_cors_is_off_by_default(client: TestClient) -> None:
    answer = client.options(
        "/api/modes", headers={"Origin": "http://example.invalid", "Access-Control-Request-Method": "POST"}
    )
    assert "access-control-allow-origin" not in answer.headers
    answer = client.get("/api/health", headers={"Origin": "http://example.invalid"})
    assert "access-control-allow-origin" not in answer.headers


def test_cors_when_configured() -> None:
    with TestClient(create_app(Settings(cors_origins=("http://lab.invalid",)))) as configured:
        answer = configured.get("/api/health", headers={"Origin": "http://lab.invalid"})
        assert answer.headers.get("access-control-allow-origin") == "http://lab.invalid"


@pytest.mark.parametrize(
    "path", ["/../pyproject.toml", "/%2e%2e/pyproject.toml", "/..%2fpyproject.toml", "/__init__.py"]
)
def test_static_files_without_traversal(client: TestClient, path: str) -> None:
    answer = client.get(path)
    assert answer.status_code == 404
    assert "[project]" not in answer.text


def _guarded_app(token: str | None) -> FastAPI:
    app = create_app(Settings(api_token=token))

    @app.post("/api/test-guarded", dependencies=[Depends(require_token)])
    async def guarded() -> dict[str, bool]:
        return {"ok": True}

    return app


def test_token_required_when_configured() -> None:
    app = _guarded_app("s3cret-token")
    # Routes added after the static mount would be shadowed; move the test route before it.
    app.router.routes.insert(0, app.router.routes.pop())
    with TestClient(app) as guarded:
        assert guarded.post("/api/test-guarded").status_code == 401
        assert guarded.post("/api/test-guarded", headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert guarded.post("/api/test-guarded", headers={"Authorization": "Basic s3cret-token"}).status_code == 401
        ok = guarded.post("/api/test-guarded", headers={"Authorization": "Bearer s3cret-token"})
        assert ok.status_code == 200 and ok.json() == {"ok": True}
        assert guarded.post("/api/modes", json={}).status_code == 200  # analyses create nothing: open


def test_no_token_configured_means_open() -> None:
    app = _guarded_app(None)
    app.router.routes.insert(0, app.router.routes.pop())
    with TestClient(app) as open_client:
        assert open_client.post("/api/test-guarded").status_code == 200


@pytest.mark.parametrize(
    ("path", "body"),
    [
        ("/api/sweep", {"frequencies_hz": [1000.0, 1e200]}),
        ("/api/sweep", {"f_min_hz": 10.0, "f_max_hz": 1e200, "n_points": 3}),
        ("/api/time-history", {"f_mesh_hz": 1e200}),
        ("/api/nonlinear-sweep", {"frequencies_hz": [1e12]}),
    ],
)
def test_absurd_frequencies_are_refused_by_field(client: TestClient, path: str, body: dict[str, Any]) -> None:
    # (found by the schema fuzzer: (h·ω)² overflowed in the harmonic balance)
    answer = client.post(path, json=body)
    assert answer.status_code == 422, answer.text
    assert "at most 1e+09 Hz" in answer.json()["detail"][0]["msg"]
