"""The dashboard's stability map, Campbell diagram and parameter study in a real browser.

Each test opens its own page; every wait has a time limit.  What the page plots is compared with
helidyn called directly in this process (``floquet_stability``, ``campbell``, ``study``) on a grid
the test states itself, and 4xx messages with the API's own answer to the same mistake.  Grids are
small so that the module runs in well under a minute.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import httpx
import numpy as np
import pytest

import helidyn
from helidyn.response import linear_frequencies
from tests.browser.dashboard_page import DEFAULT_OUTPUTS, WAIT_MS, Dashboard, open_dashboard, unexpected

TYPE_COLOR = {"A": "#d92d20", "B": "#1d5fd6", None: "#98a2b3"}


@pytest.fixture
def board(context: Any, live_url: str) -> Iterator[Dashboard]:
    with open_dashboard(
        context,
        live_url,
        "h.ready && h.renderCount > 0 && h.renders.modes > 0 && h.renders.peak > 0 && h.inFlight() === 0",
    ) as board:
        yield board


def reference_dict() -> dict[str, Any]:
    return helidyn.reference_stage().to_dict()


def plot_data(board: Dashboard, div: str) -> list[dict[str, Any]]:
    return board.page.evaluate(
        """id => document.getElementById(id).data.map(t => ({
            type: t.type, name: t.name, meta: t.meta === undefined ? null : t.meta,
            x: t.x ? Array.from(t.x) : null,
            y: t.y ? Array.from(t.y) : null,
            z: t.z ? Array.from(t.z, r => Array.from(r)) : null,
            customdata: t.customdata ? Array.from(t.customdata, r => (Array.isArray(r) ? Array.from(r) : r)) : null,
            color: t.line ? t.line.color : null,
            contours: t.contours || null,
        }))""",
        div,
    )


def table_rows(board: Dashboard, selector: str) -> list[list[str]]:
    return board.page.eval_on_selector_all(
        f"{selector} tbody tr", "rows => rows.map(r => Array.from(r.cells).map(c => c.textContent.trim()))"
    )


def error_text(board: Dashboard, element_id: str) -> str:
    return board.page.text_content(f"#{element_id}") or ""


def wait_text(board: Dashboard, element_id: str, text: str) -> None:
    board.page.wait_for_function(
        "([id, msg]) => (document.getElementById(id).textContent || '').includes(msg)",
        arg=[element_id, text],
        timeout=WAIT_MS,
    )


def stability_z(rho: np.ndarray) -> np.ndarray:
    """The page's documented colour coordinate: log10 ρ over 2 decades below 1, up to the largest ρ above."""
    top = max(math.log10(max(float(rho.max()), 1.0)), math.log10(1.01))
    log = np.log10(rho)
    return np.where(log <= 0, np.maximum(log / 2, -1.0), np.minimum(log / top, 1.0))


