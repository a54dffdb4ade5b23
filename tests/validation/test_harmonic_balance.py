"""Harmonic balance against time integration and against a plain dense Hill's method."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import helidyn
from tests.validation.hill import dense_hill

MESH_FREQUENCIES = (10.0, 612.0, 1029.0, 2160.0, 2630.0, 4714.0, 5000.0)


def _significant(rms: np.ndarray) -> np.ndarray:
    return rms > 1e-6 * rms.max()


@pytest.mark.parametrize("asymmetry", [0.0, 0.1])
@pytest.mark.parametrize("f_hz", MESH_FREQUENCIES)
def test_against_shooting(reference: helidyn.GearSystem, asymmetry: float, f_hz: float) -> None:
    stage = reference.with_asymmetry(asymmetry)
    hb = helidyn.forced_response(stage, [f_hz])
    sim = helidyn.simulate(stage, f_hz, rtol=1e-11 if f_hz < 100 else 1e-10)
    rms_sim = np.array([sim.rms(name) for name in stage.dof_names])
    rms_hb = hb.rms_m[0]
    mask = _significant(rms_hb)
    np.testing.assert_allclose(rms_sim[mask], rms_hb[mask], rtol=1e-5)
    # DOFs that vanish by symmetry vanish in both.
    assert np.all(rms_sim[~mask] < 1e-5 * rms_hb.max())
    # The same periodic motion, sample by sample.
    history = hb.time_history(f_hz, sim.t_s)
    scale = np.abs(sim.displacement_m - sim.displacement_m.mean(axis=0)).max()
    np.testing.assert_allclose(history.displacement_m, sim.displacement_m, atol=1e-5 * scale)
    np.testing.assert_allclose(history.mesh_force_n, sim.mesh_force_n, rtol=1e-7)


def test_transient_from_static_settles_to_the_periodic_state(reference: helidyn.GearSystem) -> None:
    stage = reference.with_asymmetry(0.1)
    f_hz = 2160.0
    sim = helidyn.simulate(stage, f_hz, method="transient", samples_per_period=32)
    hb = helidyn.forced_response(stage, [f_hz])
    last = slice(-32, None)
    for name in ("z2", "u2", "y2", "wy2"):
        x = sim.series(name)[last]
        rms = float(np.sqrt(np.mean((x - x.mean()) ** 2)))
        assert rms == pytest.approx(hb.rms(name)[0], rel=1e-5)


@pytest.mark.parametrize("f_hz", [300.0, 1029.1, 2154.2, 2629.8, 4408.8])
def test_against_dense_hill(f_hz: float) -> None:
    stage = (
        helidyn.reference_stage()
        .with_asymmetry(0.2)
        .with_meshes(stiffness_amplitude_n_per_m=4e7, stiffness_phase_deg=35.0, te_phase_deg=-60.0)
    )
    # Meshes that differ from each other (amplitude and phases), as a real stage's do.
    second = dataclasses.replace(
        stage.meshes[1], stiffness_amplitude_n_per_m=1e7, stiffness_phase_deg=80.0, te_phase_deg=10.0
    )
    for variant in (stage, stage.replace(meshes=(stage.meshes[0], second))):
        fast = helidyn.forced_response(variant, [f_hz], harmonics=10)
        dense = dense_hill(variant, f_hz, 10)
        np.testing.assert_allclose(fast.displacement_harmonics[0], dense[10:], atol=1e-10 * np.abs(dense).max())


def test_automatic_harmonics_reach_the_tolerance() -> None:
    stage = helidyn.reference_stage().with_asymmetry(0.05).with_meshes(stiffness_amplitude_n_per_m=3e7)
    f = np.linspace(10.0, 5000.0, 400)
    auto = helidyn.forced_response(stage, f)
    reference = helidyn.forced_response(stage, f, harmonics=32)
    mask = reference.rms_m > 1e-6 * reference.rms_m.max(axis=1, keepdims=True)
    error = np.abs(auto.rms_m - reference.rms_m)[mask] / reference.rms_m[mask]
    assert error.max() < 1e-8
    assert auto.harmonics.max() > auto.harmonics.min()  # it adapts per frequency


def test_no_stiffness_variation_is_a_linear_frf(reference: helidyn.GearSystem) -> None:
    """With ka = 0 the response is harmonic 1 only: |H(ω)| E km against a direct complex solve."""
    stage = reference.with_meshes(stiffness_amplitude_n_per_m=0.0)
    f_hz = 1500.0
    hb = helidyn.forced_response(stage, [f_hz])
    a = stage.assembly
    w = 2 * np.pi * f_hz
    from helidyn.simulate import damping_matrix

    b = a.elastic_basis
    dyn = b.T @ (a.stiffness_matrix - w**2 * np.diag(a.mass_diag) + 1j * w * damping_matrix(stage)) @ b
    force = b.T @ (a.mesh_vectors.T @ (a.mean_stiffness * a.te_amplitude / 2j))
    x1 = b @ np.linalg.solve(dyn, force)
    np.testing.assert_allclose(hb.displacement_harmonics[0, 1], x1, atol=1e-12 * np.abs(x1).max())
    np.testing.assert_allclose(hb.rms_m[0], np.sqrt(2) * np.abs(x1), rtol=1e-10, atol=1e-12 * np.abs(x1).max())


def test_dynamic_factor_against_time_samples(reference: helidyn.GearSystem) -> None:
    f = np.array([891.5, 2629.8, 4408.8])
    hb = helidyn.forced_response(reference.with_asymmetry(0.1), f)
    static = helidyn.static_response(reference.with_asymmetry(0.1)).mesh_force_n
    for i, f_hz in enumerate(f):
        dense = hb.time_history(f_hz, periods=1, samples_per_period=20000)
        sampled = dense.mesh_force_n.max(axis=0) / static
        np.testing.assert_allclose(hb.dynamic_factor[i], sampled, rtol=1e-8)
        assert np.all(hb.dynamic_factor[i] > 1.0)


def test_static_mesh_force_closed_form(reference: helidyn.GearSystem) -> None:
    """Torsion is unsupported, so each mesh alone balances its input torque: k δ0 cosβ r = T."""
    stage = reference.with_asymmetry(0.3)
    static = helidyn.static_response(stage)
    cb = np.cos(np.radians(30.0))
    expected = np.array([1130.0, 0.7 * 1130.0]) / (0.075 * cb)
    np.testing.assert_allclose(static.mesh_force_n, expected, rtol=1e-12)
    assert np.all(static.mesh_deflection_m > 0)  # compression
    assert static.mesh_deflection_m[0] == pytest.approx(86.99e-6, rel=1e-3)


def test_mean_of_periodic_state_is_close_to_static(reference: helidyn.GearSystem) -> None:
    hb = helidyn.forced_response(reference, [100.0])
    static = helidyn.static_response(reference)
    mean = hb.displacement_harmonics[0, 0].real
    assert np.abs(mean - static.displacement_m).max() < 0.05 * np.abs(static.displacement_m).max()
