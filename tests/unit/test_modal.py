"""Modal analysis: orthogonality, closed forms, classes, kinds, energies."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import helidyn

N_PER_UM = 1e6


def test_shapes_are_mass_normalised(reference: helidyn.GearSystem, reference_modes: helidyn.ModalResult) -> None:
    a = reference.assembly
    phi = reference_modes.shapes
    np.testing.assert_allclose(phi.T @ (a.mass_diag[:, None] * phi), np.eye(18), atol=1e-10)
    omega2 = (2 * math.pi * reference_modes.frequencies_hz) ** 2
    np.testing.assert_allclose(phi.T @ a.stiffness_matrix @ phi, np.diag(omega2), atol=1e-6 * omega2.max())


def test_frequencies_ascending_and_rotation_exactly_zero(reference_modes: helidyn.ModalResult) -> None:
    f = reference_modes.frequencies_hz
    assert f[0] == 0.0 and reference_modes.kind[0] == "rigid"
    assert np.all(np.diff(f) >= 0)


@pytest.mark.parametrize(
    ("stiffness_n_per_um", "inertia", "count"),
    [
        (270, "mass", 3),  # sqrt(kx/m), every gear
        (440, "tilt", 3),  # sqrt(kwx r²/I), every gear
        (170, "mass", 1),  # sqrt(kz/m): all gears sliding together
        (200, "mass", 1),  # sqrt(ky/m)
        (710, "tilt", 1),  # sqrt(kwy r²/I)
    ],
)
def test_closed_form_frequencies(
    reference_modes: helidyn.ModalResult, stiffness_n_per_um: float, inertia: str, count: int
) -> None:
    k = stiffness_n_per_um * N_PER_UM
    m = 4.14 if inertia == "mass" else 0.0058 / 0.075**2
    expected = math.sqrt(k / m) / (2 * math.pi)
    matches = np.isclose(reference_modes.frequencies_hz, expected, rtol=1e-9)
    assert matches.sum() == count, (expected, reference_modes.frequencies_hz)


def test_spur_torsional_limit() -> None:
    """Two gears, β = 0, very stiff supports: the mesh mode tends to sqrt(km (r1²/J1 + r2²/J2))."""
    stiff = helidyn.SupportStiffness(1e15, 1e15, 1e15, 1e15, 1e15)
    g1 = helidyn.Gear("p", 2.0, 0.004, 0.002, 0.05, stiff, torque_nm=100.0)
    g2 = helidyn.Gear("w", 6.0, 0.05, 0.025, 0.12, stiff)
    km = 3e8
    stage = helidyn.GearSystem(0.0, (g1, g2), (helidyn.Mesh("p", "w", 0.0, km),))
    f = helidyn.modal_analysis(stage).frequencies_hz
    expected = math.sqrt(km * (0.05**2 / 0.004 + 0.12**2 / 0.05)) / (2 * math.pi)
    assert f[1] == pytest.approx(expected, rel=1e-5)


def test_energies_add_up(reference_modes: helidyn.ModalResult) -> None:
    kinetic = reference_modes.kinetic_energy_by_dof.sum(axis=1)
    np.testing.assert_allclose(kinetic, 1.0, rtol=1e-10)
    strain = reference_modes.support_energy_by_dof.sum(axis=1) + reference_modes.mesh_energy_fraction.sum(axis=1)
    np.testing.assert_allclose(strain[1:], 1.0, rtol=1e-9)
    assert strain[0] == 0.0
    np.testing.assert_allclose(reference_modes.kinetic_energy_by_gear.sum(axis=1), 1.0, rtol=1e-10)


def test_kinds_follow_mesh_deformation(reference: helidyn.GearSystem, reference_modes: helidyn.ModalResult) -> None:
    deflection = reference.assembly.mesh_vectors @ reference_modes.shapes
    for i, kind in enumerate(reference_modes.kind):
        if kind == "mesh":
            assert np.abs(deflection[:, i]).max() > 1e-6
        else:
            assert np.abs(deflection[:, i]).max() < 1e-9
    # The notes' corrections of Table 2's descriptions: 13-16 are mesh-free, 18 is elastic.
    assert reference_modes.kind[12:16] == ("bearing",) * 4
    assert reference_modes.kind[17] == "mesh"
    assert reference_modes.symmetry[4] == "A"


def _value(modes: helidyn.ModalResult, i: int, name: str) -> float:
    return float(modes.shapes[modes.dof_names.index(name), i])


def test_type_a_and_b_patterns(reference_modes: helidyn.ModalResult) -> None:
    """The document's definitions, exactly, for every mode (degenerate groups included)."""
    scale = np.abs(reference_modes.shapes).max()
    tol = 1e-9 * scale
    for i, cls in enumerate(reference_modes.symmetry):
        v = functools.partial(_value, reference_modes, i)
        if cls == "A":
            assert v("y1") == pytest.approx(v("y3"), abs=tol)
            assert v("wy1") == pytest.approx(v("wy3"), abs=tol)
            assert v("z1") == pytest.approx(-v("z3"), abs=tol)
            assert v("u1") == pytest.approx(-v("u3"), abs=tol)
            assert abs(v("z2")) < tol and abs(v("u2")) < tol
        else:
            assert cls == "B"
            assert v("y1") == pytest.approx(-v("y3"), abs=tol)
            assert v("wy1") == pytest.approx(-v("wy3"), abs=tol)
            assert v("z1") == pytest.approx(v("z3"), abs=tol)
            assert v("u1") == pytest.approx(v("u3"), abs=tol)
            assert abs(v("y2")) < tol and abs(v("wy2")) < tol


