"""The dashboard's tooth-separation (backlash) toggle in a real browser.

Each test opens its own page; every wait has a time limit.  The page's request is stated here
independently, and what the sweep plot and the panel show is compared with the API's answer to that
same body (the API itself is compared with helidyn.nonlinear_sweep in tests/api).  Grids are 30 points
per branch on ranges where the motion is periodic, so that each computation takes a few seconds.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from tests.browser.dashboard_page import DEFAULT_OUTPUTS, WAIT_MS, Dashboard, open_dashboard, unexpected

DOFS = [c + g for g in ("2", "1", "3") for c in ("x", "y", "z", "wx", "wy", "u")]  # the reference stage's


@pytest.fixture
def board(context: Any, live_url: str) -> Iterator[Dashboard]:
    with open_dashboard(context, live_url, "h.ready && h.renderCount > 0 && h.renders.modes > 0") as board:
        try:
            yield board
        finally:
            # a computation still running would hold a server worker for the next test: let it finish
            board.page.wait_for_function("() => !window.helidyn.nonlinearBusy()", timeout=WAIT_MS)


def nonlinear_body(system: dict[str, Any], f_min: float, f_max: float, backlash_um: float | None) -> dict[str, Any]:
    """What the page asks for (an independent statement of its documented request)."""
    body: dict[str, Any] = {
        "system": system,
        "f_min_hz": f_min,
        "f_max_hz": f_max,
        "n_points": 30,
        "directions": ["up", "down"],
        "outputs": DOFS,
        "asymmetry": 0.0,
    }
    if backlash_um is not None:
        body["backlash_m"] = backlash_um / 1e6
    return body


def sweep_traces(board: Dashboard) -> dict[str, dict[str, Any]]:
    data = board.page.evaluate(
        """() => document.getElementById('sweep-plot').data.map(t => ({
            name: t.name, x: Array.from(t.x), y: Array.from(t.y), opacity: t.opacity === undefined ? 1 : t.opacity,
            dash: t.line ? t.line.dash || 'solid' : null, width: t.line ? t.line.width : null,
            color: t.line ? t.line.color : null,
        }))"""
    )
    return {t["name"]: t for t in data}


def branch_trace(traces: dict[str, dict[str, Any]], dof: str, direction: str) -> dict[str, Any]:
    matches = [t for name, t in traces.items() if name.split()[:2] == [dof, direction]]
    assert len(matches) == 1, list(traces)
    assert "(backlash)" in matches[0]["name"]
    return matches[0]


def table_rows(board: Dashboard) -> list[list[str]]:
    return board.page.eval_on_selector_all(
        "#backlash-table tbody tr", "rows => rows.map(r => Array.from(r.cells).map(c => c.textContent.trim()))"
    )


def switch_on(board: Dashboard) -> None:
    """Switch the nonlinear sweep on from the keyboard and wait for its first answer."""
    board.page.focus("#backlash-on")
    board.page.keyboard.press("Space")
    assert board.page.is_checked("#backlash-on")
    board.wait("h.renders.nonlinear > 0 && !h.nonlinearBusy()")


def test_branches_equal_the_api_with_separation(board: Dashboard, api: httpx.Client, reference: dict[str, Any]) -> None:
    page = board.page
    assert page.is_hidden("#panel-backlash")
    unlabelled = page.eval_on_selector_all(
        "#backlash-on, #backlash, #backlash-points",
        "els => els.filter(e => !e.labels || !e.labels.length).map(e => e.id)",
    )
    assert unlabelled == []
    # a light load separates the teeth above the mesh resonance (2600–2900 Hz: periodic, contact lost)
    count = board.hook("renderCount")
    board.set_value("#input-torque-num", "50")
    board.set_value("#f-min", "2600")
    board.set_value("#f-max", "2900")
    page.select_option("#backlash-points", "30")
    board.wait_render_after(count, "h.lastSweepRequest.f_min_hz === 2600 && h.lastSweepRequest.f_max_hz === 2900")
    assert board.hook("renders.nonlinear") == 0  # nothing is computed while the toggle is off

    switch_on(board)
    system = copy.deepcopy(reference)
    for gear in system["gears"]:
        if gear["name"] in ("1", "3"):
            gear["torque_nm"] = 50.0
    body = nonlinear_body(system, 2600.0, 2900.0, 40.0)
    assert board.hook("lastNonlinearRequest") == body
    answer = api.post("/api/nonlinear-sweep", json=body)
    assert answer.status_code == 200, answer.text
    expected = answer.json()
    assert board.hook("lastNonlinear") == expected

    traces = sweep_traces(board)
    for dof in DEFAULT_OUTPUTS:
        linear = traces[next(name for name in traces if name.split()[:2] == [dof, "linear"])]
        assert linear["opacity"] < 1  # drawn fainter behind the branches
        up, down = branch_trace(traces, dof, "up"), branch_trace(traces, dof, "down")
        for trace, direction in ((up, "up"), (down, "down")):
            assert trace["x"] == expected["frequency_hz"]
            assert trace["y"] == [v * 1e6 for v in expected["branches"][direction]["rms_m"][dof]]
            assert trace["color"] == linear["color"]
        assert up["dash"] == "solid" and down["dash"] == "dash" and up["width"] > down["width"]

    # the panel: per mesh the largest time apart (%) and where, per branch
    assert page.is_visible("#panel-backlash")
    rows = table_rows(board)
    f = expected["frequency_hz"]
    assert [r[0] for r in rows] == ["1-2", "3-2"]
    for row in rows:
        mesh = row[0]
        assert row[1] == "40"
        for direction, cells in (("up", row[3:5]), ("down", row[5:7])):
            apart = expected["branches"][direction]["loss_of_contact_fraction"][mesh]
            i = int(np.argmax(apart))
            assert apart[i] > 0.05
            assert cells == [f"{apart[i] * 100:.1f}", f"{f[i]:.0f}"]
    assert "teeth apart up to" in page.text_content("#backlash-status-text")
    assert board.page_errors == []
    assert unexpected(board.console_errors) == []


def test_large_backlash_branches_coincide_and_files_carry_it(
    board: Dashboard, api: httpx.Client, reference: dict[str, Any], tmp_path: Path
) -> None:
    page = board.page
    page.select_option("#backlash-points", "30")
    board.set_value("#backlash", "1000")
    switch_on(board)
    body = nonlinear_body(reference, 10, 5000, 1000.0)
    assert board.hook("lastNonlinearRequest") == body
    expected = api.post("/api/nonlinear-sweep", json=body).json()
    assert board.hook("lastNonlinear") == expected
    # under the full load the teeth never part: one steady state, whichever way the sweep goes
    for branch in expected["branches"].values():
        assert all(v == 0 for values in branch["loss_of_contact_fraction"].values() for v in values)
        assert branch["period_multiple"] == [1] * 30
    traces = sweep_traces(board)
    for dof in ("z2", "u2"):
        up, down = branch_trace(traces, dof, "up"), branch_trace(traces, dof, "down")
        assert up["y"] == [v * 1e6 for v in expected["branches"]["up"]["rms_m"][dof]]
        np.testing.assert_allclose(up["y"], down["y"], rtol=1e-9, atol=1e-9 * max(up["y"]))
    rows = table_rows(board)
    assert [r[3] for r in rows] == ["0", "0"] and [r[-1] for r in rows] == ["nowhere", "nowhere"]
    assert "agree" in page.text_content("#backlash-notes")
    assert "contact never lost" in page.text_content("#backlash-status-text")

    # Save JSON: with the toggle on, the backlash of the control on every mesh
    with page.expect_download(timeout=WAIT_MS) as info:
        page.click("#download-system")
    path = tmp_path / "stage.json"
    info.value.save_as(path)
    saved = json.loads(path.read_text(encoding="utf-8"))
    assert [m["backlash_m"] for m in saved["meshes"]] == [1e-3, 1e-3]
    assert api.post("/api/system/check", json={"system": saved}).status_code == 200

    # Open JSON: a file's own backlash (here different per mesh) comes into the control and goes as it is
    saved["meshes"][0]["backlash_m"] = 30e-6
    saved["meshes"][1]["backlash_m"] = 35e-6
    path.write_text(json.dumps(saved), encoding="utf-8")
    drawn = board.hook("renders.nonlinear")
    page.set_input_files("#upload-system", str(path))
    board.wait(f"h.renders.nonlinear > {drawn} && !h.nonlinearBusy()")
    assert page.input_value("#backlash") == "30"
    request = board.hook("lastNonlinearRequest")
    assert "backlash_m" not in request
    assert [m["backlash_m"] for m in request["system"]["meshes"]] == [30e-6, 35e-6]
    assert [r[1] for r in table_rows(board)] == ["30", "35"]

    # switched off: the linear plot as before, the panel hidden; Save keeps the file's values
    page.click("#backlash-on")
    page.wait_for_function(
        "() => !document.getElementById('sweep-plot').data.some(t => t.name.includes('backlash'))", timeout=WAIT_MS
    )
    traces = sweep_traces(board)
    assert set(traces) >= {"z2", "u2"} and traces["z2"]["opacity"] == 1
    assert page.is_hidden("#panel-backlash")
    with page.expect_download(timeout=WAIT_MS) as info:
        page.click("#download-system")
    info.value.save_as(path)
    assert [m["backlash_m"] for m in json.loads(path.read_text(encoding="utf-8"))["meshes"]] == [30e-6, 35e-6]
    assert board.page_errors == []
    assert unexpected(board.console_errors) == []


def test_invalid_backlash_shows_the_api_message(board: Dashboard, api: httpx.Client, reference: dict[str, Any]) -> None:
    page = board.page
    page.select_option("#backlash-points", "30")
    switch_on(board)
    drawn = board.hook("renders.nonlinear")

    answer = api.post("/api/nonlinear-sweep", json=nonlinear_body(reference, 10, 5000, -5.0))
    assert answer.status_code == 422
    (item,) = answer.json()["detail"]
    assert item["loc"] == ["body", "backlash_m"]
    board.set_value("#backlash", "-5")
    page.wait_for_function(
        "msg => document.getElementById('backlash-error').textContent.includes(msg)", arg=item["msg"], timeout=WAIT_MS
    )
    assert page.get_attribute("#backlash", "aria-invalid") == "true"
    # beside its control: in the sidebar's tooth-separation group, and no other control shows it
    group = page.eval_on_selector("#backlash-error", "e => e.closest('section').getAttribute('aria-labelledby')")
    assert group == "g-backlash"
    others = page.eval_on_selector_all(
        ".field-error", "els => els.filter(e => e.id !== 'backlash-error' && e.textContent.trim()).map(e => e.id)"
    )
    assert others == []
    assert "not computed" in page.text_content("#backlash-status-text")
    board.wait("!h.nonlinearBusy()")
    # the last valid branches stay, greyed
    assert branch_trace(sweep_traces(board), "z2", "up")["opacity"] < 1

    # not a number: flagged by the page, nothing sent
    board.set_value("#backlash", "")
    page.wait_for_function("() => document.getElementById('backlash-error').textContent === 'enter a number'")

    # the page keeps working: the linear sweep follows e, and a valid backlash brings the branches back
    count = board.hook("renderCount")
    board.set_value("#asymmetry", "0.1")
    board.wait_render_after(count, "h.lastSweepRequest.asymmetry === 0.1")
    board.set_value("#backlash", "40")
    board.wait(f"h.renders.nonlinear > {drawn} && h.lastNonlinearRequest.asymmetry === 0.1 && !h.nonlinearBusy()")
    assert page.text_content("#backlash-error") == ""
    assert page.get_attribute("#backlash", "aria-invalid") is None
    assert board.hook("lastNonlinearRequest.backlash_m") == 40e-6
    up = branch_trace(sweep_traces(board), "y2", "up")
    assert up["opacity"] == 1 and max(up["y"]) > 0.01  # y2 moves under the asymmetry, with backlash too
    assert board.page_errors == []
    # the only console errors are the API's 422 answers (the browser logs them) and the optional viewer
    assert all("422" in e for e in unexpected(board.console_errors))
