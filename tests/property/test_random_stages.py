"""Property tests on random valid power-combining stages."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import helidyn
from tests.validation.hill import dense_hill

positive = st.floats(min_value=0.5, max_value=2.0)


@st.composite
def stages(draw: st.DrawFn) -> helidyn.GearSystem:
    n_pinions = draw(st.integers(min_value=1, max_value=4))
    angles = draw(
        st.lists(st.floats(min_value=0.0, max_value=359.0), min_size=n_pinions, max_size=n_pinions, unique=True)
    )
    # keep pinions at least 20 degrees apart
    angles = sorted(angles)
    if any(abs(a - b) < 20.0 for a, b in itertools.pairwise(angles)) or (
        len(angles) > 1 and angles[0] + 360 - angles[-1] < 20
    ):
        angles = [i * 360.0 / n_pinions for i in range(n_pinions)]

    def gear(name: str, torque: float) -> helidyn.Gear:
        support = helidyn.SupportStiffness(*(draw(positive) * 2e8 for _ in range(5)), u=0.0)
        return helidyn.Gear(
            name=name,
            mass_kg=4.0 * draw(positive),
            polar_inertia_kg_m2=0.012 * draw(positive),
            diametral_inertia_kg_m2=0.006 * draw(positive),
            base_radius_m=0.075 * draw(positive),
            support_stiffness_n_per_m=support,
            torque_nm=torque,
        )

    output = gear("out", 0.0)
    pinions = [gear(f"p{i}", 1000.0 * draw(positive)) for i in range(n_pinions)]
    meshes = []
    for pinion, angle in zip(pinions, angles, strict=False):
        km = 2e8 * draw(positive)
        meshes.append(
            helidyn.Mesh(
                driver=pinion.name,
                driven="out",
                psi_deg=angle,
                mean_stiffness_n_per_m=km,
                stiffness_amplitude_n_per_m=km * draw(st.floats(min_value=0.0, max_value=0.05)),
                te_amplitude_m=1e-6 * draw(positive),
                stiffness_phase_deg=draw(st.floats(min_value=-180, max_value=180)),
                te_phase_deg=draw(st.floats(min_value=-180, max_value=180)),
            )
        )
    return helidyn.GearSystem(
        helix_angle_deg=draw(st.floats(min_value=0.0, max_value=45.0)),
        damping_ratio=draw(st.floats(min_value=0.01, max_value=0.08)),
        gears=(output, *pinions),
        meshes=tuple(meshes),
    )


SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(stages())
def test_matrices_symmetric_psd(stage: helidyn.GearSystem) -> None:
    k = stage.assembly.stiffness_matrix
    np.testing.assert_array_equal(k, k.T)
    eig = np.linalg.eigvalsh(k)
    assert eig.min() >= -1e-9 * eig.max()
    modes = helidyn.modal_analysis(stage)
    assert modes.frequencies_hz[0] == 0.0 and np.all(modes.frequencies_hz[1:] > 0)


@SETTINGS
@given(stages(), st.randoms(use_true_random=False))
def test_frequencies_independent_of_order_and_names(stage: helidyn.GearSystem, rng: object) -> None:
    import random

    assert isinstance(rng, random.Random)
    gears = list(stage.gears)
    rng.shuffle(gears)
    meshes = list(stage.meshes)
    rng.shuffle(meshes)
    rename = {g.name: f"g{i}" for i, g in enumerate(gears)}
    gears = [dataclasses.replace(g, name=rename[g.name]) for g in gears]
    meshes = [dataclasses.replace(m, driver=rename[m.driver], driven=rename[m.driven]) for m in meshes]
    other = stage.replace(gears=tuple(gears), meshes=tuple(meshes))
    f1 = helidyn.modal_analysis(stage).frequencies_hz
    f2 = helidyn.modal_analysis(other).frequencies_hz
    np.testing.assert_allclose(f1, f2, rtol=1e-9, atol=1e-6)
    s1 = helidyn.static_response(stage).mesh_force_n
    s2 = helidyn.static_response(other).mesh_force_n
    np.testing.assert_allclose(sorted(s1), sorted(s2), rtol=1e-9)


@SETTINGS
@given(stages(), st.floats(min_value=50.0, max_value=6000.0))
def test_harmonic_balance_converges_and_matches_dense_hill(stage: helidyn.GearSystem, f_hz: float) -> None:
    auto = helidyn.forced_response(stage, [f_hz])
    fixed = helidyn.forced_response(stage, [f_hz], harmonics=12)
    dense = dense_hill(stage, f_hz, 12)
    scale = np.abs(dense).max()
    np.testing.assert_allclose(fixed.displacement_harmonics[0], dense[12:], atol=1e-9 * scale)
    mask = fixed.rms_m[0] > 1e-6 * fixed.rms_m.max()
    np.testing.assert_allclose(auto.rms_m[0][mask], fixed.rms_m[0][mask], rtol=1e-7)


@SETTINGS
@given(stages())
def test_json_round_trip(stage: helidyn.GearSystem) -> None:
    assert helidyn.GearSystem.from_json(stage.to_json()) == stage
