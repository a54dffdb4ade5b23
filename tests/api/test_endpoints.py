"""Every endpoint with the TestClient; answers equal direct library calls."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

import helidyn


def test_health(client: TestClient) -> None:
    answer = client.get("/api/health")
    assert answer.status_code == 200
    assert answer.json() == {"status": "ok", "version": helidyn.__version__}


def test_presets(client: TestClient) -> None:
    listed = client.get("/api/presets").json()
    assert {p["name"] for p in listed} == set(helidyn.PRESETS)
    for name in helidyn.PRESETS:
        body = client.get(f"/api/presets/{name}").json()
        assert helidyn.GearSystem.from_dict(body) == helidyn.preset(name)
    missing = client.get("/api/presets/nope")
    assert missing.status_code == 404 and "unknown preset" in missing.json()["detail"]


def test_modes_default_is_reference(client: TestClient) -> None:
    body = client.post("/api/modes", json={}).json()
    direct = helidyn.modal_analysis(helidyn.reference_stage())
    assert body == direct.to_dict()


def test_modes_with_system_and_asymmetry(client: TestClient) -> None:
    stage = helidyn.three_pinion_stage().replace(helix_angle_deg=20.0)
    body = client.post("/api/modes", json={"system": stage.to_dict()}).json()
    np.testing.assert_array_equal(body["frequencies_hz"], helidyn.modal_analysis(stage).frequencies_hz)
    assert all(mode["symmetry"] is None for mode in body["modes"])


def test_sweep_range(client: TestClient) -> None:
    body = client.post("/api/sweep", json={"asymmetry": 0.1, "f_min_hz": 100, "f_max_hz": 3000, "n_points": 50}).json()
    stage = helidyn.reference_stage().with_asymmetry(0.1)
    direct = helidyn.forced_response(stage, np.linspace(100, 3000, 50))
    assert set(body["rms_m"]) == {"z2", "u2", "y2", "wy2"}
    assert body == direct.to_dict(["z2", "u2", "y2", "wy2"])


def test_sweep_explicit_frequencies_and_outputs(client: TestClient) -> None:
    stage = helidyn.reference_stage()
    body = client.post(
        "/api/sweep",
        json={"system": stage.to_dict(), "frequencies_hz": [612.1, 2154.2], "outputs": ["x1", "u3"], "harmonics": 9},
    ).json()
    direct = helidyn.forced_response(stage, [612.1, 2154.2], harmonics=9)
    assert body["rms_m"] == {"x1": direct.rms("x1").tolist(), "u3": direct.rms("u3").tolist()}
    assert body["harmonics"] == [9, 9]
    assert body["natural_frequencies_hz"] == direct.natural_frequencies_hz.tolist()


def test_sweep_dynamic_factor_without_load_is_null(client: TestClient) -> None:
    stage = helidyn.reference_stage().with_input_torque(0.0)
    body = client.post("/api/sweep", json={"system": stage.to_dict(), "n_points": 3}).json()
    assert body["dynamic_factor"]["1-2"] == [None, None, None]


def test_time_history(client: TestClient) -> None:
    body = client.post(
        "/api/time-history",
        json={"asymmetry": 0.1, "f_mesh_hz": 2160.0, "periods": 2, "samples_per_period": 16, "outputs": ["wy2"]},
    ).json()
    stage = helidyn.reference_stage().with_asymmetry(0.1)
    direct = helidyn.forced_response(stage, [2160.0]).time_history(2160.0, periods=2, samples_per_period=16)
    assert body == direct.to_dict(["wy2"])
    assert len(body["t_s"]) == 32


def test_time_history_by_shooting_matches_harmonic_balance(client: TestClient) -> None:
    request = {"asymmetry": 0.1, "f_mesh_hz": 2160.0, "periods": 1, "samples_per_period": 32, "outputs": ["y2"]}
    hb = client.post("/api/time-history", json=request).json()
    shot = client.post("/api/time-history", json={**request, "method": "shooting"}).json()
    assert shot["method"] == "shooting"
    np.testing.assert_allclose(shot["displacement_m"]["y2"], hb["displacement_m"]["y2"], rtol=1e-6, atol=1e-12)


def test_static(client: TestClient) -> None:
    body = client.post("/api/static", json={"asymmetry": 0.2}).json()
    assert body == helidyn.static_response(helidyn.reference_stage().with_asymmetry(0.2)).to_dict()
    assert body["torques_nm"]["3"] == pytest.approx(904.0)


def test_system_check(client: TestClient) -> None:
    body = client.post("/api/system/check", json={"system": helidyn.three_pinion_stage().to_dict()}).json()
    assert body["valid"] is True and body["input_gears"] == ["1", "3", "4"] and body["symmetric"] is False
    body = client.post("/api/system/check", json={}).json()
    assert body["symmetric"] is True and len(body["dof_names"]) == 18


def test_large_answers_are_gzipped(client: TestClient) -> None:
    answer = client.post("/api/sweep", json={"n_points": 2000}, headers={"Accept-Encoding": "gzip"})
    assert answer.status_code == 200 and answer.headers.get("content-encoding") == "gzip"


def test_openapi_documents_units(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    gear = schema["components"]["schemas"]["GearModel"]["properties"]
    assert "kg" in gear["mass_kg"]["description"] and "> 0" in gear["mass_kg"]["description"]
    assert set(schema["paths"]) >= {"/api/modes", "/api/sweep", "/api/time-history", "/api/static", "/api/health"}
    assert client.get("/docs").status_code == 200


def test_stability_endpoint(client: TestClient) -> None:
    body = client.post("/api/stability", json={"frequencies_hz": [4300.0, 5260.0], "ka_ratios": [0.025, 0.3]}).json()
    direct = helidyn.floquet_stability(helidyn.reference_stage(), [4300.0, 5260.0], [0.025, 0.3])
    assert body == direct.to_dict()
    assert max(body["spectral_radius"][0]) < 1.0 < max(body["spectral_radius"][1])


def test_study_endpoint(client: TestClient) -> None:
    body = client.post("/api/study", json={"parameter": "helix_angle_deg", "values": [20.0, 30.0]}).json()
    direct = helidyn.study(helidyn.reference_stage(), "helix_angle_deg", [20.0, 30.0])
    assert body == direct.to_dict()
    bad = client.post("/api/study", json={"parameter": "gears.9.mass_kg", "values": [1.0]})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "parameter"]


def test_campbell_endpoint(client: TestClient) -> None:
    body = client.post("/api/campbell", json={"speed_min_rpm": 500, "speed_max_rpm": 6000, "orders": [1, 2]}).json()
    direct = helidyn.campbell(helidyn.reference_stage(), 500.0, 6000.0, orders=[1, 2])
    assert body == direct.to_dict()