# --------------------------------------------------------------------------- stability map
def test_stability_map_equals_floquet_stability(board: Dashboard) -> None:
    page = board.page
    # every control of the three panels has a label (and so a name for the keyboard and screen readers)
    unlabelled = page.eval_on_selector_all(
        "#stability-form :is(input, select), #campbell-form :is(input, select), #study-form :is(input, select)",
        "els => els.filter(e => !e.labels || e.labels.length === 0).map(e => e.id)",
    )
    assert unlabelled == []
    page.fill("#stab-ka-max", "0.4")
    page.select_option("#stab-rows", "10")
    page.select_option("#stab-points", "100")
    assert page.is_disabled("#stab-f-min")  # the sweep's range by default
    assert page.input_value("#stab-f-min") == "10"
    page.click("#stability-compute")
    board.wait("h.renders.stability > 0 && h.inFlight() === 0")

    ka = [round(0.04 * (i + 1), 12) for i in range(10)]
    request = board.hook("lastStabilityRequest")
    assert request["ka_ratios"] == pytest.approx(ka, rel=1e-12, abs=0)
    assert request == {
        "system": reference_dict(),
        "asymmetry": 0,
        "f_min_hz": 10,
        "f_max_hz": 5000,
        "n_points": 100,
        "ka_ratios": request["ka_ratios"],
    }

    frequencies = linear_frequencies(10.0, 5000.0, 100)
    direct = helidyn.floquet_stability(helidyn.reference_stage(), frequencies, ka)
    heatmap, contour = plot_data(board, "stability-plot")
    assert heatmap["type"] == "heatmap"
    assert heatmap["x"] == pytest.approx(frequencies.tolist(), rel=1e-14)
    assert heatmap["y"] == pytest.approx(ka, rel=1e-12)
    rho = np.array(heatmap["customdata"])  # shown on hover
    np.testing.assert_allclose(rho, direct.spectral_radius, rtol=1e-9, atol=0)
    z = np.array(heatmap["z"])  # the colour
    np.testing.assert_allclose(z, stability_z(direct.spectral_radius), rtol=1e-9, atol=1e-12)
    assert ((z > 0) == direct.unstable).all()
    assert direct.unstable.any()  # tongues on this grid (2·f11 opens below ka/km = 0.15)
    # the boundary ρ = 1 is drawn as a contour of the same coordinate at 0
    assert contour["type"] == "contour"
    assert contour["contours"]["start"] == contour["contours"]["end"] == 0

    # the tongues, by origin, in the order of their onset
    groups: dict[str, dict[str, float]] = {}
    for t in direct.tongues():
        g = groups.setdefault(t.origin, {"onset": t.ka_over_km, "rho": t.max_spectral_radius})
        g["onset"] = min(g["onset"], t.ka_over_km)
        g["rho"] = max(g["rho"], t.max_spectral_radius)
    expected = sorted(groups.items(), key=lambda item: (item[1]["onset"], -item[1]["rho"]))
    rows = table_rows(board, "#stability-tongues")
    assert [row[0] for row in rows] == [origin for origin, _ in expected]
    for row, (_, g) in zip(rows, expected, strict=True):
        assert float(row[2]) == pytest.approx(g["onset"], rel=1e-3)
        assert float(row[4]) == pytest.approx(g["rho"], abs=5e-5)

    # the current ka/km is a horizontal line; moving it does not recompute nor stale the map
    shape_y = "document.getElementById('stability-plot').layout.shapes[0].y0"
    assert page.evaluate(f"() => {shape_y}") == 0.025
    board.set_value("#ka-ratio-num", "0.2")
    page.wait_for_function(f"() => {shape_y} === 0.2", timeout=WAIT_MS)
    assert board.hook("renders.stability") == 1
    assert not page.eval_on_selector("#panel-stability", "e => e.classList.contains('stale')")
    assert page.eval_on_selector("#stability-tongues tbody tr", "r => r.classList.contains('reached')")

    # another helix angle: the map is greyed with a note until Compute is pressed again
    board.set_value("#helix-angle-num", "25")
    page.wait_for_function(
        "() => document.getElementById('panel-stability').classList.contains('stale')", timeout=WAIT_MS
    )
    assert "stage changed" in error_text(board, "stability-stale")
    assert page.is_visible("#stability-stale")
    page.focus("#stab-ka-max")
    page.keyboard.press("Enter")  # the form submits from the keyboard
    board.wait("h.renders.stability > 1 && h.inFlight() === 0")
    assert board.hook("lastStabilityRequest.system.helix_angle_deg") == 25
    assert not page.eval_on_selector("#panel-stability", "e => e.classList.contains('stale')")
    assert page.is_hidden("#stability-stale")
    assert unexpected(board.console_errors) == []
    assert board.page_errors == []


def test_stability_ka_beyond_limits_shows_the_api_message(board: Dashboard, api: httpx.Client) -> None:
    page = board.page
    page.select_option("#stab-rows", "10")
    page.select_option("#stab-points", "100")
    ka = [round(0.15 * (i + 1), 12) for i in range(10)]
    answer = api.post(
        "/api/stability",
        json={
            "system": reference_dict(),
            "asymmetry": 0,
            "f_min_hz": 10,
            "f_max_hz": 5000,
            "n_points": 100,
            "ka_ratios": ka,
        },
    )
    assert answer.status_code == 422
    (item,) = answer.json()["detail"]
    assert item["loc"] == ["body", "ka_ratios"]

    page.fill("#stab-ka-max", "1.5")
    page.click("#stability-compute")
    wait_text(board, "stab-ka-max-error", item["msg"])
    assert page.get_attribute("#stab-ka-max", "aria-invalid") == "true"
    assert board.hook("renders.stability") == 0
    wait_text(board, "status-text", "input error")

    # not a number: flagged by the page, nothing sent
    sent: list[str] = []
    page.on("request", lambda request: sent.append(request.url) if "/api/stability" in request.url else None)
    page.fill("#stab-ka-max", "")
    wait_text(board, "stab-ka-max-error", "enter a number")
    page.click("#stability-compute")
    page.wait_for_timeout(200)
    assert sent == []

    # fixed: the message goes, the map comes
    page.fill("#stab-ka-max", "0.3")
    page.wait_for_function("() => document.getElementById('stab-ka-max-error').textContent === ''", timeout=WAIT_MS)
    assert page.get_attribute("#stab-ka-max", "aria-invalid") is None
    page.click("#stability-compute")
    board.wait("h.renders.stability === 1 && h.inFlight() === 0")
    assert board.hook("lastStabilityRequest.ka_ratios")[-1] == 0.3
    # and the live sweep still follows the controls
    count = board.hook("renderCount")
    board.set_value("#asymmetry", "0.1")
    board.wait_render_after(count, "h.lastSweepRequest.asymmetry === 0.1")
    assert board.page_errors == []
    assert all("422" in e for e in unexpected(board.console_errors))


