"""Backlash and tooth separation: the nonlinear steady state against independent expectations.

* contact never lost -> the linear harmonic balance (the in-contact model is the linear one,
  shifted by a rigid rotation of the pinions);
* one mesh on stiff bearings is a one-DOF backlash oscillator: the same steady states as an
  independent event-driven ``solve_ivp`` integration of m·q̈ + c·q̇ + k·g(q − e) = F, on sweeps
  up and down, and the classic softening jump with hysteresis below the linear resonance;
* the orbit of the full 18-DOF stage is a periodic solution of the equations of motion written
  out again here and integrated by ``solve_ivp`` with events;
* the energy balance over a period closes: damping dissipation = ∮ (½ k̇ g² − ė f) dt;
* the integrator converges at fourth order in the step (the convergence study behind the default).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import helidyn
from helidyn import Gear, GearSystem, Mesh, SupportStiffness
from helidyn.simulate import damping_matrix

# --------------------------------------------------------------------------- systems
STIFF = SupportStiffness(x=1e13, y=1e13, z=1e13, wx=1e13, wy=1e13, u=0.0)
J_POLAR = 0.0116
BASE_RADIUS = 0.075
K_MESH = 2e8
TE = 1e-6
BACKLASH = 40e-6
TORQUE = 45.0  # mesh force 600 N: static deflection 3 µm, so the teeth part near resonance
ZETA = 0.05


def one_mesh_stage(backlash_m: float = BACKLASH) -> GearSystem:
    """Two Table-1 gears, one spur mesh, bearings 5e4 times stiffer than the mesh: one DOF in effect."""

    def gear(name: str, torque: float) -> Gear:
        return Gear(
            name=name,
            mass_kg=4.14,
            polar_inertia_kg_m2=J_POLAR,
            diametral_inertia_kg_m2=0.0058,
            base_radius_m=BASE_RADIUS,
            support_stiffness_n_per_m=STIFF,
            torque_nm=torque,
        )

    mesh = Mesh(
        driver="1",
        driven="2",
        psi_deg=0.0,
        mean_stiffness_n_per_m=K_MESH,
        te_amplitude_m=TE,
        backlash_m=backlash_m,
    )
    return GearSystem(
        name="one-mesh",
        helix_angle_deg=0.0,
        damping_ratio=ZETA,
        gears=(gear("2", 0.0), gear("1", TORQUE)),
        meshes=(mesh,),
    )


def separating_stage() -> GearSystem:
    """The reference stage at 50 N·m with 40 µm of backlash: its teeth part around 2.3–2.7 kHz."""
    return helidyn.reference_stage().with_input_torque(50.0).with_meshes(backlash_m=BACKLASH)


# --------------------------------------------------------------------------- independent 1-DOF oscillator
M_EQ = 1.0 / (2 * BASE_RADIUS**2 / J_POLAR)  # two equal gears along the line of action: (J/r²)/2
F_STATIC = TORQUE / BASE_RADIUS
C_EQ = 2 * ZETA * math.sqrt(K_MESH * M_EQ)


def _one_dof_period(f_hz: float, state: np.ndarray, samples: int = 0) -> tuple[np.ndarray, np.ndarray | None]:
    """One period of m q̈ + c q̇ + k g(q − e) = F, e = E sin ωt, by solve_ivp split at the contact events."""
    omega = 2 * math.pi * f_hz
    period = 1 / f_hz
    b = BACKLASH / 2

    def delta(t: float, y: np.ndarray) -> float:
        return float(y[0] - TE * math.sin(omega * t))

    def rhs_for(side: int):  # side: +1 drive contact, 0 apart, -1 back contact
        def rhs(t: float, y: np.ndarray) -> list[float]:
            force = K_MESH * (delta(t, y) - side * b) if side else 0.0
            return [y[1], (F_STATIC - C_EQ * y[1] - force) / M_EQ]

        return rhs

    def boundary(sign: float, direction: float):  # δ = sign·b/2, crossed in ``direction`` only
        def event(t: float, y: np.ndarray) -> float:
            return delta(t, y) - sign * b

        event.terminal = True  # type: ignore[attr-defined]
        event.direction = direction  # type: ignore[attr-defined]
        return event

    leaving = {1: [boundary(1, -1)], -1: [boundary(-1, 1)], 0: [boundary(1, 1), boundary(-1, -1)]}
    t, y = 0.0, np.array(state, dtype=float)
    d = delta(0.0, y)
    side = 1 if d > b else -1 if d < -b else 0
    samples_t = np.arange(samples) * period / samples
    values = np.empty(samples) if samples else None
    while t < period * (1 - 1e-13):
        events = leaving[side]
        inside = samples_t[(samples_t >= t) & (samples_t < period)]
        sol = solve_ivp(
            rhs_for(side),
            (t, period),
            y,
            method="DOP853",
            rtol=1e-11,
            atol=[1e-17, 1e-13],
            events=events,
            dense_output=True,
        )
        t_stop = float(sol.t[-1])
        if values is not None:
            for ts in inside[inside <= t_stop]:
                index = round(ts * samples / period)
                values[index] = delta(ts, sol.sol(ts))
        y = sol.y[:, -1]
        t = t_stop
        if sol.status == 1:  # an event: switch the side
            rate = y[1] - TE * omega * math.cos(omega * t)
            side = (1 if rate > 0 else -1) if side == 0 else 0
    return y, values


def one_dof_sweep(frequencies: np.ndarray, start: np.ndarray) -> list[float]:
    """RMS of δ at each frequency in turn, each settled from the previous point's state."""
    state = np.array(start, dtype=float)
    out = []
    for f in frequencies:
        for _ in range(400):
            new, _ = _one_dof_period(float(f), state)
            moved = np.abs(new - state)
            state = new
            if moved[0] < 1e-12 * BACKLASH and moved[1] < 1e-12 * BACKLASH * f * 2 * math.pi:
                break
        else:
            raise AssertionError(f"the reference oscillator did not settle at {f} Hz")
        _, values = _one_dof_period(float(f), state, samples=512)
        assert values is not None
        out.append(float(np.sqrt(np.mean((values - values.mean()) ** 2))))
    return out


