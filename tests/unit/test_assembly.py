"""Assembly: mesh vectors against the document's δ, matrix properties, loads, free rotation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import helidyn
from helidyn.assembly import mesh_vector

COORDS = ("x", "y", "z", "wx", "wy", "u")


def document_delta(x_in: dict[str, float], x_out: dict[str, float], psi: float, beta: float) -> float:
    """The seed document's δ_ij (input i, output j), typed in from its text, without e(t)."""
    s, c = math.sin(psi), math.cos(psi)
    i, j = x_in, x_out
    return (j["y"] * c - j["x"] * s - i["y"] * c + i["x"] * s - j["u"] - i["u"]) * math.cos(beta) + (
        i["z"] - j["z"] - j["wy"] * c + j["wx"] * s - i["wy"] * c + i["wx"] * s
    ) * math.sin(beta)


@pytest.mark.parametrize("psi_deg", [0.0, 37.0, 180.0, 251.0])
@pytest.mark.parametrize("beta_deg", [0.0, 30.0, 55.0])
def test_mesh_vector_reproduces_document_delta(psi_deg: float, beta_deg: float) -> None:
    rng = np.random.default_rng(1)
    for _ in range(5):
        xi, xj = rng.normal(size=6), rng.normal(size=6)
        expected = document_delta(
            dict(zip(COORDS, xi, strict=False)),
            dict(zip(COORDS, xj, strict=False)),
            math.radians(psi_deg),
            math.radians(beta_deg),
        )
        got = mesh_vector(psi_deg, beta_deg, "driver") @ xi + mesh_vector(psi_deg, beta_deg, "driven") @ xj
        assert got == pytest.approx(expected, abs=1e-14)


def test_document_equations_have_two_sign_errors() -> None:
    """The printed mesh terms k·δ·(coefficient) of each equation, against V.

    A consistent model has mesh force −k δ V, i.e. the term +k δ V on the left
    of every equation.  The document's input-gear equations all agree; of the
    output gear's, x2 and z2 carry the wrong sign.
    """
    psi, beta = math.radians(23.0), math.radians(30.0)
    s, c, sb, cb = math.sin(psi), math.cos(psi), math.sin(beta), math.cos(beta)
    printed_output = {"y": cb * c, "x": cb * s, "z": sb, "wy": -sb * c, "wx": sb * s, "u": -cb}
    printed_input = {"y": -cb * c, "x": cb * s, "z": sb, "wy": -sb * c, "wx": sb * s, "u": -cb}
    v_out = dict(zip(COORDS, mesh_vector(23.0, 30.0, "driven"), strict=False))
    v_in = dict(zip(COORDS, mesh_vector(23.0, 30.0, "driver"), strict=False))
    for coordinate in COORDS:
        assert v_in[coordinate] == pytest.approx(printed_input[coordinate], abs=1e-15)
    wrong = {q for q in COORDS if not math.isclose(v_out[q], printed_output[q], abs_tol=1e-15)}
    assert wrong == {"x", "z"}
    for coordinate in wrong:
        assert v_out[coordinate] == pytest.approx(-printed_output[coordinate], abs=1e-15)


def test_printed_signs_would_make_stiffness_unsymmetric() -> None:
    v_in = mesh_vector(0.0, 30.0, "driver")
    v_out = mesh_vector(0.0, 30.0, "driven")
    v = np.concatenate([v_out, v_in])
    rows = v.copy()
    rows[[0, 2]] *= -1  # the printed x2 and z2 equations
    k_printed = np.outer(rows, v)
    assert not np.allclose(k_printed, k_printed.T)
    k_model = np.outer(v, v)
    np.testing.assert_array_equal(k_model, k_model.T)


@pytest.mark.parametrize("name", sorted(helidyn.PRESETS))
def test_matrices_symmetric_and_semidefinite(name: str) -> None:
    a = helidyn.preset(name).assembly
    k = a.stiffness_matrix
    np.testing.assert_array_equal(k, k.T)
    eig = np.linalg.eigvalsh(k)
    assert eig.min() >= -1e-9 * eig.max()
    assert np.all(a.mass_diag > 0)


def test_mesh_stiffness_is_a_sum_of_rank_one_terms(reference: helidyn.GearSystem) -> None:
    a = reference.assembly
    for m in range(a.n_mesh):
        k = np.zeros(a.n_mesh)
        k[m] = 1.0
        assert np.linalg.matrix_rank(a.mesh_stiffness_matrix(k)) == 1
    total = sum(a.mean_stiffness[m] * np.outer(a.mesh_vectors[m], a.mesh_vectors[m]) for m in range(a.n_mesh))
    np.testing.assert_allclose(a.mesh_stiffness_matrix(), total, rtol=1e-15)


def test_mass_matrix_entries(reference: helidyn.GearSystem) -> None:
    m = reference.assembly.mass_diag[:6]
    r2 = 0.075**2
    np.testing.assert_allclose(m, [4.14, 4.14, 4.14, 0.0058 / r2, 0.0058 / r2, 0.0116 / r2], rtol=1e-15)


def test_x_and_wx_drop_out_of_opposed_meshes(reference: helidyn.GearSystem) -> None:
    v = reference.assembly.mesh_vectors
    names = reference.dof_names
    for i, name in enumerate(names):
        if name.startswith(("x", "wx")):
            assert np.all(np.abs(v[:, i]) < 1e-15)


def test_free_rotation_is_exact(reference: helidyn.GearSystem) -> None:
    a = reference.assembly
    phi = a.rigid_modes[:, 0]
    names = reference.dof_names
    u = {n: phi[names.index(n)] for n in ("u1", "u2", "u3")}
    assert u["u1"] == u["u3"] == -u["u2"]
    assert np.count_nonzero(phi) == 3
    assert np.abs(a.stiffness_matrix @ phi).max() == 0.0
    assert a.static_load @ phi == pytest.approx(0.0, abs=1e-9)


def test_elastic_basis_is_mass_orthonormal_and_excludes_rotation(reference: helidyn.GearSystem) -> None:
    a = reference.assembly
    b = a.elastic_basis
    np.testing.assert_allclose(b.T @ (a.mass_diag[:, None] * b), np.eye(b.shape[1]), atol=1e-12)
    np.testing.assert_allclose(b.T @ (a.mass_diag * a.rigid_modes[:, 0]), 0.0, atol=1e-12)


def test_symmetry_operator_commutes(reference: helidyn.GearSystem) -> None:
    a = reference.assembly
    n = a.n_dof
    p = a.apply_symmetry(np.eye(n))
    np.testing.assert_allclose(p @ p, np.eye(n))
    np.testing.assert_allclose(p @ a.stiffness_matrix, a.stiffness_matrix @ p, atol=1e-6)
    assert helidyn.three_pinion_stage().assembly.symmetry_perm is None
    assert helidyn.four_pinion_stage().assembly.symmetry_perm is not None


def test_symmetry_is_lost_when_the_meshes_differ(reference: helidyn.GearSystem) -> None:
    meshes = (
        reference.meshes[0],
        reference.meshes[1].__class__(**{**reference.meshes[1].to_dict(), "mean_stiffness_n_per_m": 2.2e8}),
    )
    assert reference.replace(meshes=meshes).assembly.symmetry_perm is None
