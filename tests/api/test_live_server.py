"""A real server on 127.0.0.1 (port 0): health, modes, a sweep, concurrency, shutdown."""

from __future__ import annotations

import concurrent.futures
import socket
import time

import httpx
import numpy as np

import helidyn
from helidyn_app import Settings
from tests.live_server import live_server


def test_live_server_round_trip() -> None:
    with live_server(Settings()) as url:
        assert url.startswith("http://127.0.0.1:")
        with httpx.Client(base_url=url, timeout=30.0) as http:
            assert http.get("/api/health").json()["status"] == "ok"
            modes = http.post("/api/modes", json={}).json()
            assert len(modes["frequencies_hz"]) == 18
            started = time.perf_counter()
            sweep = http.post("/api/sweep", json={"asymmetry": 0.1, "frequencies_hz": [612.0, 2160.0]})
            round_trip_ms = (time.perf_counter() - started) * 1e3
            assert sweep.status_code == 200
            # the server's own time, for the dashboard's latency split: within the round trip
            name, _, duration = sweep.headers["server-timing"].partition(";dur=")
            assert name == "app" and 0 < float(duration) <= round_trip_ms
            direct = helidyn.forced_response(helidyn.reference_stage().with_asymmetry(0.1), [612.0, 2160.0])
            np.testing.assert_array_equal(sweep.json()["rms_m"]["y2"], direct.rms("y2"))
            page = http.get("/")
            assert page.status_code == 200 and "<html" in page.text.lower()
        port = int(url.rsplit(":", 1)[1])
    # After shutdown nothing listens on that port any more.
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) != 0:
                break
        time.sleep(0.1)
    else:
        raise AssertionError("the server still accepts connections after shutdown")


def test_slow_request_does_not_block_others() -> None:
    """While one long computation runs in a worker thread, health answers at once."""
    with live_server(Settings()) as url, httpx.Client(base_url=url, timeout=60.0) as http:
        with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
            slow = pool.submit(
                http.post, "/api/time-history", json={"f_mesh_hz": 10.0, "method": "shooting", "periods": 1}
            )
            time.sleep(0.2)
            started = time.monotonic()
            for _ in range(5):
                assert http.get("/api/health").status_code == 200
            fast_elapsed = time.monotonic() - started
            assert not slow.done()  # the health checks really overlapped the computation
            assert slow.result(timeout=60).status_code == 200
        assert fast_elapsed < 1.0, fast_elapsed


def test_a_request_whose_client_left_frees_its_worker() -> None:
    """One compute worker: a long nonlinear sweep whose client gives up must not hold it."""
    slow = {
        "system": helidyn.reference_stage().with_input_torque(50.0).to_dict(),
        "backlash_m": 40e-6,
        "f_min_hz": 2000.0,
        "f_max_hz": 3400.0,
        "n_points": 100,
        "steps_per_period": 1024,  # tens of seconds of work
    }
    with live_server(Settings(workers=1, time_limit_s=120.0)) as url:
        with httpx.Client(base_url=url, timeout=httpx.Timeout(30.0, read=1.0)) as impatient:
            try:
                impatient.post("/api/nonlinear-sweep", json=slow)
            except httpx.ReadTimeout:
                pass
            else:
                raise AssertionError("the slow sweep answered within a second")
        started = time.monotonic()
        with httpx.Client(base_url=url, timeout=30.0) as http:
            answer = http.post("/api/modes", json={})
        waited = time.monotonic() - started
        assert answer.status_code == 200
        # the abandoned sweep stops at its next point (~0.1-1 s at 1024 steps); finishing it would take > 20 s
        assert waited < 8.0, waited
