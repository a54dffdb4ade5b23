"""The dashboard at ``/`` in a real browser (Debian's chromium through playwright), against a live app.

Each test opens its own page and closes it; every wait has a time limit.  Expectations come from
outside the page: the API answered directly (httpx) and facts of the seed document (Table 2, the
exact suppression of y2 under a symmetric load).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.browser.dashboard_page import DEFAULT_OUTPUTS, WAIT_MS, Dashboard, open_dashboard, unexpected

#: The seed document's Table 2, first four frequencies (Hz).
TABLE2_START = [0.0, 612.1, 891.5, 1019.9]


@pytest.fixture
def dashboard(context: Any, live_url: str) -> Iterator[Dashboard]:
    with open_dashboard(context, live_url, "h.ready && h.renderCount > 0 && h.renders.modes > 0") as board:
        yield board


def sweep_body(system: dict[str, Any], asymmetry: float) -> dict[str, Any]:
    """What the page asks for with its default settings (an independent statement of them)."""
    return {
        "system": system,
        "f_min_hz": 10.0,
        "f_max_hz": 5000.0,
        "n_points": 500,
        "outputs": DEFAULT_OUTPUTS,
        "asymmetry": asymmetry,
    }


def api_sweep(api: httpx.Client, body: dict[str, Any]) -> dict[str, Any]:
    answer = api.post("/api/sweep", json=body)
    assert answer.status_code == 200, answer.text
    return answer.json()


# --------------------------------------------------------------------------- loading
def test_page_loads_with_data_and_no_console_errors(
    dashboard: Dashboard, api: httpx.Client, reference: dict[str, Any]
) -> None:
    board = dashboard
    board.wait("h.inFlight() === 0 && h.renders.time > 0 && h.renders.peak > 0")
    assert unexpected(board.console_errors) == []
    assert board.page_errors == []

    traces = board.traces()
    assert len(traces) == len(DEFAULT_OUTPUTS)
    expected = api_sweep(api, sweep_body(reference, 0.0))
    for dof in DEFAULT_OUTPUTS:
        trace = board.trace_of(dof)
        assert trace["x"] == expected["frequency_hz"]
        assert trace["y"] == pytest.approx([v * 1e6 for v in expected["rms_m"][dof]], rel=1e-12, abs=0)
    # non-zero data: the symmetric load drives z2 and u2 by micrometres (seed Figure 1)
    assert max(board.trace_of("z2")["y"]) > 1.0
    assert max(board.trace_of("u2")["y"]) > 1.0

    # the mode table is the seed's Table 2
    cells = board.page.eval_on_selector_all(
        "#mode-table tbody tr", "rows => rows.map(r => Array.from(r.cells).map(c => c.textContent.trim()))"
    )
    assert len(cells) == 18
    assert [float(row[1]) for row in cells[:4]] == TABLE2_START
    assert cells[1][2:4] == ["A", "mesh"]


def test_viewer_panel_follows_the_viewer_page(dashboard: Dashboard, api: httpx.Client) -> None:
    board = dashboard
    status = api.get("/viewer/").status_code
    board.wait("h.viewer !== null")
    hidden = board.page.evaluate("() => document.getElementById('viewer-panel').hidden")
    if status != 200:  # 404: no viewer; 503: switched off
        assert hidden, f"the viewer panel must be hidden while /viewer/ answers {status}"
    else:
        assert not hidden
        assert board.page.get_attribute("#viewer-frame", "src") == "/viewer/"


# --------------------------------------------------------------------------- the asymmetry
def test_asymmetry_slider_switches_y2_on_and_off(dashboard: Dashboard) -> None:
    board = dashboard
    # symmetric load: y2 is exactly zero in this model, round-off only (~1e-21 m)
    assert board.hook("lastSweepRequest.asymmetry") == 0
    assert max(abs(v) for v in board.trace_of("y2")["y"]) < 1e-9  # µm

    count = board.hook("renderCount")
    board.set_value("#asymmetry", "0.1")
    board.wait_render_after(count, "h.lastSweepRequest.asymmetry === 0.1")
    assert board.page.input_value("#asymmetry-num") == "0.1"
    y2 = board.trace_of("y2")["y"]
    # the seed's Figure 1 at e = 0.1: y2 peaks at 0.725 µm near 612 Hz; a 500-point grid sees a little less
    assert 0.5 < max(y2) <= 0.73
    assert sum(v > 0.01 for v in y2) > 100  # a curve, not a spike

    count = board.hook("renderCount")
    board.set_value("#asymmetry", "0")
    board.wait_render_after(count, "h.lastSweepRequest.asymmetry === 0")
    assert max(abs(v) for v in board.trace_of("y2")["y"]) < 1e-9
    assert unexpected(board.console_errors) == []


def test_keyboard_steps_the_asymmetry(dashboard: Dashboard) -> None:
    board = dashboard
    board.page.focus("#asymmetry")
    for step in range(1, 4):
        count = board.hook("renderCount")
        board.page.keyboard.press("ArrowRight")
        board.wait_render_after(count, f"Math.abs(h.lastSweepRequest.asymmetry - {step / 100}) < 1e-12")
    assert board.hook("lastRenderMs") > 0
    assert max(board.trace_of("y2")["y"]) > 0.1


def test_the_next_slider_step_is_prefetched_and_equals_the_api(
    dashboard: Dashboard, api: httpx.Client, reference: dict[str, Any]
) -> None:
    board = dashboard
    board.page.focus("#asymmetry")
    count = board.hook("renderCount")
    board.page.keyboard.press("ArrowRight")  # e = 0.01, computed
    board.wait_render_after(count, "Math.abs(h.lastSweepRequest.asymmetry - 0.01) < 1e-12")
    # once idle, the page fetches e = 0.02 and e = 0 ahead (0 is already cached from the start)
    board.wait("h.prefetches >= 1 && h.inFlight() === 0")
    board.page.wait_for_timeout(300)
    count = board.hook("renderCount")
    board.page.keyboard.press("ArrowRight")  # e = 0.02: from the cache
    board.wait_render_after(count, "Math.abs(h.lastSweepRequest.asymmetry - 0.02) < 1e-12")
    phases = board.hook("lastPhases")
    assert phases["cached"] or phases["prefetched"]
    shown = board.hook("lastSweep")
    direct = api_sweep(api, sweep_body(reference, 0.02))
    assert shown["rms_m"] == direct["rms_m"] and shown["frequency_hz"] == direct["frequency_hz"]
    # switched off, every step is computed afresh
    board.page.evaluate("() => { window.helidyn.prefetch = false; }")
    before = board.hook("prefetches")
    count = board.hook("renderCount")
    board.page.keyboard.press("ArrowRight")
    board.wait_render_after(count, "Math.abs(h.lastSweepRequest.asymmetry - 0.03) < 1e-12")
    board.page.wait_for_timeout(300)
    assert board.hook("prefetches") == before


def test_a_slow_answer_is_followed_by_the_latest_input_only(dashboard: Dashboard) -> None:
    """Inputs made while an answer is slow coalesce: the latest one is drawn next, older ones never."""
    board = dashboard
    page = board.page
    held: list[Any] = []

    def hold_first(route: Any) -> None:
        body = json.loads(route.request.post_data or "{}")
        if body.get("asymmetry") == 0.2 and not held:
            held.append(route)  # answered only when the test says so
        else:
            route.continue_()

    page.route("**/api/sweep", hold_first)
    try:
        log_start = len(board.hook("renderLog"))
        board.set_value("#asymmetry", "0.2")
        board.until(lambda: bool(held), "the request for e = 0.2")
        for value in ("0.3", "0.35", "0.4"):
            board.set_value("#asymmetry", value)
        page.wait_for_timeout(150)
        assert len(board.hook("renderLog")) == log_start  # nothing drawn while the answer is held
        held[0].continue_()
        board.wait("h.lastSweepRequest.asymmetry === 0.4 && h.inFlight() === 0")
    finally:
        page.unroute("**/api/sweep")
    log = board.hook("renderLog")[log_start:]
    assert [entry["asymmetry"] for entry in log] == [0.2, 0.4]
    assert [entry["seq"] for entry in log] == sorted({entry["seq"] for entry in log})
    assert page.input_value("#asymmetry-num") == "0.4"


# --------------------------------------------------------------------------- input errors
@pytest.mark.parametrize(
    ("control", "bad", "good", "field_name"),
    [
        ("damping-ratio", "-0.1", "0.02", "damping_ratio"),
        ("helix-angle", "70", "30", "helix_angle_deg"),
    ],
)
def test_invalid_input_shows_the_api_message_beside_its_control(
    dashboard: Dashboard,
    api: httpx.Client,
    reference: dict[str, Any],
    control: str,
    bad: str,
    good: str,
    field_name: str,
) -> None:
    board = dashboard
    page = board.page
    # the API's own answer to the same mistake
    system = {**reference, field_name: float(bad)}
    answer = api.post("/api/sweep", json=sweep_body(system, 0.0))
    assert answer.status_code == 422
    (item,) = answer.json()["detail"]
    assert item["loc"] == ["body", "system", field_name]

    board.set_value(f"#{control}-num", bad)
    page.wait_for_function(
        "([id, msg]) => document.getElementById(id).textContent.includes(msg)",
        arg=[f"{control}-error", item["msg"]],
        timeout=WAIT_MS,
    )
    assert page.get_attribute(f"#{control}-num", "aria-invalid") == "true"
    # beside its control: inside the control's own field, and no other control shows it
    assert page.eval_on_selector(f"#{control}-error", "e => e.closest('.field').id") == f"{control}-field"
    others = page.eval_on_selector_all(
        ".field-error",
        "(els, id) => els.filter(e => e.id !== id && e.textContent.trim()).map(e => e.id)",
        f"{control}-error",
    )
    assert others == []

    # the page keeps working: fix it, the error goes and the plot follows the next change
    count = board.hook("renderCount")
    board.set_value(f"#{control}-num", good)
    board.wait_render_after(count, f"document.getElementById('{control}-error').textContent === ''")
    assert page.get_attribute(f"#{control}-num", "aria-invalid") is None
    count = board.hook("renderCount")
    board.set_value("#asymmetry", "0.1")
    board.wait_render_after(count, "h.lastSweepRequest.asymmetry === 0.1")
    assert max(board.trace_of("y2")["y"]) > 0.1
    assert board.page_errors == []
    # the only console errors are the API's 422 answers (the browser logs them) and the optional viewer
    assert all("422" in e for e in unexpected(board.console_errors))


def test_a_field_that_is_not_a_number_is_flagged_locally(dashboard: Dashboard) -> None:
    board = dashboard
    page = board.page
    board.set_value("#input-torque-num", "")
    page.wait_for_function("() => document.getElementById('input-torque-error').textContent !== ''", timeout=WAIT_MS)
    count = board.hook("renderCount")
    board.set_value("#input-torque-num", "1000")
    board.wait_render_after(count, "h.lastSweepRequest.system.gears.some(g => g.torque_nm === 1000)")
    assert page.text_content("#input-torque-error") == ""


# --------------------------------------------------------------------------- exports
def test_csv_and_json_exports_equal_the_api(
    dashboard: Dashboard, api: httpx.Client, reference: dict[str, Any], tmp_path: Path
) -> None:
    board = dashboard
    page = board.page
    count = board.hook("renderCount")
    board.set_value("#asymmetry", "0.1")
    board.wait_render_after(count, "h.lastSweepRequest.asymmetry === 0.1")

    body = sweep_body(reference, 0.1)
    assert board.hook("lastSweepRequest") == body  # the page asked what the test asks
    expected = api_sweep(api, body)

    with page.expect_download(timeout=WAIT_MS) as info:
        page.click("#export-csv")
    path = tmp_path / "sweep.csv"
    info.value.save_as(path)
    rows = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))
    header, values = rows[0], rows[1:]
    meshes = list(expected["dynamic_factor"])
    assert header == [
        "frequency_hz",
        *(f"rms_{d}_m" for d in DEFAULT_OUTPUTS),
        *(f"dynamic_factor_{m}" for m in meshes),
        *(f"dte_rms_{m}_m" for m in meshes),
        *(f"mesh_force_rms_{m}_n" for m in meshes),
    ]
    assert len(values) == len(expected["frequency_hz"]) == 500
    columns = [
        expected["frequency_hz"],
        *(expected["rms_m"][d] for d in DEFAULT_OUTPUTS),
        *(expected["dynamic_factor"][m] for m in meshes),
        *(expected["dte_rms_m"][m] for m in meshes),
        *(expected["mesh_force_rms_n"][m] for m in meshes),
    ]
    for i, row in enumerate(values):
        for j, cell in enumerate(row):
            want = columns[j][i]
            if want is None:
                assert cell == ""
            else:
                assert float(cell) == want, (header[j], i, cell, want)  # exact: shortest round-trip text
    assert any(float(v) > 0 for v in (row[3] for row in values))  # y2 is there under asymmetry

    with page.expect_download(timeout=WAIT_MS) as info:
        page.click("#export-json")
    path = tmp_path / "sweep.json"
    info.value.save_as(path)
    exported = json.loads(path.read_text(encoding="utf-8"))
    assert exported.pop("request") == body
    assert exported == expected


# --------------------------------------------------------------------------- systems
def test_download_and_upload_of_the_system(
    dashboard: Dashboard, api: httpx.Client, reference: dict[str, Any], tmp_path: Path
) -> None:
    board = dashboard
    page = board.page
    count = board.hook("renderCount")
    board.set_value("#asymmetry", "0.2")
    board.set_value("#damping-ratio-num", "0.03")
    board.wait_render_after(
        count, "h.lastSweepRequest.asymmetry === 0.2 && h.lastSweepRequest.system.damping_ratio === 0.03"
    )

    with page.expect_download(timeout=WAIT_MS) as info:
        page.click("#download-system")
    path = tmp_path / "stage.json"
    info.value.save_as(path)
    saved = json.loads(path.read_text(encoding="utf-8"))
    # the system schema in SI units, the asymmetry applied to the second input's torque
    assert api.post("/api/system/check", json={"system": saved}).status_code == 200
    assert saved["damping_ratio"] == 0.03
    torques = {g["name"]: g["torque_nm"] for g in saved["gears"]}
    assert torques["1"] == 1130.0
    assert torques["3"] == pytest.approx(0.8 * 1130.0, rel=1e-12)
    assert saved["gears"][0]["support_stiffness_n_per_m"] == reference["gears"][0]["support_stiffness_n_per_m"]

    # back in, after a reset to the preset: the controls show the file again
    page.select_option("#preset", "three_pinion")
    board.wait("h.lastSweepRequest && !('asymmetry' in h.lastSweepRequest)")
    count = board.hook("renderCount")
    page.set_input_files("#upload-system", str(path))
    board.wait_render_after(count, "h.lastSweepRequest.asymmetry === 0.2")
    assert page.input_value("#asymmetry-num") == "0.2"
    assert page.input_value("#damping-ratio-num") == "0.03"
    assert board.hook("lastSweepRequest.system.damping_ratio") == 0.03

    # an invalid file is refused with the API's message; the current system stays
    bad = json.loads(path.read_text(encoding="utf-8"))
    bad["gears"][1]["mass_kg"] = -1.0
    bad_path = tmp_path / "bad.json"
    bad_path.write_text(json.dumps(bad), encoding="utf-8")
    message = api.post("/api/system/check", json={"system": bad}).json()["detail"][0]["msg"]
    page.set_input_files("#upload-system", str(bad_path))
    page.wait_for_function(
        "msg => document.getElementById('system-error').textContent.includes(msg)", arg=message, timeout=WAIT_MS
    )
    assert board.hook("lastSweepRequest.system.gears[1].mass_kg") > 0


def test_three_pinion_preset_has_no_asymmetry(dashboard: Dashboard) -> None:
    board = dashboard
    page = board.page
    count = board.hook("renderCount")
    page.select_option("#preset", "three_pinion")
    board.wait_render_after(count, "h.lastSweepRequest.system.name === 'three_pinion'")
    assert page.is_disabled("#asymmetry")
    assert "asymmetry" not in board.hook("lastSweepRequest")
    board.wait("h.renders.modes > 1")
    rows = page.eval_on_selector_all("#mode-table tbody tr", "rows => rows.length")
    assert rows == 24  # 4 gears x 6 DOF
    assert page.is_visible("#peak-plot .panel-msg")  # the peak-vs-e study needs two inputs

    peaks = board.hook("renders.peak")
    page.select_option("#preset", "reference")
    board.wait(f"h.renders.peak > {peaks} && h.lastSweepRequest.system.name === 'reference'")
    assert page.is_enabled("#asymmetry")
    assert page.query_selector("#peak-plot .panel-msg") is None
    assert len(page.evaluate("() => document.getElementById('peak-plot').data")) == 2
    assert unexpected(board.console_errors) == []


# --------------------------------------------------------------------------- the viewer contract
def test_choosing_a_mode_tells_the_viewer(dashboard: Dashboard, reference: dict[str, Any]) -> None:
    board = dashboard
    page = board.page
    posted: list[dict[str, Any]] = []

    def capture(route: Any) -> None:
        posted.append(json.loads(route.request.post_data or "{}"))
        route.fulfill(status=404, content_type="application/json", body='{"detail": "Not Found"}')

    page.route("**/api/viewer/state", capture)
    try:
        page.click("#mode-table tbody tr[data-index='10']")
        board.until(lambda: bool(posted), "POST /api/viewer/state")
        assert posted[-1] == {"system": reference, "asymmetry": 0, "view": "mode", "mode_index": 10}
        assert page.get_attribute("#mode-table tbody tr[data-index='10']", "aria-selected") == "true"

        # keyboard: the next row
        page.keyboard.press("ArrowDown")
        board.until(lambda: posted[-1].get("mode_index") == 11, "the next mode")

        page.evaluate("() => document.getElementById('viewer-panel').hidden = false")
        page.click("#show-operating")
        board.until(lambda: posted[-1].get("view") == "operating", "the operating view")
        assert posted[-1] == {"system": reference, "asymmetry": 0, "view": "operating", "f_mesh_hz": 2160}
    finally:
        page.unroute("**/api/viewer/state")
    assert board.page_errors == []