# --------------------------------------------------------------------------- Campbell diagram
def campbell_rows(diagram: helidyn.CampbellDiagram) -> list[dict[str, Any]]:
    return [c.to_dict() for c in diagram.crossings]


def assert_table_is(board: Dashboard, crossings: list[dict[str, Any]]) -> None:
    rows = table_rows(board, "#campbell-table")
    assert len(rows) == len(crossings)
    largest = max(c["excitation_n"] for c in crossings)
    for i, (row, c) in enumerate(zip(rows, crossings, strict=True)):
        assert row[0] == str(i + 1)
        assert abs(float(row[1]) - c["speed_rpm"]) <= 0.05 + 1e-9, (i, row, c)
        assert abs(float(row[2]) - c["frequency_hz"]) <= 0.05 + 1e-9, (i, row, c)
        assert row[3] == (f"mesh {c['order']}×" if c["source"] == "mesh" else f"{c['source']} {c['order']}×")
        assert row[4] == str(c["mode_index"] + 1)
        assert row[5] == (c["symmetry"] or "–")
        assert row[6] == c["kind"]
        assert abs(float(row[7]) - 100 * c["mesh_energy_fraction"]) <= 0.05 + 1e-9
        if c["excitation_n"] > 1e-9 * largest:
            assert float(row[8]) == pytest.approx(c["excitation_n"], rel=5e-4)
        else:
            assert row[8] in ("0", "0 (round-off)")


