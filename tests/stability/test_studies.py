"""Parameter studies with MAC tracking, the Campbell diagram, mesh phasing."""

from __future__ import annotations

import math

import numpy as np
import pytest

import helidyn
from helidyn.parameters import apply_parameter, apply_parameters


def test_parameters_apply_where_they_say(reference: helidyn.GearSystem) -> None:
    s = apply_parameter(reference, "support_stiffness_n_per_m.z", 1e8)
    assert {g.support_stiffness_n_per_m.z for g in s.gears} == {1e8}
    s = apply_parameter(reference, "gears.1.support_stiffness_n_per_m.z", 3e8)
    assert s.gear("1").support_stiffness_n_per_m.z == 3e8 and s.gear("3").support_stiffness_n_per_m.z == 1.7e8
    s = apply_parameter(reference, "meshes.1.phase_deg", 90.0)
    assert (s.meshes[1].stiffness_phase_deg, s.meshes[1].te_phase_deg, s.meshes[0].te_phase_deg) == (90.0, 90.0, 0.0)
    s = apply_parameter(reference, "ka_over_km", 0.1)
    assert all(m.stiffness_amplitude_n_per_m == pytest.approx(2e7) for m in s.meshes)
    s = apply_parameters(reference, {"asymmetry": 0.5, "input_torque_nm": 1000.0})
    assert (s.gear("1").torque_nm, s.gear("3").torque_nm) == (1000.0, 500.0)


@pytest.mark.parametrize("name", ["mass", "gears.9.mass_kg", "gears.1.colour", "meshes.5.psi_deg", "meshes.x.psi_deg"])
def test_unknown_parameters(reference: helidyn.GearSystem, name: str) -> None:
    with pytest.raises(helidyn.ModelError) as info:
        apply_parameter(reference, name, 1.0)
    assert info.value.field == "parameter"


def test_tracking_follows_a_crossing_mode(reference: helidyn.GearSystem) -> None:
    """The all-gear axial sliding mode sqrt(kz/m) is mesh-free: as kz grows it crosses coupled modes
    without veering.  The tracked curve follows the closed form; the sorted one does not."""
    kz = np.linspace(1.0e8, 3.0e8, 41)
    result = helidyn.study(reference, "support_stiffness_n_per_m.z", kz)
    start = helidyn.modal_analysis(apply_parameter(reference, "support_stiffness_n_per_m.z", kz[0]))
    column = int(np.argmin(np.abs(start.frequencies_hz - math.sqrt(kz[0] / 4.14) / (2 * math.pi))))
    expected = np.sqrt(kz / 4.14) / (2 * math.pi)
    np.testing.assert_allclose(result.frequencies_hz[:, column], expected, rtol=1e-9)
    index_curve = result.sorted_frequencies_hz[:, column]
    assert np.abs(index_curve - expected).max() > 10.0  # plain sorting jumps to another mode
    assert np.median(result.mac) > 0.99  # (at an exact crossing a degenerate pair may mix: MAC 0.5 there)


def test_table5_trend_modes_2_3_11_fall(reference: helidyn.GearSystem) -> None:
    result = helidyn.study(reference, "helix_angle_deg", np.linspace(20.0, 35.0, 31))
    for column in (1, 2, 10):
        assert np.all(np.diff(result.frequencies_hz[:, column]) < 0)
    assert np.all(np.diff(result.frequencies_hz[:, 4]) > 0)  # mode 5 rises
    mid = int(np.argmin(np.abs(result.values - 30.0)))
    np.testing.assert_allclose(result.frequencies_hz[mid], helidyn.modal_analysis(reference).frequencies_hz)


def test_peak_rms_is_proportional_to_asymmetry(reference: helidyn.GearSystem) -> None:
    result = helidyn.study(reference, "asymmetry", [0.05, 0.1, 0.2], analyses=("modes", "peaks"))
    per_unit = result.peak_rms_m["wy2"] / result.values
    np.testing.assert_allclose(per_unit, per_unit[0], rtol=1e-9)
    assert set(result.max_dynamic_factor) == {"1-2", "3-2"}


def test_campbell_crossings(reference: helidyn.GearSystem) -> None:
    diagram = helidyn.campbell(reference, 100.0, 8000.0)
    teeth = 47
    for crossing in diagram.crossings:
        if crossing.source == "mesh":
            assert crossing.order * teeth * crossing.speed_rpm / 60 == pytest.approx(crossing.frequency_hz, rel=1e-12)
    excited = [c for c in diagram.crossings if c.excitation_n > 1e-6 * diagram.crossings[0].excitation_n]
    # Symmetric load, in-phase meshes: only Type B mesh modes are excited at mesh orders.
    assert excited and all(c.symmetry == "B" and c.kind == "mesh" for c in excited)
    assert diagram.crossings[0].frequency_hz == pytest.approx(2629.77, abs=0.01) and diagram.crossings[0].order == 1
    asymmetric = helidyn.campbell(reference.with_asymmetry(0.2), 100.0, 8000.0)
    assert any(c.symmetry == "A" and c.excitation_n > 1.0 for c in asymmetric.crossings)
    assert diagram.shaft_order_hz["2"][-1] == pytest.approx(8000.0 / 60.0)  # equal teeth: 1:1


def test_campbell_needs_teeth(reference: helidyn.GearSystem) -> None:
    stage = reference.with_gears(teeth=None)
    with pytest.raises(helidyn.ModelError, match="teeth"):
        helidyn.campbell(stage, 100.0, 1000.0)


def test_tooth_phasing(reference: helidyn.GearSystem) -> None:
    assert helidyn.mesh_phases_deg(reference) == [0.0, 180.0]  # 47 teeth
    assert helidyn.mesh_phases_deg(reference.with_gears(teeth=48)) == [0.0, 0.0]
    three = helidyn.three_pinion_stage()
    np.testing.assert_allclose(helidyn.mesh_phases_deg(three), [0.0, 240.0, 120.0], atol=1e-9)  # 47·120/360 = 15 + 2/3


def test_anti_phase_meshes_swap_the_excited_family(reference: helidyn.GearSystem) -> None:
    """In phase, a symmetric load excites only Type B (y2 = wy2 = 0); in anti-phase with no stiffness
    variation only Type A (z2 = u2 = 0).  With ka > 0 anti-phase still lets B in, at second order."""
    f = np.linspace(10.0, 5000.0, 400)
    in_phase = helidyn.forced_response(reference, f)
    anti = helidyn.with_tooth_phasing(reference)  # 47 teeth: 180°
    rigid_anti = helidyn.forced_response(anti.with_meshes(stiffness_amplitude_n_per_m=0.0), f)
    assert in_phase.rms("y2").max() < 1e-12 * in_phase.rms_m.max()
    assert rigid_anti.rms("z2").max() < 1e-12 * rigid_anti.rms_m.max()
    assert rigid_anti.rms("u2").max() < 1e-12 * rigid_anti.rms_m.max()
    assert rigid_anti.rms("y2").max() > 1e-7
    varying_anti = helidyn.forced_response(anti, f)
    assert varying_anti.rms("z2").max() < 0.05 * in_phase.rms("z2").max()


def test_a_refused_study_value_is_named_in_plain_numbers() -> None:
    with pytest.raises(helidyn.ModelError) as info:
        helidyn.study(helidyn.reference_stage(), "helix_angle_deg", np.array([10.0, 70.0]), analyses=["modes"])
    assert info.value.field == "values" and info.value.value == 70.0
    assert str(info.value).startswith("helix_angle_deg = 70: ") and "np." not in str(info.value)
