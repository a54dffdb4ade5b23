"""``helidyn batch``: a job without a server, CSV or JSON results equal to run_case."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from helidyn.batch import JobSpec, run_case
from helidyn.cli import main

SPEC = {
    "grid": {"asymmetry": [0.0, 0.1, 0.2, 1.2], "helix_angle_deg": [20.0, 30.0]},
    "analyses": {"sweep": {"f_min_hz": 100.0, "f_max_hz": 3000.0, "n_points": 50, "outputs": ["y2", "u2"]}},
}


def write_spec(tmp_path: Path, data: object) -> Path:
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_batch_writes_csv_equal_to_run_case(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "results.csv"
    code = main(["batch", str(write_spec(tmp_path, SPEC)), "--out", str(out), "--workers", "2"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "8 cases (6 done, 2 failed)" in captured.err
    rows = list(csv.DictReader(out.open(encoding="utf-8")))
    spec = JobSpec.from_dict(SPEC)
    assert [int(row["index"]) for row in rows] == list(range(8))
    for row in rows:
        record = run_case(spec.base, spec.case(int(row["index"])), spec.analyses)
        assert row["status"] == record["status"]
        if record["status"] == "done":
            assert float(row["peak_rms_y2_m"]) == record["peaks"]["rms_m"]["y2"]
            assert float(row["peak_frequency_u2_hz"]) == record["peaks"]["frequency_hz"]["u2"]
            assert float(row["mode_2_frequency_hz"]) == record["frequencies_hz"][1]
        else:
            assert row["error"] == record["error"] and "asymmetry" in row["error"]


def test_batch_json_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "results.json"
    data = {"cases": [{"damping_ratio": 0.05}, {"gears.2.mass_kg": 6.0}], "analyses": {"modes": True}}
    assert main(["batch", str(write_spec(tmp_path, data)), "--out", str(out), "--workers", "1"]) == 0
    spec = JobSpec.from_dict(data)
    cases = json.loads(out.read_text(encoding="utf-8"))["cases"]
    assert cases == [
        {"index": i, "parameters": spec.case(i), **run_case(spec.base, spec.case(i), spec.analyses)} for i in (0, 1)
    ]
    capsys.readouterr()


def test_batch_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["batch", str(write_spec(tmp_path, {"grid": {"nope": [1.0]}}))]) == 2
    assert "grid.nope: unknown parameter 'nope'" in capsys.readouterr().err
    assert main(["batch", str(tmp_path / "missing.json")]) == 2
    assert "cannot read job spec" in capsys.readouterr().err
    assert main(["batch", str(write_spec(tmp_path, SPEC)), "--executor", "local", "--scheduler", "tcp://x:1"]) == 2
    assert "--scheduler needs --executor dask" in capsys.readouterr().err


def test_serve_takes_the_executor_options(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import uvicorn

    seen: dict[str, object] = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **options: seen.update(app=app, **options))
    monkeypatch.setenv("HELIDYN_DATA_DIR", str(tmp_path))
    monkeypatch.delenv("HELIDYN_DASK_SCHEDULER", raising=False)
    monkeypatch.delenv("HELIDYN_EXECUTOR", raising=False)
    assert main(["serve", "--port", "0", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:8786"]) == 0
    settings = seen["app"].state.settings  # type: ignore[attr-defined]
    assert (settings.executor, settings.dask_scheduler, settings.data_dir) == (
        "dask",
        "tcp://127.0.0.1:8786",
        str(tmp_path),
    )
    assert seen["host"] == "127.0.0.1"
    assert main(["serve", "--port", "0"]) == 0
    assert seen["app"].state.settings.executor == "local"  # type: ignore[attr-defined]
    monkeypatch.setenv("HELIDYN_DASK_SCHEDULER", "tcp://127.0.0.1:9999")
    assert main(["serve", "--port", "0"]) == 0
    assert seen["app"].state.settings.executor == "dask"  # type: ignore[attr-defined]