def test_campbell_diagram_equals_campbell(board: Dashboard, api: httpx.Client) -> None:
    page = board.page
    assert board.hook("renders.campbell") == 0  # off screen: not asked yet
    page.locator("#panel-campbell").scroll_into_view_if_needed()
    board.wait("h.renders.campbell > 0 && h.inFlight() === 0")
    request = board.hook("lastCampbellRequest")
    assert request == {
        "system": reference_dict(),
        "asymmetry": 0,
        "speed_min_rpm": 100,
        "speed_max_rpm": 8000,
        "orders": [1, 2, 3],
        "n_points": 200,
    }
    direct = helidyn.campbell(helidyn.reference_stage(), 100.0, 8000.0, orders=(1, 2, 3), n_points=200)
    crossings = campbell_rows(direct)
    assert_table_is(board, crossings)
    assert crossings[0]["symmetry"] == "B"  # the seed stage: a symmetric load excites Type B modes only

    traces = plot_data(board, "campbell-plot")
    orders = [t for t in traces if t["name"] == "mesh orders k·N·n/60"]
    assert len(orders) == 3
    for trace, k in zip(orders, (1, 2, 3), strict=True):
        assert trace["x"] == pytest.approx(direct.speed_rpm.tolist(), rel=1e-14)
        assert trace["y"] == pytest.approx(direct.mesh_order_hz[k].tolist(), rel=1e-14)
    # natural frequencies: horizontal lines, coloured by class
    lines = [t for t in traces if t["name"].endswith(" modes")]
    drawn = sorted({y for t in lines for y in t["y"] if y is not None})
    elastic = sorted(
        {float(f) for f, kind in zip(direct.natural_frequencies_hz, direct.kind, strict=True) if kind != "rigid"}
    )
    assert drawn == pytest.approx(elastic, rel=1e-12)
    for t in lines:
        cls = t["name"].split()[1] if t["name"].startswith("Type") else None
        assert t["color"] == TYPE_COLOR[cls]
    # crossing markers where the table says
    markers = [t for t in traces if t["name"].startswith("crossing")]
    points = sorted((x, y) for t in markers for x, y in zip(t["x"], t["y"], strict=True))
    expected = sorted((c["speed_rpm"], c["frequency_hz"]) for c in crossings)
    np.testing.assert_allclose(np.array(points), np.array(expected), rtol=1e-12)

    # another speed range: recomputed (debounced) and again equal to the library
    count = board.hook("renders.campbell")
    page.fill("#cb-speed-min", "1000")
    page.fill("#cb-speed-max", "4000")
    board.wait(f"h.renders.campbell > {count} && h.lastCampbellRequest.speed_max_rpm === 4000 && h.inFlight() === 0")
    assert board.hook("lastCampbellRequest.speed_min_rpm") == 1000
    assert_table_is(board, campbell_rows(helidyn.campbell(helidyn.reference_stage(), 1000.0, 4000.0)))

    # the stage changes: an asymmetric load excites Type A modes too
    count = board.hook("renders.campbell")
    board.set_value("#asymmetry", "0.2")
    board.wait(f"h.renders.campbell > {count} && h.lastCampbellRequest.asymmetry === 0.2 && h.inFlight() === 0")
    asymmetric = campbell_rows(helidyn.campbell(helidyn.reference_stage().with_asymmetry(0.2), 1000.0, 4000.0))
    assert_table_is(board, asymmetric)
    assert any(c["symmetry"] == "A" and c["excitation_n"] > 1.0 for c in asymmetric)
    assert unexpected(board.console_errors) == []

    # speed min above max: the API's message beside speed max; the last valid diagram stays, greyed
    answer = api.post(
        "/api/campbell",
        json={"system": reference_dict(), "asymmetry": 0.2, "speed_min_rpm": 9000, "speed_max_rpm": 4000},
    )
    assert answer.status_code == 422
    (item,) = answer.json()["detail"]
    assert item["loc"] == ["body", "speed_max_rpm"]
    rows_before = table_rows(board, "#campbell-table")
    count = board.hook("renders.campbell")
    page.fill("#cb-speed-min", "9000")
    wait_text(board, "cb-speed-max-error", item["msg"])
    assert page.get_attribute("#cb-speed-max", "aria-invalid") == "true"
    assert page.eval_on_selector("#panel-campbell", "e => e.classList.contains('stale')")
    assert page.is_visible("#campbell-stale")
    assert table_rows(board, "#campbell-table") == rows_before
    assert board.hook("renders.campbell") == count

    # fixed: the message goes and the diagram follows again
    page.fill("#cb-speed-min", "500")
    board.wait(f"h.renders.campbell > {count} && h.inFlight() === 0")
    assert error_text(board, "cb-speed-max-error") == ""
    assert page.get_attribute("#cb-speed-max", "aria-invalid") is None
    assert not page.eval_on_selector("#panel-campbell", "e => e.classList.contains('stale')")
    fixed = helidyn.campbell(helidyn.reference_stage().with_asymmetry(0.2), 500.0, 4000.0)
    assert_table_is(board, campbell_rows(fixed))
    assert board.page_errors == []
    assert all("422" in e for e in unexpected(board.console_errors))