# --------------------------------------------------------------------------- tests
@pytest.mark.parametrize("f_hz", [500.0, 1300.0, 2600.0, 4400.0])
def test_contact_never_lost_equals_linear_harmonic_balance(f_hz: float) -> None:
    linear = helidyn.reference_stage()
    # static mesh deflection 87 µm against ~1–25 µm of dynamic motion: the teeth never part
    stage = linear.with_meshes(backlash_m=20e-6)
    nonlinear = helidyn.nonlinear_steady_state(stage, f_hz)
    hb = helidyn.forced_response(linear, [f_hz])
    assert nonlinear.period_multiple == 1 and nonlinear.stable
    assert np.all(nonlinear.loss_of_contact_fraction == 0) and np.all(nonlinear.back_contact_fraction == 0)
    scale = hb.rms_m[0].max()
    np.testing.assert_allclose(nonlinear.rms_m, hb.rms_m[0], rtol=1e-6, atol=1e-7 * scale)
    np.testing.assert_allclose(nonlinear.dte_rms_m, hb.dte_rms_m[0], rtol=1e-6)
    np.testing.assert_allclose(nonlinear.dynamic_factor, hb.dynamic_factor[0], rtol=1e-6)
    # the Floquet multipliers of the linear system: inside the unit circle, the same for both models
    assert nonlinear.max_multiplier < 1


def test_sweep_without_separation_is_the_linear_curve_both_ways() -> None:
    linear = helidyn.reference_stage()
    freqs = np.linspace(800, 4000, 9)
    sweep = helidyn.nonlinear_sweep(linear.with_meshes(backlash_m=20e-6), freqs)
    hb = helidyn.forced_response(linear, freqs)
    for direction in ("up", "down"):
        np.testing.assert_allclose(sweep.rms("z2", direction), hb.rms("z2"), rtol=1e-6)
    assert sweep.hysteresis("z2").size == 0


def test_one_mesh_is_the_one_dof_backlash_oscillator_up_and_down() -> None:
    stage = one_mesh_stage()
    f_n = math.sqrt(K_MESH / M_EQ) / (2 * math.pi)
    assert helidyn.modal_analysis(stage).frequencies_hz[1] == pytest.approx(f_n, rel=1e-4)
    # across the hysteresis loop, plus a start above it (one solution there) for the down sweep
    freqs = np.concatenate([np.linspace(0.78, 0.94, 9), [0.96]]) * f_n
    sweep = helidyn.nonlinear_sweep(stage, freqs)
    static = np.array([F_STATIC / K_MESH + BACKLASH / 2, 0.0])  # q on the drive flank at rest
    up = one_dof_sweep(freqs, static)
    down = one_dof_sweep(freqs[::-1], static)[::-1]
    np.testing.assert_allclose(sweep.branches["up"].dte_rms_m[:, 0], up, rtol=2e-4)
    np.testing.assert_allclose(sweep.branches["down"].dte_rms_m[:, 0], down, rtol=2e-4)
    # and the two branches do differ inside the loop: the comparison covers both solutions
    assert np.max(np.abs(np.array(up) - np.array(down)) / np.array(up)) > 0.5


