"""The 3-pinion preset end to end: static balance, modes, sweep, time integration, CLI."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import helidyn
from helidyn.cli import main


def test_static_balance_and_forces(three_pinion: helidyn.GearSystem) -> None:
    torques = three_pinion.torques_nm()
    assert torques["2"] == pytest.approx(3 * 1130.0, rel=1e-14)
    static = helidyn.static_response(three_pinion)
    expected = 1130.0 / (0.075 * np.cos(np.radians(30.0)))
    np.testing.assert_allclose(static.mesh_force_n, expected, rtol=1e-12)


def test_isotropic_supports_give_c3_pairs(three_pinion: helidyn.GearSystem) -> None:
    """With supports isotropic in the plane (kx = ky, kwx = kwy) the 120° layout is C3-symmetric:
    every mode is a singlet or half of an equal-frequency pair.  The preset's supports (kx != ky)
    break that symmetry, and the pairs split."""
    isotropic = three_pinion.with_gears(support_stiffness_n_per_m=helidyn.SupportStiffness(2e8, 2e8, 1.7e8, 5e8, 5e8))
    f = helidyn.modal_analysis(isotropic).frequencies_hz[1:]
    paired = np.isclose(f[1:], f[:-1], rtol=1e-9)
    assert paired.sum() >= 6
    split = helidyn.modal_analysis(three_pinion)
    mesh = np.array(split.kind) == "mesh"
    g = split.frequencies_hz[mesh]
    assert not np.any(np.isclose(g[1:], g[:-1], rtol=1e-6))


def test_sweep_against_time_integration(three_pinion: helidyn.GearSystem) -> None:
    # Unequal input torques, so that no symmetry hides a mistake.
    stage = three_pinion.replace(
        gears=tuple(dataclasses.replace(g, torque_nm=900.0) if g.name == "4" else g for g in three_pinion.gears)
    )
    for f_hz in (700.0, 2100.0):
        hb = helidyn.forced_response(stage, [f_hz])
        sim = helidyn.simulate(stage, f_hz)
        rms = np.array([sim.rms(n) for n in stage.dof_names])
        mask = hb.rms_m[0] > 1e-6 * hb.rms_m.max()
        np.testing.assert_allclose(rms[mask], hb.rms_m[0][mask], rtol=1e-5)


def test_cli_runs(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--preset", "three_pinion", "--points", "50", "--outputs", "x2,y2,u2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["frequency_hz"]) == 50 and set(data["dynamic_factor"]) == {"1-2", "3-2", "4-2"}
    assert main(["modes", "--preset", "three_pinion"]) == 0


def test_simulate_reports_progress(reference: helidyn.GearSystem) -> None:
    calls: list[tuple[int, int]] = []
    helidyn.simulate(reference, 300.0, progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (1000, 1000)
    assert [done for done, _ in calls] == sorted(done for done, _ in calls)
