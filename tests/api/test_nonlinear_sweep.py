"""POST /api/nonlinear-sweep: answers equal helidyn.nonlinear_sweep on the same system and grid; 422s name the field.

Grids are small (a few points per direction): a point costs 10–200 ms, more where the motion is not periodic.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

import helidyn
from helidyn_app import Settings, create_app

#: Light load: with 40 µm of backlash the teeth separate above the mesh resonance (about 2300–2850 Hz).
LIGHT = helidyn.reference_stage().with_input_torque(50.0)


def post(client: TestClient, body: dict[str, Any]) -> Any:
    return client.post("/api/nonlinear-sweep", json=body)


def test_answer_equals_library_with_backlash_override(client: TestClient) -> None:
    body = {
        "system": LIGHT.to_dict(),
        "f_min_hz": 2600.0,
        "f_max_hz": 2800.0,
        "n_points": 3,
        "backlash_m": 40e-6,
        "outputs": ["z2", "wy2"],
    }
    answer = post(client, body)
    assert answer.status_code == 200, answer.text
    direct = helidyn.nonlinear_sweep(LIGHT.with_meshes(backlash_m=40e-6), np.linspace(2600.0, 2800.0, 3))
    assert answer.json() == direct.to_dict(["z2", "wy2"])
    data = answer.json()
    assert set(data["branches"]) == {"up", "down"}
    # the teeth do come apart on this grid (so the comparison covers the nonlinear path)
    assert max(max(v) for v in data["branches"]["up"]["loss_of_contact_fraction"].values()) > 0


def test_system_backlash_asymmetry_explicit_frequencies_and_one_direction(client: TestClient) -> None:
    stage = LIGHT.with_meshes(backlash_m=25e-6)
    body = {
        "system": stage.to_dict(),
        "asymmetry": 0.1,
        "frequencies_hz": [2750.0, 2650.0],
        "directions": ["down"],
        "steps_per_period": 64,
    }
    answer = post(client, body)
    assert answer.status_code == 200, answer.text
    direct = helidyn.nonlinear_sweep(
        stage.with_asymmetry(0.1), [2750.0, 2650.0], directions=["down"], steps_per_period=64
    )
    assert answer.json() == direct.to_dict(["z2", "u2", "y2", "wy2"])
    assert list(answer.json()["branches"]) == ["down"]
    assert answer.json()["frequency_hz"] == [2650.0, 2750.0]


def test_defaults_are_the_reference_stage(client: TestClient) -> None:
    answer = post(client, {"n_points": 3, "backlash_m": 1e-3})
    assert answer.status_code == 200, answer.text
    direct = helidyn.nonlinear_sweep(
        helidyn.reference_stage().with_meshes(backlash_m=1e-3), np.linspace(10.0, 5000.0, 3)
    )
    assert answer.json() == direct.to_dict(["z2", "u2", "y2", "wy2"])
    assert answer.json()["steps_per_period"] == 128


@pytest.mark.parametrize(
    ("body", "loc", "fragment"),
    [
        ({"directions": ["up", "sideways"]}, ["body", "directions", 1], "'up' or 'down'"),
        ({"directions": []}, ["body", "directions"], "at least 1"),
        ({"directions": "up"}, ["body", "directions"], "list"),
        ({"backlash_m": -1e-6}, ["body", "backlash_m"], "must be >= 0"),
        ({"n_points": 201}, ["body", "n_points"], "at most 400 frequencies × directions"),
        ({"frequencies_hz": [1000.0 + i for i in range(401)], "directions": ["up"]}, ["body", "frequencies_hz"], "400"),
        ({"n_points": 4001}, ["body", "n_points"], "less than or equal"),
        ({"steps_per_period": 8}, ["body", "steps_per_period"], "greater than or equal to 16"),
        ({"steps_per_period": 2048}, ["body", "steps_per_period"], "less than or equal to 1024"),
        ({"f_min_hz": 500, "f_max_hz": 100}, ["body", "f_max_hz"], "must exceed"),
        ({"frequencies_hz": [-5.0]}, ["body", "frequencies_hz"], "positive"),
        ({"outputs": ["q7"]}, ["body", "outputs"], "unknown DOF"),
        ({"asymmetry": 1.5}, ["body", "asymmetry"], "[0, 1]"),
    ],
)
def test_bad_input_names_the_field(client: TestClient, body: dict[str, Any], loc: list[Any], fragment: str) -> None:
    answer = post(client, body)
    assert answer.status_code == 422, answer.text
    item = answer.json()["detail"][0]
    assert item["loc"] == loc
    assert fragment in item["msg"]


def test_non_finite_backlash_is_refused(client: TestClient) -> None:
    for bad in ("NaN", "Infinity"):
        answer = client.post(
            "/api/nonlinear-sweep", content='{"backlash_m": ' + bad + "}", headers={"content-type": "application/json"}
        )
        assert answer.status_code == 422 and answer.json()["detail"][0]["loc"] == ["body", "backlash_m"]


def test_system_errors_name_their_path(client: TestClient) -> None:
    data = helidyn.reference_stage().to_dict()
    data["meshes"][1]["backlash_m"] = -2e-6
    item = post(client, {"system": data, "n_points": 2}).json()["detail"][0]
    assert item["loc"] == ["body", "system", "meshes", 1, "backlash_m"] and "must be >= 0" in item["msg"]
    data = helidyn.reference_stage().to_dict()
    data["damping_ratio"] = 0.0
    item = post(client, {"system": data, "n_points": 2, "backlash_m": 1e-5}).json()["detail"][0]
    assert item["loc"] == ["body", "system", "damping_ratio"] and "needs damping" in item["msg"]


def test_point_limit_is_a_setting() -> None:
    with TestClient(create_app(Settings(max_nonlinear_points=4))) as client:
        assert post(client, {"n_points": 2}).status_code == 200
        item = post(client, {"n_points": 3}).json()["detail"][0]
        assert item["loc"] == ["body", "n_points"] and "at most 4 frequencies × directions" in item["msg"]
        assert post(client, {"n_points": 3, "directions": ["up"]}).status_code == 200


def test_time_limit_abandons_the_sweep() -> None:
    with TestClient(create_app(Settings(time_limit_s=0.05))) as client:
        answer = post(client, {"system": LIGHT.to_dict(), "backlash_m": 40e-6, "n_points": 200})
        assert answer.status_code == 503 and "limit" in answer.json()["detail"]


def test_openapi_documents_the_endpoint(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    assert "/api/nonlinear-sweep" in schema["paths"]
    fields = schema["components"]["schemas"]["NonlinearSweepRequest"]["properties"]
    assert "m (>= 0)" in fields["backlash_m"]["description"]
    assert "16..1024" in fields["steps_per_period"]["description"]
    assert "400" in fields["n_points"]["description"]
