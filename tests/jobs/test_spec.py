"""The library side of batch jobs: spec validation, case generation, run_case against direct calls, CSV."""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
import signal
from typing import Any

import numpy as np
import pytest

import helidyn
from helidyn.batch import (
    Analyses,
    JobSpec,
    LocalExecutor,
    csv_header,
    run_case,
    run_chunk,
    run_job,
    write_csv,
)

SWEEP = {"f_min_hz": 100.0, "f_max_hz": 4000.0, "n_points": 40, "outputs": ["z2", "u2", "y2", "wy2"]}


@pytest.mark.parametrize(
    ("data", "field", "fragment"),
    [
        ({"grid": {"helix_angle_deg": [20.0], "nope": [1.0]}}, "grid.nope", "unknown parameter 'nope'"),
        ({"cases": [{"asymmetry": 0.1}, {}, {}, {"nope": 1.0}]}, "cases[3].nope", "unknown parameter"),
        ({"cases": [{"gears.9.mass_kg": 1.0}]}, "cases[0].gears.9.mass_kg", "no gear named '9'"),
        ({"cases": [{"meshes.7.psi_deg": 1.0}]}, "cases[0].meshes.7.psi_deg", "no mesh number"),
        ({"random": {"n": 3, "ranges": {"gears.2.nope": [0, 1]}}}, "random.ranges.gears.2.nope", "unknown gear field"),
        ({"random": {"n": 3, "ranges": {"asymmetry": [0.5, 0.1]}}}, "random.ranges.asymmetry", "exceeds"),
        ({"random": {"n": 0, "ranges": {"asymmetry": [0, 1]}}}, "random.n", "positive integer"),
        ({"grid": {"helix_angle_deg": []}}, "grid.helix_angle_deg", "non-empty"),
        ({"grid": {"helix_angle_deg": [20.0, float("nan")]}}, "grid.helix_angle_deg", "finite number"),
        ({"grid": {"helix_angle_deg": [20.0]}, "cases": [{}]}, "cases", "exactly one"),
        ({}, "cases", "exactly one"),
        ({"cases": [{}], "nope": 1}, "nope", "unknown field"),
        ({"cases": [{}], "base": {"helix_angle_deg": 30.0, "gears": [], "meshes": []}}, "base.gears", "at least one"),
        ({"cases": [{}], "analyses": {"sweep": {"outputs": ["q9"]}}}, "analyses.sweep.outputs", "unknown DOF"),
        ({"cases": [{}], "analyses": {"sweep": {"n_points": 0}}}, "analyses.sweep.n_points", "positive integer"),
        ({"cases": [{}], "analyses": {"sweep": {"f_min_hz": 9.0, "f_max_hz": 5.0}}}, "analyses.sweep.f_max_hz", ""),
        ({"cases": [{}], "analyses": {"stability": {"ka_ratios": [2.0]}}}, "analyses.stability.ka_ratios", "[0, 1]"),
        ({"cases": [{}], "analyses": {"modes": False}}, "analyses", "at least one"),
        ({"cases": [{}], "analyses": {"typo": True}}, "analyses.typo", "unknown field"),
    ],
)
def test_bad_specs_name_the_field(data: dict[str, Any], field: str, fragment: str) -> None:
    with pytest.raises(helidyn.ModelError) as caught:
        JobSpec.from_dict(data)
    assert caught.value.field == field
    assert fragment in str(caught.value)


def test_case_limit() -> None:
    data = {"grid": {"asymmetry": list(range(100)), "helix_angle_deg": list(range(100))}}
    with pytest.raises(helidyn.ModelError, match="10000 cases, more than the limit of 9999"):
        JobSpec.from_dict(data, max_cases=9999)
    assert JobSpec.from_dict(data, max_cases=None).total == 10_000


def test_grid_is_a_full_factorial_with_the_last_name_fastest() -> None:
    grid = {"asymmetry": [0.0, 0.1, 0.2], "helix_angle_deg": [20, 25], "gears.2.mass_kg": [4.0, 5.0]}
    spec = JobSpec.from_dict({"grid": grid})
    expected = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    assert spec.total == 12
    assert [spec.case(i) for i in range(spec.total)] == expected
    assert spec.parameter_names == tuple(grid)