def test_backlash_oscillator_softening_jump() -> None:
    stage = one_mesh_stage()
    f_n = math.sqrt(K_MESH / M_EQ) / (2 * math.pi)
    freqs = np.linspace(0.6, 1.2, 61) * f_n
    sweep = helidyn.nonlinear_sweep(stage, freqs)
    up = sweep.branches["up"].dte_rms_m[:, 0]
    down = sweep.branches["down"].dte_rms_m[:, 0]
    loop = sweep.hysteresis("u1", rtol=0.2)  # the pinion's rotation (z2 is round-off in a spur mesh)
    differ = freqs[np.abs(up - down) > 0.2 * np.maximum(up, down)]
    assert differ.size >= 3
    # softening: the coexistence interval lies below the linear resonance
    assert differ.max() < f_n
    # the down sweep stays on the upper branch to a lower frequency than where the up sweep jumps up
    jump_up = freqs[np.argmax(np.diff(up)) + 1]  # the up sweep lands on the upper branch here
    jump_down = freqs[np.argmax(np.diff(down))]  # the down sweep falls to the lower branch here
    assert jump_down < jump_up
    # on the upper branch the teeth part, below the loop and above the linear resonance on the same curve
    assert sweep.branches["down"].loss_of_contact_fraction[np.searchsorted(freqs, differ.min()), 0] > 0.2
    assert np.all(sweep.branches["up"].loss_of_contact_fraction[freqs < differ.min() - 2 * (freqs[1] - freqs[0])] == 0)
    step = freqs[1] - freqs[0]
    assert loop.size and differ.min() - step <= loop.min() and loop.max() <= differ.max() + step


