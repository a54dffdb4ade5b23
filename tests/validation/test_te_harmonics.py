"""Multi-harmonic transmission error: harmonic balance against time integration and an exact identity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import helidyn
from helidyn import Mesh, ModelError, TEHarmonic
from tests.validation.hill import dense_hill


def with_harmonics(stage: helidyn.GearSystem, per_mesh: list[tuple[TEHarmonic, ...]]) -> helidyn.GearSystem:
    meshes = tuple(dataclasses.replace(m, te_harmonics=h) for m, h in zip(stage.meshes, per_mesh, strict=True))
    return stage.replace(meshes=meshes)


@pytest.mark.parametrize("f_hz", [450.0, 1300.0, 2630.0])
def test_against_shooting(reference: helidyn.GearSystem, f_hz: float) -> None:
    stage = with_harmonics(
        reference.with_asymmetry(0.1),
        [(TEHarmonic(2, 0.4e-6, 30.0), TEHarmonic(3, 0.2e-6, -45.0)), (TEHarmonic(2, 0.3e-6, 100.0),)],
    )
    hb = helidyn.forced_response(stage, [f_hz])
    sim = helidyn.simulate(stage, f_hz, samples_per_period=128)
    rms = np.array([sim.rms(n) for n in stage.dof_names])
    mask = hb.rms_m[0] > 1e-6 * hb.rms_m.max()
    np.testing.assert_allclose(rms[mask], hb.rms_m[0][mask], rtol=1e-5)
    history = hb.time_history(f_hz, sim.t_s)
    np.testing.assert_allclose(
        history.mesh_deflection_m, sim.mesh_deflection_m, atol=1e-6 * np.abs(sim.mesh_deflection_m).max()
    )


def test_against_dense_hill(reference: helidyn.GearSystem) -> None:
    stage = with_harmonics(reference, [(TEHarmonic(2, 0.5e-6, 10.0),), (TEHarmonic(4, 0.1e-6, 70.0),)])
    fast = helidyn.forced_response(stage, [1100.0], harmonics=12)
    dense = dense_hill(stage, 1100.0, 12)
    np.testing.assert_allclose(fast.displacement_harmonics[0], dense[12:], atol=1e-10 * np.abs(dense).max())


def test_order_two_at_f_equals_order_one_at_2f(reference: helidyn.GearSystem) -> None:
    """Without stiffness variation the stage is time-invariant: a 2nd-order TE at mesh frequency f
    drives harmonic 2 exactly as a 1st-order TE of the same amplitude drives harmonic 1 at 2f."""
    rigid = reference.with_meshes(stiffness_amplitude_n_per_m=0.0)
    only_second = rigid.with_meshes(te_amplitude_m=0.0, te_harmonics=(TEHarmonic(2, 1e-6, 25.0),))
    only_first = rigid.with_meshes(te_amplitude_m=1e-6, te_phase_deg=25.0)
    for f_hz in (400.0, 1314.9):
        a = helidyn.forced_response(only_second, [f_hz]).displacement_harmonics[0, 2]
        b = helidyn.forced_response(only_first, [2 * f_hz]).displacement_harmonics[0, 1]
        np.testing.assert_allclose(a, b, atol=1e-12 * np.abs(b).max())


def test_json_and_validation(reference: helidyn.GearSystem) -> None:
    stage = with_harmonics(reference, [(TEHarmonic(2, 1e-7),), ()])
    again = helidyn.GearSystem.from_json(stage.to_json())
    assert again == stage and again.meshes[0].te_harmonics[0].order == 2
    data = stage.to_dict()
    data["meshes"][0]["te_harmonics"] = [{"order": 1, "amplitude_m": 1e-7}]
    with pytest.raises(ModelError) as info:
        helidyn.GearSystem.from_dict(data)
    assert info.value.field == "meshes[0].te_harmonics[0].order"
    with pytest.raises(ModelError, match="repeats an order"):
        Mesh("1", "2", 0.0, 2e8, te_harmonics=(TEHarmonic(3, 1e-7), TEHarmonic(3, 2e-7)))
    with pytest.raises(ModelError, match="amplitude_m"):
        TEHarmonic(2, -1e-7)
    with pytest.raises(ModelError, match="harmonics must be at least"):
        helidyn.forced_response(with_harmonics(reference, [(TEHarmonic(5, 1e-7),), ()]), [100.0], harmonics=3)