def test_random_design_is_numpys_default_rng_and_reproducible() -> None:
    ranges = {"asymmetry": [0.0, 0.3], "support_stiffness_n_per_m.y": [1e8, 3e8]}
    spec = JobSpec.from_dict({"random": {"n": 50, "seed": 11, "ranges": ranges}})
    samples = np.random.default_rng(11).uniform([0.0, 1e8], [0.3, 3e8], size=(50, 2))
    for i in (0, 17, 49):
        assert spec.case(i) == {"asymmetry": samples[i, 0], "support_stiffness_n_per_m.y": samples[i, 1]}
    again = JobSpec.from_dict(json.loads(spec.to_json()))
    assert [again.case(i) for i in range(50)] == [spec.case(i) for i in range(50)]


def test_random_seed_is_fixed_in_the_canonical_spec() -> None:
    spec = JobSpec.from_dict({"random": {"n": 5, "ranges": {"asymmetry": [0.0, 0.3]}}})
    seed = spec.to_dict()["random"]["seed"]
    assert isinstance(seed, int)
    rebuilt = JobSpec.from_dict(spec.to_dict())
    assert [rebuilt.case(i) for i in range(5)] == [spec.case(i) for i in range(5)]


def test_run_case_equals_direct_library_calls() -> None:
    base = helidyn.three_pinion_stage()
    parameters = {"helix_angle_deg": 25.0, "gears.2.mass_kg": 5.0, "te_amplitude_m": 2e-6}
    analyses = Analyses.from_dict({"sweep": SWEEP, "stability": {"ka_ratios": [0.05, 0.3], "n_points": 30}}, base)
    record = run_case(base.to_dict(), parameters, analyses)
    assert record["status"] == "done" and record["error"] is None

    variant = helidyn.apply_parameters(base, parameters)
    assert variant.gear("2").mass_kg == 5.0
    assert record["frequencies_hz"] == helidyn.modal_analysis(variant).frequencies_hz.tolist()
    frequencies = np.linspace(100.0, 4000.0, 40)
    sweep = helidyn.forced_response(variant, frequencies)
    for name in SWEEP["outputs"]:
        rms = sweep.rms(name)
        assert record["peaks"]["rms_m"][name] == rms.max()
        assert record["peaks"]["frequency_hz"][name] == frequencies[np.argmax(rms)]
    for i, mesh in enumerate(variant.mesh_names):
        factor = sweep.dynamic_factor[:, i]
        assert record["peaks"]["dynamic_factor"][mesh] == np.nanmax(factor)
        assert record["peaks"]["dynamic_factor_frequency_hz"][mesh] == frequencies[np.nanargmax(factor)]
    rho = helidyn.floquet_stability(variant, np.linspace(100.0, 10000.0, 30), [0.05, 0.3]).spectral_radius
    assert record["stability"]["max_spectral_radius"] == rho.max()
    assert record["stability"]["unstable"] == bool(rho.max() > 1 + 1e-9)
    assert record["stability"]["unstable_fraction"] == np.mean(rho > 1 + 1e-9)
    json.dumps(record, allow_nan=False)  # JSON-ready


def test_modes_alone_equal_modal_analysis() -> None:
    base = helidyn.four_pinion_stage()
    record = run_case(base, {"support_scale": 0.5, "meshes.1.phase_deg": 90.0}, {"modes": True})
    variant = helidyn.apply_parameters(base, {"support_scale": 0.5, "meshes.1.phase_deg": 90.0})
    assert record == {
        "status": "done",
        "error": None,
        "frequencies_hz": helidyn.modal_analysis(variant).frequencies_hz.tolist(),
    }


def test_curves_are_the_sweep() -> None:
    base = helidyn.reference_stage()
    record = run_case(base, {"asymmetry": 0.1}, {"modes": False, "sweep": {**SWEEP, "curves": True}})
    direct = helidyn.forced_response(base.with_asymmetry(0.1), np.linspace(100.0, 4000.0, 40))
    assert record["curves"]["rms_m"]["y2"] == direct.rms("y2").tolist()
    assert "frequencies_hz" not in record


def test_a_bad_case_records_its_error() -> None:
    base = helidyn.reference_stage()
    analyses = {"sweep": SWEEP}
    record = run_case(base, {"stiffness_amplitude_n_per_m": 5e8}, analyses)  # ka > km: k(t) < 0
    assert record["status"] == "failed"
    assert "stiffness_amplitude_n_per_m" in record["error"]
    assert record["frequencies_hz"] is None and record["peaks"] is None
    record = run_case(base, {"asymmetry": 1.5}, analyses)
    assert record["status"] == "failed" and "asymmetry" in record["error"]


