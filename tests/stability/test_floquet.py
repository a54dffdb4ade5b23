"""Floquet stability: Mathieu tongues, growth rate against time integration, the reference stage."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import helidyn
from helidyn.simulate import damping_matrix
from helidyn.stability import monodromy_spectral_radius


def mathieu_rho(omega_mesh: np.ndarray, eps: float, zeta: float = 0.0, steps: int = 256) -> np.ndarray:
    """x'' + 2ζx' + (1 + ε sin(Ω t)) x = 0 as a one-mode, one-mesh system."""
    return monodromy_spectral_radius(
        np.array([1.0]), zeta, np.array([[1.0]]), np.array([[eps]]), np.array([0.0]), omega_mesh, steps
    )[0]


def transition_omegas(eps: float, order: int) -> tuple[float, float]:
    """Mesh frequencies of the analytical transition curves of the first two Mathieu tongues.

    With 2t' = Ωt the equation is y'' + (a − 2q cos 2t') y = 0 with a = 4/Ω², q = a·ε/2.
    Tongue 1 (Ω ≈ 2): a = 1 ± q − q²/8 ∓ q³/64.  Tongue 2 (Ω ≈ 1): a = 4 − q²/12 and
    a = 4 + 5q²/12 (McLachlan's expansions).
    """

    def a_of(omega: float) -> float:
        return 4.0 / omega**2

    def q_of(omega: float) -> float:
        return a_of(omega) * eps / 2

    if order == 1:
        upper = brentq(lambda w: a_of(w) - (1 - q_of(w) - q_of(w) ** 2 / 8 + q_of(w) ** 3 / 64), 1.5, 2.9)
        lower = brentq(lambda w: a_of(w) - (1 + q_of(w) - q_of(w) ** 2 / 8 - q_of(w) ** 3 / 64), 1.2, 2.5)
    else:
        upper = brentq(lambda w: a_of(w) - (4 - q_of(w) ** 2 / 12), 0.8, 1.2)
        lower = brentq(lambda w: a_of(w) - (4 + 5 * q_of(w) ** 2 / 12), 0.8, 1.2)
    return lower, upper


@pytest.mark.parametrize("eps", [0.05, 0.1, 0.2])
def test_first_mathieu_tongue_boundaries(eps: float) -> None:
    lower, upper = transition_omegas(eps, 1)
    margin = 0.02 * (upper - lower)
    rho = mathieu_rho(
        np.array([lower - margin, lower + margin, 0.5 * (lower + upper), upper - margin, upper + margin]), eps
    )
    assert rho[0] == pytest.approx(1.0, abs=1e-9) and rho[4] == pytest.approx(1.0, abs=1e-9)
    assert rho[1] > 1.0 and rho[2] > 1.0 and rho[3] > 1.0
    # Growth at the tongue centre: Floquet exponent eps/4 per unit time to first order, over T = 2π/Ω.
    centre = 0.5 * (lower + upper)
    assert math.log(rho[2]) == pytest.approx(eps / 4 * 2 * math.pi / centre, rel=0.05)


def test_second_mathieu_tongue_boundaries() -> None:
    eps = 0.3
    lower, upper = transition_omegas(eps, 2)
    margin = 0.05 * (upper - lower)
    rho = mathieu_rho(np.array([lower - margin, 0.5 * (lower + upper), upper + margin]), eps, steps=1024)
    assert rho[0] == pytest.approx(1.0, abs=1e-9) and rho[2] == pytest.approx(1.0, abs=1e-9)
    assert rho[1] > 1.0


def test_damping_closes_a_narrow_tongue() -> None:
    # Threshold of the principal tongue with damping: eps/4 > zeta (to first order).
    eps = 0.1
    assert mathieu_rho(np.array([2.0]), eps, zeta=0.02)[0] > 1.0
    assert mathieu_rho(np.array([2.0]), eps, zeta=0.03)[0] < 1.0


def test_damped_far_from_tongues_is_the_decay() -> None:
    zeta = 0.05
    for omega_mesh in (3.0, 5.0):
        rho = mathieu_rho(np.array([omega_mesh]), 0.0, zeta=zeta)[0]
        assert rho == pytest.approx(math.exp(-zeta * 2 * math.pi / omega_mesh), rel=1e-12)


def test_reference_stage_stable_at_document_values(reference: helidyn.GearSystem) -> None:
    stability = helidyn.floquet_stability(reference, np.linspace(10.0, 12000.0, 2400), [0.025])
    assert stability.spectral_radius.max() < 1.0
    assert not stability.tongues()