def test_document_output_relations_hold_for_mesh_modes(reference_modes: helidyn.ModalResult) -> None:
    """y2 = -(y1+y3), wy2 = wy1+wy3 (A) and z2 = -(z1+z3), u2 = u1+u3 (B).

    Independent reason: with identical gears the mesh forces cancel in
    y1+y2+y3, wy2-wy1-wy3, z1+z2+z3 and u2-u1-u3, so those combinations move
    only at the support-only frequencies; every mesh-deforming mode has them 0.
    """
    tol = 1e-9
    for i, cls in enumerate(reference_modes.symmetry):
        if reference_modes.kind[i] != "mesh":
            continue
        v = functools.partial(_value, reference_modes, i)
        if cls == "A":
            assert v("y2") == pytest.approx(-(v("y1") + v("y3")), abs=tol)
            assert v("wy2") == pytest.approx(v("wy1") + v("wy3"), abs=tol)
        else:
            assert v("z2") == pytest.approx(-(v("z1") + v("z3")), abs=tol)
            assert v("u2") == pytest.approx(v("u1") + v("u3"), abs=tol)


def test_degenerate_groups_are_symmetry_adapted(reference_modes: helidyn.ModalResult) -> None:
    f = reference_modes.frequencies_hz
    group = np.flatnonzero(np.isclose(f, 1285.29, rtol=1e-5))
    assert group.size == 3
    classes = sorted(reference_modes.symmetry[i] for i in group)
    assert classes == ["A", "A", "B"]  # x2 alone and x1 + x3 are even in x... odd under P; x1 - x3 is even
    dominant = {tuple(sorted(reference_modes.dominant_dofs(i, 2))) for i in group}
    assert ("x2",) in dominant and ("x1", "x3") in dominant


def test_three_pinion_has_no_classes(three_pinion: helidyn.GearSystem) -> None:
    modes = helidyn.modal_analysis(three_pinion)
    assert modes.n_modes == 24
    assert set(modes.symmetry) == {None}
    assert modes.frequencies_hz[0] == 0.0


def test_to_dict_shape(reference_modes: helidyn.ModalResult) -> None:
    data = reference_modes.to_dict()
    assert len(data["modes"]) == 18 and len(data["dof_names"]) == 18
    mode = data["modes"][11]
    assert set(mode) >= {"index", "frequency_hz", "symmetry", "kind", "mesh_energy_fraction", "shape"}
    assert mode["symmetry"] == "B" and mode["kind"] == "mesh"
    assert set(mode["mesh_energy_fraction"]) == {"1-2", "3-2"}
