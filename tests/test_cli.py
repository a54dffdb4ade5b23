"""The command line: JSON equal to library calls, CSV, one-line errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import helidyn
from helidyn.cli import main


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_preset_json_round_trips(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["preset", "reference"], capsys)
    assert code == 0
    assert helidyn.GearSystem.from_json(out) == helidyn.reference_stage()
    code, out, _ = run(["preset", "--list"], capsys)
    assert "three_pinion" in out


def test_modes_json_equals_library(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["modes", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    modes = helidyn.modal_analysis(helidyn.reference_stage())
    assert data["dof_names"] == list(modes.dof_names)
    np.testing.assert_array_equal(data["frequencies_hz"], modes.frequencies_hz)
    assert [m["symmetry"] for m in data["modes"]] == list(modes.symmetry)
    assert {"index", "frequency_hz", "symmetry", "kind", "mesh_energy_fraction", "shape"} <= set(data["modes"][0])


def test_modes_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["modes"], capsys)
    assert code == 0 and "2629.8" in out and "mesh" in out


def test_sweep_json_equals_library(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    stage = helidyn.reference_stage()
    path = tmp_path / "stage.json"
    stage.save(path)
    code, out, _ = run(
        [
            "sweep",
            "--system",
            str(path),
            "--asymmetry",
            "0.1",
            "--frequencies",
            "600,2160",
            "--outputs",
            "y2,wy2",
            "--json",
        ],
        capsys,
    )
    assert code == 0
    data = json.loads(out)
    direct = helidyn.forced_response(stage.with_asymmetry(0.1), [600.0, 2160.0])
    assert data["frequency_hz"] == [600.0, 2160.0]
    assert set(data["rms_m"]) == {"y2", "wy2"}
    np.testing.assert_array_equal(data["rms_m"]["y2"], direct.rms("y2"))
    np.testing.assert_array_equal(data["dynamic_factor"]["1-2"], direct.dynamic_factor[:, 0])


def test_sweep_csv(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    target = tmp_path / "sweep.csv"
    code, out, _ = run(["sweep", "--points", "7", "--f-min", "100", "--f-max", "700", "--csv", str(target)], capsys)
    assert code == 0 and "7 rows" in out
    rows = list(csv.DictReader(target.open()))
    assert len(rows) == 7 and "rms_z2_m" in rows[0] and "dynamic_factor_1-2" in rows[0]
    direct = helidyn.forced_response(helidyn.reference_stage(), np.linspace(100, 700, 7))
    np.testing.assert_array_equal([float(r["rms_z2_m"]) for r in rows], direct.rms("z2"))


def test_sweep_summary_reports_suppression(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["sweep", "--points", "200"], capsys)
    assert code == 0 and "vanishes to round-off" in out


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["modes", "--system", "/no/such/file.json"], "cannot read system file"),
        (["sweep", "--outputs", "q7"], "unknown DOF 'q7'"),
        (["sweep", "--asymmetry", "2"], "asymmetry must be in [0, 1]"),
        (["sweep", "--f-min", "500", "--f-max", "100"], "--f-max: f_max_hz must exceed f_min_hz"),
        (["sweep", "--frequencies", "100,abc"], "comma-separated numbers"),
        (["sweep", "--frequencies", "-5"], "positive"),
        (["modes", "--preset", "nope"], "unknown preset"),
        (["simulate", "--f-mesh", "0"], "positive"),
    ],
)
def test_bad_input_one_line(capsys: pytest.CaptureFixture[str], args: list[str], fragment: str) -> None:
    code, _, err = run(args, capsys)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("helidyn: error: ")
    assert fragment in err
    assert "Traceback" not in err


def test_invalid_system_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    data = helidyn.reference_stage().to_dict()
    data["gears"][1]["mass_kg"] = -1
    path.write_text(json.dumps(data))
    code, _, err = run(["modes", "--system", str(path)], capsys)
    assert code == 2 and "gears[1].mass_kg must be positive, got -1" in err
    path.write_text("{oops")
    code, _, err = run(["modes", "--system", str(path)], capsys)
    assert code == 2 and "invalid JSON" in err


def test_console_script_runs_and_reads_stdin() -> None:
    text = helidyn.reference_stage().to_json()
    done = subprocess.run(
        [sys.executable, "-m", "helidyn", "static", "--system", "-", "--json"],
        input=text,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    forces = json.loads(done.stdout)["mesh_force_n"]
    assert forces["1-2"] == pytest.approx(1130.0 / (0.075 * np.cos(np.radians(30))), rel=1e-12)


def test_simulate_command(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["simulate", "--f-mesh", "2160", "--asymmetry", "0.1", "--outputs", "y2", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    hb = helidyn.forced_response(helidyn.reference_stage().with_asymmetry(0.1), [2160.0])
    y2 = np.array(data["displacement_m"]["y2"])
    assert np.sqrt(np.mean((y2 - y2.mean()) ** 2)) == pytest.approx(hb.rms("y2")[0], rel=1e-6)


def test_demo(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["demo"], capsys)
    assert code == 0 and "torque asymmetry e = 0.1" in out


# --------------------------------------------------------------------------- backlash
#: Light load: with 40 µm of backlash the teeth separate above the mesh resonance (about 2300–2850 Hz).
LIGHT = helidyn.reference_stage().with_input_torque(50.0)


def test_backlash_json_equals_library(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "light.json"
    LIGHT.save(path)
    args = ["backlash", "--system", str(path), "--backlash-um", "40", "--frequencies", "2750,2650"]
    code, out, _ = run([*args, "--outputs", "z2,u2", "--steps-per-period", "64", "--json"], capsys)
    assert code == 0
    direct = helidyn.nonlinear_sweep(LIGHT.with_meshes(backlash_m=40e-6), [2750.0, 2650.0], steps_per_period=64)
    assert json.loads(out) == direct.to_dict(["z2", "u2"])
    code, out, _ = run([*args, "--direction", "down", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert list(data["branches"]) == ["down"] and set(data["branches"]["down"]["rms_m"]) == {"z2", "u2", "y2", "wy2"}
    one = helidyn.nonlinear_sweep(LIGHT.with_meshes(backlash_m=40e-6), [2650.0, 2750.0], directions=["down"])
    assert data == one.to_dict(["z2", "u2", "y2", "wy2"])


def test_backlash_table_marks_hysteresis_and_motion(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "light.json"
    LIGHT.with_meshes(backlash_m=40e-6).save(path)  # the file's own backlash
    code, out, _ = run(["backlash", "--system", str(path), "--frequencies", "2300,2700", "--outputs", "z2"], capsys)
    assert code == 0
    direct = helidyn.nonlinear_sweep(LIGHT.with_meshes(backlash_m=40e-6), [2300.0, 2700.0])
    up, down = direct.branches["up"], direct.branches["down"]
    z2 = direct.system.dof_index("z2")
    assert "backlash 40 µm on every mesh" in out
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith(("  2300.0", "  2700.0"))}
    low, high = rows["2300.0"].split(), rows["2700.0"].split()
    # f, z2 up/down (µm), apart 1-2 up/down (%), apart 3-2 up/down, DF 1-2 up/down, DF 3-2 up/down, marks
    assert low[1:3] == [f"{up.rms_m[0, z2] * 1e6:.4g}", f"{down.rms_m[0, z2] * 1e6:.4g}"]
    assert low[3:5] == [
        f"{100 * up.loss_of_contact_fraction[0, 0]:.1f}",
        f"{100 * down.loss_of_contact_fraction[0, 0]:.1f}",
    ]
    assert low[7:9] == [f"{up.dynamic_factor[0, 0]:.3f}", f"{down.dynamic_factor[0, 0]:.3f}"]
    # at 2300 Hz the down branch stays separated (not periodic) while the up branch is in contact
    assert up.loss_of_contact_fraction[0, 0] == 0 < down.loss_of_contact_fraction[0, 0]
    assert down.period_multiple[0] == 0 and low[11:] == ["H", "down:NP"]
    assert len(high) == 11  # both branches agree and are period-1 there: no marks
    assert "up and down differ (> 5 %) in z2: 2300.0 Hz" in out
    assert f"down: teeth apart up to {100 * down.loss_of_contact_fraction[:, 0].max():.1f} %" in out
    assert "NP = not periodic" in out


def test_backlash_without_backlash_says_linear(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["backlash", "--frequencies", "2000", "--direction", "up", "--outputs", "z2,y2"], capsys)
    assert code == 0 and "no mesh has backlash: this is the linear model" in out
    assert "≈0" in out  # y2 under the symmetric load is round-off


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--backlash-um", "-5"], "--backlash-um must be a number >= 0, got -5"),
        (["--steps-per-period", "8"], "steps_per_period must be an integer from 16 to 4096"),
        (["--outputs", "q7"], "unknown DOF 'q7'"),
        (["--f-min", "500", "--f-max", "100"], "--f-max: f_max_hz must exceed f_min_hz"),
    ],
)
def test_backlash_bad_input_one_line(capsys: pytest.CaptureFixture[str], args: list[str], fragment: str) -> None:
    code, _, err = run(["backlash", *args], capsys)
    assert code == 2 and err.count("\n") == 1 and fragment in err
