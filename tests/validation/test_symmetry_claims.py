"""The document's symmetry and linearity claims, checked over whole sweeps."""

from __future__ import annotations

import numpy as np
import pytest

import helidyn

SWEEP = np.linspace(10.0, 5000.0, 600)


def test_symmetric_load_suppresses_y2_and_wy2(reference: helidyn.GearSystem) -> None:
    result = helidyn.forced_response(reference, SWEEP)
    scale = result.rms_m.max()
    for name in ("y2", "wy2"):
        assert result.rms(name).max() < 1e-12 * scale  # round-off, not 0.001 µm
    for name in ("z2", "u2"):
        assert result.rms(name).max() > 1e-7


@pytest.mark.parametrize("name", ["y2", "wy2"])
def test_asymmetric_response_is_proportional_to_e(reference: helidyn.GearSystem, name: str) -> None:
    per_unit = [helidyn.forced_response(reference.with_asymmetry(e), SWEEP).rms(name) / e for e in (0.05, 0.1, 0.2)]
    assert per_unit[0].max() > 1e-7
    for other in per_unit[1:]:
        np.testing.assert_allclose(other, per_unit[0], rtol=1e-9)


def test_no_stiffness_variation_no_asymmetric_response(reference: helidyn.GearSystem) -> None:
    stage = reference.with_meshes(stiffness_amplitude_n_per_m=0.0)
    for e in (0.1, 0.5, 1.0):
        result = helidyn.forced_response(stage.with_asymmetry(e), SWEEP)
        assert result.rms("y2").max() < 1e-12 * result.rms_m.max()
        assert result.rms("wy2").max() < 1e-12 * result.rms_m.max()


def test_asymmetry_excites_type_a_modes(reference: helidyn.GearSystem, reference_modes: helidyn.ModalResult) -> None:
    """The two largest y2 peaks under asymmetry sit at Type A mesh modes (the document: 612 and 2154 Hz)."""
    f = np.linspace(400.0, 5000.0, 4601)
    y2 = helidyn.forced_response(reference.with_asymmetry(0.1), f).rms("y2")
    peaks = f[1:-1][(y2[1:-1] > y2[:-2]) & (y2[1:-1] > y2[2:])]
    big = peaks[np.argsort(-np.interp(peaks, f, y2))][:2]
    type_a = reference_modes.frequencies_hz[
        [
            i
            for i, (c, k) in enumerate(zip(reference_modes.symmetry, reference_modes.kind, strict=False))
            if c == "A" and k == "mesh"
        ]
    ]
    for peak in big:
        assert np.min(np.abs(type_a - peak)) < 0.01 * peak
    assert sorted(np.round(big, -1)) == [610.0, 2150.0]


def test_response_scales_with_transmission_error_without_load(reference: helidyn.GearSystem) -> None:
    unloaded = reference.with_input_torque(0.0)
    one = helidyn.forced_response(unloaded, SWEEP[::10]).rms_m
    three = helidyn.forced_response(unloaded.with_meshes(te_amplitude_m=3e-6), SWEEP[::10]).rms_m
    np.testing.assert_allclose(three, 3 * one, rtol=1e-9, atol=1e-14 * one.max())


def test_mirror_phase_swaps_nothing_for_symmetric_stage(reference: helidyn.GearSystem) -> None:
    """Relabelling the inputs (3 first) mirrors the response: y2 stays 0, z2 unchanged."""
    swapped = reference.replace(meshes=tuple(reversed(reference.meshes)))
    a = helidyn.forced_response(reference, SWEEP[::20])
    b = helidyn.forced_response(swapped, SWEEP[::20])
    np.testing.assert_allclose(a.rms("z2"), b.rms("z2"), rtol=1e-10)