# --------------------------------------------------------------------------- parameter study
def test_study_curves_equal_study(board: Dashboard, api: httpx.Client) -> None:
    page = board.page
    page.select_option("#study-param", "helix_angle_deg")
    page.fill("#study-from", "10")
    page.fill("#study-to", "40")
    page.fill("#study-count", "7")
    page.check("#study-lin")
    assert not page.is_checked("#study-peaks")
    page.click("#study-compute")
    board.wait("h.renders.study > 0 && h.inFlight() === 0")

    values = [10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
    request = board.hook("lastStudyRequest")
    assert request == {
        "system": reference_dict(),
        "asymmetry": 0,
        "parameter": "helix_angle_deg",
        "values": values,
        "analyses": ["modes"],
    }
    direct = helidyn.study(helidyn.reference_stage(), "helix_angle_deg", values)
    traces = plot_data(board, "study-plot")
    elastic = [m for m in range(direct.frequencies_hz.shape[1]) if direct.kind[0][m] != "rigid"]
    assert sorted(t["meta"] for t in traces) == elastic  # one trace per tracked mode
    for t in traces:
        m = t["meta"]
        assert t["x"] == values
        np.testing.assert_allclose(t["y"], direct.frequencies_hz[:, m], rtol=1e-9, atol=0)
        classes = [row[m] for row in direct.symmetry]
        assert t["color"] == TYPE_COLOR[max(set(classes), key=classes.count)]
    # mode 2 falls as the helix angle rises (the library's own example)
    assert direct.frequencies_hz[0, 1] > direct.frequencies_hz[-1, 1]
    assert page.is_hidden("#study-peaks-wrap")
    # the current helix angle is marked
    assert page.evaluate("() => document.getElementById('study-plot').layout.shapes[0].x0") == 30

    # a value out of range: the API's message beside the control that set it
    answer = api.post(
        "/api/study",
        json={"system": reference_dict(), "asymmetry": 0, "parameter": "helix_angle_deg", "values": [10.0, 40.0, 70.0]},
    )
    assert answer.status_code == 422
    (item,) = answer.json()["detail"]
    page.fill("#study-to", "70")
    page.fill("#study-count", "3")
    page.click("#study-compute")
    wait_text(board, "study-to-error", item["msg"])
    assert page.get_attribute("#study-to", "aria-invalid") == "true"
    assert board.hook("renders.study") == 1
    page.fill("#study-to", "40")  # another request: the message goes
    page.wait_for_function("() => document.getElementById('study-to-error').textContent === ''", timeout=WAIT_MS)
    page.click("#study-compute")
    board.wait("h.renders.study === 2 && h.inFlight() === 0")
    assert board.hook("lastStudyRequest.values") == [10.0, 25.0, 40.0]
    assert all("422" in e for e in unexpected(board.console_errors))
    errors_so_far = len(board.console_errors)

    # the bearing stiffness scale with response peaks, about a stage whose bearings are doubled
    count = board.hook("renderCount")
    board.set_value("#bearing-scale-num", "2")  # the current stage: bearings × 2
    board.wait_render_after(count, "h.lastSweepRequest.system.gears[0].support_stiffness_n_per_m.x === 5.4e8")
    page.select_option("#study-param", "support_scale")
    assert page.text_content("#study-from-unit") == "×"
    page.fill("#study-from", "0.5")
    page.fill("#study-to", "2")
    page.fill("#study-count", "4")
    page.check("#study-log")
    page.check("#study-peaks")
    page.click("#study-compute")
    board.wait("h.renders.study === 3 && h.inFlight() === 0")

    request = board.hook("lastStudyRequest")
    np.testing.assert_allclose(request["values"], np.geomspace(0.5, 2.0, 4), rtol=1e-11)
    # the study scales the loaded bearings itself: the request carries them unscaled
    assert request["system"] == reference_dict()
    assert {k: request[k] for k in ("parameter", "analyses", "f_min_hz", "f_max_hz", "n_points", "outputs")} == {
        "parameter": "support_scale",
        "analyses": ["modes", "peaks"],
        "f_min_hz": 10,
        "f_max_hz": 5000,
        "n_points": 500,
        "outputs": DEFAULT_OUTPUTS,
    }
    values = request["values"]
    direct = helidyn.study(
        helidyn.reference_stage(),
        "support_scale",
        values,
        analyses=("modes", "peaks"),
        frequencies_hz=linear_frequencies(10.0, 5000.0, 500),
        outputs=DEFAULT_OUTPUTS,
    )
    for t in plot_data(board, "study-plot"):
        np.testing.assert_allclose(t["y"], direct.frequencies_hz[:, t["meta"]], rtol=1e-9, atol=0)
    assert page.is_visible("#study-peaks-plot")
    peaks = {t["name"].split()[0]: t for t in plot_data(board, "study-peaks-plot")}
    assert sorted(peaks) == sorted(DEFAULT_OUTPUTS)
    for dof, t in peaks.items():
        assert t["x"] == values
        np.testing.assert_allclose(t["y"], direct.peak_rms_m[dof] * 1e6, rtol=1e-9, atol=1e-15)  # µm
        np.testing.assert_allclose(t["customdata"], direct.peak_frequency_hz[dof], rtol=1e-12)
    assert max(peaks["u2"]["y"]) > 1.0  # micrometres, not metres
    assert page.evaluate("() => document.getElementById('study-plot').layout.xaxis.type") == "log"
    assert page.evaluate("() => document.getElementById('study-peaks-plot').layout.shapes[0].x0") == 2

    # moving the studied control moves the marker only; another control stales the study
    board.set_value("#bearing-scale-num", "1.5")
    page.wait_for_function("() => document.getElementById('study-plot').layout.shapes[0].x0 === 1.5", timeout=WAIT_MS)
    assert not page.eval_on_selector("#panel-study", "e => e.classList.contains('stale')")
    board.set_value("#damping-ratio-num", "0.03")
    page.wait_for_function("() => document.getElementById('panel-study').classList.contains('stale')", timeout=WAIT_MS)
    assert board.hook("renders.study") == 3
    assert unexpected(board.console_errors[errors_so_far:]) == []
    assert board.page_errors == []