def test_growth_rate_inside_a_tongue_against_time_integration(reference: helidyn.GearSystem) -> None:
    """Inside the principal tongue of the 2629.8 Hz mode at ka/km = 0.3, ρ from the map equals the
    growth per period of a plain time integration of the homogeneous equations."""
    ratio = 0.3
    stage = reference.with_meshes(stiffness_amplitude_n_per_m=ratio * 2e8)
    grid = np.linspace(4800.0, 5600.0, 81)
    stability = helidyn.floquet_stability(stage, grid, [ratio], steps_per_period=256)
    best = int(np.argmax(stability.spectral_radius[0]))
    f_hz, rho = grid[best], stability.spectral_radius[0, best]
    assert rho > 1.01

    a = stage.assembly
    b = a.elastic_basis
    r = b.shape[1]
    k_support = b.T @ a.support_stiffness_matrix @ b
    c = b.T @ damping_matrix(stage) @ b
    u = a.mesh_vectors @ b
    omega = 2 * math.pi * f_hz

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        k_t = a.mean_stiffness + a.stiffness_amplitude * np.sin(omega * t + a.stiffness_phase_rad)
        stiffness = k_support + (u.T * k_t) @ u
        return np.concatenate([y[r:], -stiffness @ y[:r] - c @ y[r:]])

    rng = np.random.default_rng(3)
    y = rng.normal(size=2 * r)
    periods = 60
    sol = solve_ivp(rhs, (0.0, periods / f_hz), y, method="DOP853", rtol=1e-10, atol=1e-14, dense_output=True)
    norms = [np.linalg.norm(sol.sol(k / f_hz)) for k in (periods - 20, periods)]
    measured = (norms[1] / norms[0]) ** (1 / 20)
    assert measured == pytest.approx(rho, rel=2e-3)


def test_steps_converge(reference: helidyn.GearSystem) -> None:
    grid = np.linspace(500.0, 10000.0, 60)
    ratios = [0.1, 0.3]
    coarse = helidyn.floquet_stability(reference, grid, ratios).spectral_radius
    fine = helidyn.floquet_stability(reference, grid, ratios, steps_per_period=1024).spectral_radius
    np.testing.assert_allclose(coarse, fine, atol=5e-3)


def test_tongues_are_labelled_by_their_origin(reference: helidyn.GearSystem) -> None:
    modes = helidyn.modal_analysis(reference)
    f12 = modes.frequencies_hz[11]  # 2629.8 Hz, Type B, 80 % mesh energy
    stability = helidyn.floquet_stability(reference, np.linspace(4000.0, 6000.0, 401), [0.3])
    tongues = stability.tongues()
    principal = [t for t in tongues if t.origin == "2·f12"]
    assert principal and principal[0].f_low_hz < 2 * f12 < principal[0].f_high_hz


def test_symmetry_split_equals_full_problem(reference: helidyn.GearSystem) -> None:
    from helidyn import stability as module

    grid = np.linspace(1000.0, 9000.0, 40)
    split = helidyn.floquet_stability(reference, grid, [0.2, 0.4]).spectral_radius
    original = module._symmetric_excitation
    try:
        module._symmetric_excitation = lambda system: False  # type: ignore[assignment]
        full = helidyn.floquet_stability(reference, grid, [0.2, 0.4]).spectral_radius
    finally:
        module._symmetric_excitation = original
    np.testing.assert_allclose(split, full, rtol=1e-10)


def test_bad_arguments(reference: helidyn.GearSystem) -> None:
    with pytest.raises(helidyn.ModelError, match="ka_ratios"):
        helidyn.floquet_stability(reference, [100.0], [1.5])
    with pytest.raises(helidyn.ModelError, match="frequencies_hz"):
        helidyn.floquet_stability(reference, [-1.0], [0.1])


@pytest.mark.parametrize("f_hz", [1100.0, 2200.0])
def test_large_stiffness_variation_against_the_integrated_monodromy(f_hz: float) -> None:
    """ka/km = 0.9: the spectral radius against the monodromy integrated by solve_ivp (DOP853)."""
    stage = helidyn.apply_parameter(helidyn.reference_stage(), "ka_over_km", 0.9)
    a = stage.assembly
    basis = a.elastic_basis
    r = basis.shape[1]
    u = a.mesh_vectors @ basis
    k_support = basis.T @ a.support_stiffness_matrix @ basis
    c = basis.T @ damping_matrix(stage) @ basis
    omega = 2 * math.pi * f_hz

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        state = y.reshape(2 * r, 2 * r)
        k = a.mean_stiffness + a.stiffness_amplitude * np.sin(omega * t + a.stiffness_phase_rad)
        stiffness = k_support + (u.T * k) @ u
        return np.vstack([state[r:], -stiffness @ state[:r] - c @ state[r:]]).ravel()

    sol = solve_ivp(rhs, (0, 1 / f_hz), np.eye(2 * r).ravel(), method="DOP853", rtol=1e-11, atol=1e-13)
    exact = float(np.abs(np.linalg.eigvals(sol.y[:, -1].reshape(2 * r, 2 * r))).max())
    computed = float(helidyn.floquet_stability(stage, [f_hz], [0.9]).spectral_radius[0, 0])
    assert computed == pytest.approx(exact, abs=5e-3)