def test_orbit_is_a_periodic_solution_of_the_full_equations() -> None:
    stage = separating_stage()
    f_hz = 2600.0
    steady = helidyn.nonlinear_steady_state(stage, f_hz)
    assert steady.period_multiple == 1 and steady.stable
    assert 0.1 < steady.loss_of_contact_fraction[0] < 0.9  # a real separation
    history = steady.history
    a = stage.assembly
    c = damping_matrix(stage)
    inv_m = 1 / a.mass_diag
    omega = 2 * math.pi * f_hz
    km = np.array([m.mean_stiffness_n_per_m for m in stage.meshes])
    ka = np.array([m.stiffness_amplitude_n_per_m for m in stage.meshes])
    te = np.array([m.te_amplitude_m for m in stage.meshes])
    half = np.array([m.backlash_m / 2 for m in stage.meshes])
    v = a.mesh_vectors
    k_support = a.support_stiffness_matrix
    n = a.n_dof

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x, xd = y[:n], y[n:]
        delta = v @ x - te * np.sin(omega * t)
        carried = np.where(delta > half, delta - half, np.where(delta < -half, delta + half, 0.0))
        force = (km + ka * np.sin(omega * t)) * carried
        return np.concatenate([xd, inv_m * (a.static_load - k_support @ x - c @ xd - v.T @ force)])

    def crossing(i: int, sign: float):
        def event(t: float, y: np.ndarray) -> float:
            return float(v[i] @ y[:n] - te[i] * math.sin(omega * t) - sign * half[i])

        return event

    events = [crossing(i, s) for i in range(len(half)) for s in (1.0, -1.0)]
    y0 = np.concatenate([history.displacement_m[0], history.velocity_m_per_s[0]])
    period = 1 / f_hz
    sol = solve_ivp(
        rhs,
        (0, period),
        y0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-18,
        events=events,
        t_eval=np.append(history.t_s, period),
    )
    assert sol.success
    # both meshes lose and regain contact once per period
    assert sum(len(e) for e in sol.t_events) == 4
    scale = np.abs(y0[:n]).max()
    # after one period the independent integration is back where it started: a periodic orbit
    np.testing.assert_allclose(sol.y[:n, -1], y0[:n], rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(sol.y[:n, :-1].T, history.displacement_m, rtol=0, atol=1e-8 * scale)
    # and the times out of contact agree with the located switches
    t_apart = sorted(np.concatenate(sol.t_events[:2]))  # mesh 0: leaves (δ = b/2 going down), returns
    assert (t_apart[1] - t_apart[0]) / period == pytest.approx(steady.loss_of_contact_fraction[0], rel=1e-6)


@pytest.mark.parametrize("stage", [separating_stage(), one_mesh_stage()], ids=["reference-50Nm", "one-mesh"])
def test_energy_balance_over_a_period_closes(stage: GearSystem) -> None:
    f_hz = 2600.0 if stage.name == "reference" else 2200.0  # both on a branch where the teeth part
    steady = helidyn.nonlinear_steady_state(stage, f_hz, steps_per_period=1024)
    assert steady.period_multiple == 1 and steady.loss_of_contact_fraction.max() > 0.1
    h = steady.history
    assert h.velocity_m_per_s is not None
    omega = 2 * math.pi * f_hz
    t = h.t_s
    c = damping_matrix(stage)
    dissipated = np.einsum("ti,ij,tj->t", h.velocity_m_per_s, c, h.velocity_m_per_s).mean()
    k_rate = np.array([m.stiffness_amplitude_n_per_m for m in stage.meshes]) * omega
    phase_k = np.radians([m.stiffness_phase_deg for m in stage.meshes])
    phase_e = np.radians([m.te_phase_deg for m in stage.meshes])
    e_rate = np.array([m.te_amplitude_m for m in stage.meshes]) * omega * np.cos(omega * t[:, None] + phase_e)
    half = np.array([m.backlash_m / 2 for m in stage.meshes])
    delta = h.mesh_deflection_m
    carried = np.where(delta > half, delta - half, np.where(delta < -half, delta + half, 0.0))
    parametric = 0.5 * k_rate * np.cos(omega * t[:, None] + phase_k) * carried**2
    supplied = (parametric - e_rate * h.mesh_force_n).sum(axis=1).mean()
    assert dissipated > 0
    assert supplied == pytest.approx(dissipated, rel=1e-4)


def test_fourth_order_convergence_in_the_step() -> None:
    stage = separating_stage()
    f_hz = 2650.0
    values = {
        steps: helidyn.nonlinear_steady_state(stage, f_hz, steps_per_period=steps).dte_rms_m[0]
        for steps in (32, 64, 128, 1024)
    }
    best = values[1024]
    errors = [abs(values[s] - best) / best for s in (32, 64, 128)]
    assert errors[2] < 1e-6  # the default step
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert min(orders) > 3.0, (errors, orders)


def test_bad_inputs_name_their_field() -> None:
    stage = separating_stage()
    with pytest.raises(helidyn.ModelError) as info:
        helidyn.nonlinear_sweep(stage, [1000.0], directions=["sideways"])
    assert info.value.field == "directions"
    with pytest.raises(helidyn.ModelError) as info:
        helidyn.nonlinear_steady_state(stage, 1000.0, steps_per_period=8)
    assert info.value.field == "steps_per_period"
    with pytest.raises(helidyn.ModelError) as info:
        helidyn.nonlinear_steady_state(stage.replace(damping_ratio=0.0), 1000.0)
    assert info.value.field == "damping_ratio"
    with pytest.raises(helidyn.ModelError) as info:
        stage.with_meshes(backlash_m=-1e-6)
    assert info.value.field == "backlash_m"


def test_parametric_instability_is_reported_not_hidden() -> None:
    # ka/km = 0.9 at 1100 Hz: Floquet-unstable (a tongue of the linear model); with the symmetry broken by
    # an asymmetric load the motion grows without bound, backlash or not
    stage = helidyn.apply_parameter(helidyn.reference_stage().with_asymmetry(0.2), "ka_over_km", 0.9)
    assert helidyn.floquet_stability(stage, [1100.0], [0.9]).spectral_radius[0, 0] > 1.1
    with pytest.raises(helidyn.backlash.UnboundedMotionError):
        helidyn.nonlinear_steady_state(stage, 1100.0)
    sweep = helidyn.nonlinear_sweep(stage, [700.0, 1100.0], directions=["up"])
    branch = sweep.branches["up"]
    assert branch.period_multiple.tolist()[1] == -1 and np.isnan(branch.rms_m[1]).all()
    assert branch.period_multiple[0] == 1  # the stable point before it is unaffected
    assert sweep.to_dict(["z2"])["branches"]["up"]["rms_m"]["z2"][1] is None  # JSON without NaN
