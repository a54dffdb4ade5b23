"""``/api/viewer/state`` without viser (the default ``Settings()``): validation and answers."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

import helidyn
from helidyn_app import Settings, create_app


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    app = create_app(Settings())
    with TestClient(app) as test_client:
        assert app.state.viewer.server is None  # viser is not started by a bare Settings()
        yield test_client


def test_default_state_is_the_first_elastic_mode(client: TestClient) -> None:
    state = client.get("/api/viewer/state").json()
    assert state["view"] == "mode" and state["mode_index"] == 1
    assert state["system_name"] == "reference" and state["live"] is False
    assert state["frequency_hz"] == pytest.approx(612.1, abs=0.05) and state["symmetry"] == "A"
    assert len(state["modes"]) == 18


def test_choose_a_mode(client: TestClient) -> None:
    answer = client.post("/api/viewer/state", json={"view": "mode", "mode_index": 2, "amplitude": 0.1})
    assert answer.status_code == 200, answer.text
    state = answer.json()
    assert state["mode_index"] == 2 and state["symmetry"] == "B" and state["amplitude"] == 0.1
    assert sum(state["energy_by_gear"].values()) == pytest.approx(1.0)
    assert client.get("/api/viewer/state").json()["mode_index"] == 2
    # Display settings stay when omitted.
    assert client.post("/api/viewer/state", json={"mode_index": 3}).json()["amplitude"] == 0.1


def test_operating_shape_with_asymmetry(client: TestClient) -> None:
    body = {"view": "operating", "f_mesh_hz": 2160.0, "asymmetry": 0.2}
    state = client.post("/api/viewer/state", json=body).json()
    assert state["view"] == "operating" and state["f_mesh_hz"] == 2160.0 and state["asymmetry"] == 0.2
    assert state["mode_index"] is None and 1e-7 < state["peak_displacement_m"] < 1e-4
    assert state["magnification"] == pytest.approx(state["amplitude"] * 0.075 / state["peak_displacement_m"])


def test_three_pinion_system(client: TestClient) -> None:
    body = {"system": helidyn.three_pinion_stage().to_dict(), "view": "mode", "mode_index": 5}
    state = client.post("/api/viewer/state", json=body).json()
    assert state["system_name"] == "three_pinion" and state["gear_names"] == ["2", "1", "3", "4"]
    assert len(state["modes"]) == 24


@pytest.mark.parametrize(
    ("body", "loc"),
    [
        ({"mode_index": 18}, ["body", "mode_index"]),
        ({"mode_index": -1}, ["body", "mode_index"]),
        ({"view": "operating", "f_mesh_hz": 0.0}, ["body", "f_mesh_hz"]),
        ({"view": "operating", "f_mesh_hz": 1e9}, ["body", "f_mesh_hz"]),
        ({"amplitude": 2.0}, ["body", "amplitude"]),
        ({"speed": 0.0}, ["body", "speed"]),
        ({"asymmetry": 1.5}, ["body", "asymmetry"]),
        ({"view": "sideways"}, ["body", "view"]),
        ({"colour_by": "taste"}, ["body", "colour_by"]),
        ({"mode_index": "two"}, ["body", "mode_index"]),
        ({"zoom": 3}, ["body", "zoom"]),
    ],
)
def test_bad_input_is_422_naming_the_field(client: TestClient, body: dict[str, object], loc: list[str]) -> None:
    before = client.get("/api/viewer/state").json()
    answer = client.post("/api/viewer/state", json=body)
    assert answer.status_code == 422, answer.text
    assert answer.json()["detail"][0]["loc"] == loc
    assert client.get("/api/viewer/state").json() == before  # nothing changed


def test_bad_system_names_the_field(client: TestClient) -> None:
    system = helidyn.reference_stage().to_dict()
    system["gears"][1]["mass_kg"] = -1.0
    answer = client.post("/api/viewer/state", json={"system": system})
    assert answer.status_code == 422
    assert answer.json()["detail"][0]["loc"] == ["body", "system", "gears", 1, "mass_kg"]
    three = {"system": helidyn.three_pinion_stage().to_dict(), "asymmetry": 0.1}
    answer = client.post("/api/viewer/state", json=three)
    assert answer.status_code == 422 and "two input gears" in answer.json()["detail"][0]["msg"]


def test_page_and_socket_when_switched_off(client: TestClient) -> None:
    page = client.get("/viewer/")
    assert page.status_code == 503 and "switched off" in page.text
    assert client.get("/viewer", follow_redirects=False).status_code == 307


def test_environment_switch(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("HELIDYN_VIEWER", raising=False)
    assert Settings.from_env().viewer is True
    for off in ("0", "false", "off"):
        monkeypatch.setenv("HELIDYN_VIEWER", off)
        assert Settings.from_env().viewer is False
    assert Settings().viewer is False


def test_other_methods_get_405_listing_both(client: TestClient) -> None:
    for method in ("PUT", "DELETE", "OPTIONS"):
        answer = client.request(method, "/api/viewer/state")
        assert answer.status_code == 405 and answer.headers["allow"] == "GET, POST"