def test_unloaded_mesh_has_no_dynamic_factor() -> None:
    record = run_case(helidyn.reference_stage(), {"input_torque_nm": 0.0}, {"sweep": SWEEP})
    assert record["status"] == "done"
    assert record["peaks"]["dynamic_factor"] == {"1-2": None, "3-2": None}


def test_run_chunk_keeps_index_and_parameters() -> None:
    base = json.dumps(helidyn.reference_stage().to_dict())
    analyses = json.dumps({"modes": True})
    records = run_chunk(base, analyses, [(7, {"asymmetry": 0.2}), (3, {"damping_ratio": 2.0})])
    assert [(r["index"], r["parameters"], r["status"]) for r in records] == [
        (7, {"asymmetry": 0.2}, "done"),
        (3, {"damping_ratio": 2.0}, "failed"),
    ]


def test_local_executor_runs_every_case_once_with_direct_values() -> None:
    spec = JobSpec.from_dict(
        {
            "grid": {"asymmetry": [0.0, 0.05, 0.1, 0.15, 0.2, 1.5], "helix_angle_deg": [20, 25, 30, 35]},
            "analyses": {"sweep": SWEEP},
        }
    )
    with LocalExecutor(workers=2) as executor:
        records = run_job(spec, executor, chunk_size=3)
    assert [r["index"] for r in records] == list(range(24))
    for record in records:
        direct = run_case(spec.base, spec.case(record["index"]), spec.analyses)
        assert record == {"index": record["index"], "parameters": spec.case(record["index"]), **direct}
    assert sum(r["status"] == "failed" for r in records) == 4  # asymmetry 1.5


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_a_local_worker_killed_mid_job_costs_only_a_retry() -> None:
    spec = JobSpec.from_dict(
        {"random": {"n": 120, "seed": 8, "ranges": {"asymmetry": [0.0, 0.3]}}, "analyses": {"sweep": SWEEP}}
    )
    records: list[dict[str, Any]] = []
    with LocalExecutor(workers=2) as executor:
        for chunk in executor.run(spec, chunk_size=3):
            if not records:  # after the first chunk: kill a worker that is busy with the next ones
                first_pool = executor._get_pool()
                os.kill(first_pool.submit(os.getpid).result(timeout=60), signal.SIGKILL)
            records.extend(chunk)
        assert executor._get_pool() is not first_pool  # the broken pool was replaced
    assert sorted(r["index"] for r in records) == list(range(120))
    assert all(r["status"] == "done" for r in records)
    by_index = {r["index"]: r for r in records}
    for i in range(0, 120, 11):
        assert by_index[i] == {
            "index": i,
            "parameters": spec.case(i),
            **run_case(spec.base, spec.case(i), spec.analyses),
        }


def test_csv_has_units_in_the_names_and_one_row_per_case() -> None:
    spec = JobSpec.from_dict({"cases": [{"asymmetry": 0.1}, {"helix_angle_deg": 70.0}], "analyses": {"sweep": SWEEP}})
    records = [
        {"index": i, "parameters": spec.case(i), **run_case(spec.base, spec.case(i), spec.analyses)} for i in (0, 1)
    ]
    buffer = io.StringIO()
    assert write_csv(spec, records, buffer) == 2
    rows = list(csv.DictReader(io.StringIO(buffer.getvalue())))
    header = csv_header(spec)
    assert {"index", "status", "error", "asymmetry", "helix_angle_deg", "mode_2_frequency_hz"} <= set(header)
    assert {"peak_rms_y2_m", "peak_frequency_y2_hz", "max_dynamic_factor_1-2"} <= set(header)
    assert float(rows[0]["peak_rms_y2_m"]) == records[0]["peaks"]["rms_m"]["y2"]
    assert float(rows[0]["mode_2_frequency_hz"]) == records[0]["frequencies_hz"][1]
    assert rows[1]["status"] == "failed" and "helix_angle_deg" in rows[1]["error"]
    assert rows[1]["peak_rms_y2_m"] == "" and rows[1]["asymmetry"] == ""
