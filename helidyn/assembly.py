"""From a :class:`~helidyn.system.GearSystem` to matrices and vectors.

Every physical fact of the lumped-parameter model lives here, once:

* the mesh vector ``V`` of each mesh, such that the mesh deformation along the
  line of action is ``δ = Vᵀ X − e(t)``;
* the mass matrix (diagonal), the support stiffness (diagonal) and the mesh
  stiffness ``k(t)·V·Vᵀ`` built from those vectors (symmetric and positive
  semi-definite by construction);
* the static load from the torques, ``F[u] = −T / r`` (positive input torque
  compresses its mesh: δ0 > 0);
* the exact free rotation(s) of the train and an M-orthonormal basis of the
  elastic subspace that excludes them;
* the 180° symmetry of a power-combining stage, when it has one.

The document's equations of motion are not typed in anywhere: two of its signs
are wrong (see ``docs/validation.md``); deriving everything from ``V`` avoids that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .errors import ModelError
from .system import COORDINATES

if TYPE_CHECKING:
    from .system import GearSystem

__all__ = [
    "Assembly",
    "assemble",
    "check_supported",
    "mesh_vector",
    "transmission_error",
]

_FloatArray = np.ndarray


def _sin_cos_deg(angle_deg: float) -> tuple[float, float]:
    """sin and cos of an angle in degrees, exact at multiples of 90° (so x drops out exactly)."""
    quarter, rest = divmod(float(angle_deg), 90.0)
    if rest == 0.0:
        return ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))[int(quarter) % 4]
    angle = math.radians(angle_deg)
    return math.sin(angle), math.cos(angle)


def mesh_vector(psi_deg: float, helix_angle_deg: float, role: str) -> _FloatArray:
    """The 6 entries of one gear in a mesh vector ``V``, in DOF order.

    Parameters
    ----------
    psi_deg : float
        Pair angle ψ.
    helix_angle_deg : float
        Helix angle β.
    role : {"driver", "driven"}
        The gear's role in the mesh.

    Returns
    -------
    numpy.ndarray
        ``(x, y, z, wx, wy, u)`` coefficients of the gear's DOFs in δ.

    Examples
    --------
    >>> mesh_vector(0.0, 30.0, "driver").round(4).tolist()
    [0.0, -0.866, 0.5, 0.0, -0.5, -0.866]
    """
    s, c = _sin_cos_deg(psi_deg)
    sb, cb = _sin_cos_deg(helix_angle_deg)
    if role == "driver":
        return np.array([s * cb, -c * cb, sb, s * sb, -c * sb, -cb])
    if role == "driven":
        return np.array([-s * cb, c * cb, -sb, s * sb, -c * sb, -cb])
    raise ValueError(f"role must be 'driver' or 'driven', got {role!r}")


@dataclass(frozen=True, eq=False)
class Assembly:
    """The assembled model of a gear system (SI units throughout).

    Attributes
    ----------
    dof_names : tuple of str
    mass_diag : ndarray, shape (n,)
        Diagonal of M: ``m, m, m, I/r², I/r², J/r²`` per gear.
    support_diag : ndarray, shape (n,)
        Diagonal of the support stiffness Kb.
    mesh_vectors : ndarray, shape (n_mesh, n)
        One row ``V`` per mesh.
    mean_stiffness : ndarray, shape (n_mesh,)
        km per mesh.
    stiffness_amplitude, stiffness_phase_rad : ndarray, shape (n_mesh,)
        ka and φk per mesh.
    te_amplitude, te_phase_rad : ndarray, shape (n_mesh,)
        E and φe per mesh (harmonic 1 of the transmission error).
    te_coefficients : ndarray, shape (n_mesh, P + 1), complex
        Coefficient of e^{+ipωt} of each mesh's e(t) for p = 0..P (p = 0 is 0):
        ``e(t) = 2·Re Σ_p c_p e^{ipωt}``, so ``c_p = A_p e^{iφ_p} / 2i``.
    static_load : ndarray, shape (n,)
        Generalised static force from the torques.
    rigid_modes : ndarray, shape (n, n_rigid)
        Exact free rotations, M-normalised.
    elastic_basis : ndarray, shape (n, n - n_rigid)
        B with ``Bᵀ M B = I`` and ``Bᵀ M Φ_rigid = 0``.
    symmetry : ndarray of int or None, shape (n,)
        The 180° symmetry as a signed permutation: ``(P X)[i] = sign[i] * X[perm[i]]``
        stored as ``perm`` and ``sign``; ``None`` if the stage has none.
    """

    dof_names: tuple[str, ...]
    mass_diag: _FloatArray
    support_diag: _FloatArray
    mesh_vectors: _FloatArray
    mean_stiffness: _FloatArray
    stiffness_amplitude: _FloatArray
    stiffness_phase_rad: _FloatArray
    te_amplitude: _FloatArray
    te_phase_rad: _FloatArray
    te_coefficients: np.ndarray
    static_load: _FloatArray
    rigid_modes: _FloatArray
    elastic_basis: _FloatArray
    symmetry_perm: np.ndarray | None
    symmetry_sign: _FloatArray | None

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def n_mesh(self) -> int:
        return int(self.mesh_vectors.shape[0])

    @property
    def mass_matrix(self) -> _FloatArray:
        return np.diag(self.mass_diag)

    @property
    def support_stiffness_matrix(self) -> _FloatArray:
        return np.diag(self.support_diag)

    def mesh_stiffness_matrix(self, stiffness: _FloatArray | None = None) -> _FloatArray:
        """``Σ k_m V_m V_mᵀ`` for per-mesh stiffnesses (default: the mean km)."""
        k = self.mean_stiffness if stiffness is None else np.asarray(stiffness, dtype=float)
        return _sum_of_outer(self.mesh_vectors, k)

    @property
    def stiffness_matrix(self) -> _FloatArray:
        """Mean stiffness ``Kb + Σ km V Vᵀ``."""
        return self.support_stiffness_matrix + self.mesh_stiffness_matrix()

    @cached_property
    def elastic_modes(self) -> tuple[_FloatArray, _FloatArray]:
        """Squared circular frequencies and M-normalised shapes of the elastic modes.

        Solved in the elastic basis, so the free rotation is excluded exactly.
        Returns ``(omega2, shapes)`` with shapes ``(n_dof, n_elastic)``; read-only.
        """
        basis = self.elastic_basis
        reduced = basis.T @ self.stiffness_matrix @ basis
        omega2, vectors = np.linalg.eigh(reduced)
        omega2 = np.clip(omega2, 0.0, None)
        shapes = basis @ vectors
        omega2.setflags(write=False)
        shapes.setflags(write=False)
        return omega2, shapes

    def transmission_error(self, phase: float | np.ndarray) -> np.ndarray:
        """e(t) of every mesh at mesh-cycle phases ωt, shape (*phase.shape, n_mesh)."""
        return transmission_error(self.te_coefficients, phase)

    def mesh_active(self, omega2: _FloatArray, participation: _FloatArray) -> np.ndarray:
        """Which modes some mesh deforms (``participation = V Φ``): mesh strain energy above round-off.

        A mode below that is neither forced dynamically nor coupled by k(t); dropping it
        changes no result beyond 1e-12.
        """
        energy = (self.mean_stiffness[:, None] * participation**2).sum(axis=0) / np.maximum(omega2, 1e-300)
        result: np.ndarray = energy > 1e-24
        return result

    def apply_symmetry(self, x: _FloatArray) -> _FloatArray:
        """``P x`` for the stage's 180° symmetry (rows of ``x`` are DOFs)."""
        if self.symmetry_perm is None or self.symmetry_sign is None:
            raise ModelError("this stage has no 180° symmetry", field="system", value=None)
        sign = self.symmetry_sign.reshape((-1,) + (1,) * (np.ndim(x) - 1))
        return sign * np.asarray(x)[self.symmetry_perm]


def _sum_of_outer(vectors: _FloatArray, weights: _FloatArray) -> _FloatArray:
    """``Σ_m w_m v_m v_mᵀ``, exactly symmetric in floating point."""
    total = np.zeros((vectors.shape[1], vectors.shape[1]))
    for v, w in zip(vectors, weights, strict=True):
        total += w * np.outer(v, v)
    return total


def _gear_arrays(system: GearSystem) -> tuple[_FloatArray, _FloatArray]:
    mass: list[float] = []
    support: list[float] = []
    for gear in system.gears:
        r2 = gear.base_radius_m**2
        i_d = gear.diametral_inertia_kg_m2 / r2
        mass.extend([gear.mass_kg] * 3 + [i_d, i_d, gear.polar_inertia_kg_m2 / r2])
        support.extend(gear.support_stiffness_n_per_m.as_tuple())
    return np.array(mass), np.array(support)


def _mesh_vectors(system: GearSystem) -> _FloatArray:
    index = {name: i for i, name in enumerate(system.gear_names)}
    vectors = np.zeros((len(system.meshes), system.n_dof))
    for row, mesh in enumerate(system.meshes):
        for role in ("driver", "driven"):
            start = 6 * index[getattr(mesh, role)]
            vectors[row, start : start + 6] = mesh_vector(mesh.psi_deg, system.helix_angle_deg, role)
    return vectors


def _rigid_modes(system: GearSystem, mass_diag: _FloatArray) -> _FloatArray:
    """Free rotations: one per train whose gears all lack torsional support.

    In a free rotation every translation and tilt is zero and driver and driven
    turn in opposite senses of u, so that every mesh's δ stays 0.
    """
    n = system.n_dof
    modes = []
    trains = system.train_of_gear
    signs = system.rotation_signs
    for train in sorted(set(trains)):
        members = [i for i, t in enumerate(trains) if t == train]
        if any(system.gears[i].support_stiffness_n_per_m.u > 0.0 for i in members):
            continue
        mode = np.zeros(n)
        for i in members:
            mode[6 * i + 5] = signs[i]
        mode /= math.sqrt(float(mode @ (mass_diag * mode)))
        modes.append(mode)
    return np.array(modes).T if modes else np.zeros((n, 0))


def _elastic_basis(mass_diag: _FloatArray, rigid: _FloatArray) -> _FloatArray:
    """An M-orthonormal basis of the complement of the rigid modes."""
    sqrt_m = np.sqrt(mass_diag)
    n = mass_diag.size
    if rigid.shape[1] == 0:
        return np.diag(1.0 / sqrt_m)
    # Columns of M^½ Φ_rigid are orthonormal; the complement comes from a full QR.
    q, _ = np.linalg.qr(sqrt_m[:, None] * rigid, mode="complete")
    complement = q[:, rigid.shape[1] :]
    basis: _FloatArray = complement / sqrt_m[:, None]
    assert basis.shape == (n, n - rigid.shape[1])
    return basis


def transmission_error(coefficients: np.ndarray, phase: float | np.ndarray) -> np.ndarray:
    """``e = 2·Re Σ_p c_p e^{ip·phase}`` per mesh, for coefficients (n_mesh, P+1)."""
    orders = np.arange(coefficients.shape[1])
    waves = np.exp(1j * np.multiply.outer(np.asarray(phase, dtype=float), orders))
    result: np.ndarray = 2.0 * np.real(waves @ coefficients.T)
    return result


def _te_coefficients(system: GearSystem) -> np.ndarray:
    top = max([1, *(h.order for m in system.meshes for h in m.te_harmonics)])
    coefficients = np.zeros((len(system.meshes), top + 1), dtype=complex)
    for row, mesh in enumerate(system.meshes):
        coefficients[row, 1] = mesh.te_amplitude_m * np.exp(1j * math.radians(mesh.te_phase_deg)) / 2j
        for harmonic in mesh.te_harmonics:
            coefficients[row, harmonic.order] = (
                harmonic.amplitude_m * np.exp(1j * math.radians(harmonic.phase_deg)) / 2j
            )
    return coefficients


def _static_load(system: GearSystem) -> _FloatArray:
    load = np.zeros(system.n_dof)
    torques = system.torques_nm()
    for i, gear in enumerate(system.gears):
        load[6 * i + 5] = -torques[gear.name] / gear.base_radius_m
    return load


def _symmetry(
    system: GearSystem, mass_diag: _FloatArray, stiffness: _FloatArray
) -> tuple[np.ndarray, _FloatArray] | None:
    """The 180° turn about the output axis that maps the stage onto itself, if any.

    Each mesh at ψ must have a partner at ψ + 180°; the partners define the gear
    permutation.  The candidate is accepted only if it commutes with M and K.
    """
    if not system.meshes:
        return None
    names = system.gear_names
    index = {name: i for i, name in enumerate(names)}
    gear_map = list(range(len(names)))
    assigned = [False] * len(names)

    def angle_key(psi: float) -> float:
        return psi % 360.0

    for mesh in system.meshes:
        target = angle_key(mesh.psi_deg + 180.0)
        partners = [
            other for other in system.meshes if abs((angle_key(other.psi_deg) - target + 180.0) % 360.0 - 180.0) < 1e-9
        ]
        if len(partners) != 1:
            return None
        partner = partners[0]
        for role in ("driver", "driven"):
            a, b = index[getattr(mesh, role)], index[getattr(partner, role)]
            if assigned[a] and gear_map[a] != b:
                return None
            gear_map[a] = b
            assigned[a] = True
    if any(gear_map[gear_map[i]] != i for i in range(len(names))):
        return None
    # 180° about z: x, y, θx, θy change sign; z and θz do not.
    coordinate_sign = np.array([-1.0, -1.0, 1.0, -1.0, -1.0, 1.0])
    perm = np.array([6 * gear_map[g] + c for g in range(len(names)) for c in range(len(COORDINATES))])
    sign = np.tile(coordinate_sign, len(names))
    # (P K Pᵀ)[i, j] = sign[i] sign[j] K[perm[i], perm[j]]
    mapped = np.outer(sign, sign) * stiffness[np.ix_(perm, perm)]
    if np.abs(mapped - stiffness).max() > 1e-12 * np.abs(stiffness).max():
        return None
    if np.abs(mass_diag[perm] - mass_diag).max() > 1e-12 * mass_diag.max():
        return None
    return perm, sign


def _unsupported_message(system: GearSystem, vector: _FloatArray) -> ModelError:
    dof = int(np.argmax(np.abs(vector)))
    gear_index, coordinate = divmod(dof, 6)
    gear = system.gears[gear_index]
    name = COORDINATES[coordinate]
    field = f"gears[{gear_index}].support_stiffness_n_per_m.{name}"
    return ModelError(
        f"the system is unsupported: gear {gear.name!r} can move freely in direction {name!r} "
        f"(nothing restrains DOF {name}{gear.name}); give {field} a positive value",
        field=field,
        value=getattr(gear.support_stiffness_n_per_m, name),
    )


def _check_elastic_definite(system: GearSystem, assembly: Assembly) -> None:
    """Cholesky of the slightly shifted elastic stiffness; on failure, name the free DOF."""
    basis = assembly.elastic_basis
    reduced = basis.T @ assembly.stiffness_matrix @ basis
    shift = 1e-11 * float(np.abs(np.diag(reduced)).max(initial=0.0))
    try:
        np.linalg.cholesky(reduced - shift * np.eye(reduced.shape[0]))
    except np.linalg.LinAlgError:
        _omega2, shapes = assembly.elastic_modes
        raise _unsupported_message(system, shapes[:, 0]) from None


def assemble(system: GearSystem) -> Assembly:
    """Assemble the model of ``system`` (use ``system.assembly``, which caches it)."""
    mass_diag, support_diag = _gear_arrays(system)
    vectors = _mesh_vectors(system)
    meshes = system.meshes
    mean = np.array([m.mean_stiffness_n_per_m for m in meshes])
    stiffness = np.diag(support_diag) + _sum_of_outer(vectors, mean)
    rigid = _rigid_modes(system, mass_diag)
    basis = _elastic_basis(mass_diag, rigid)
    symmetry = _symmetry(system, mass_diag, stiffness)
    assembly = Assembly(
        dof_names=system.dof_names,
        mass_diag=mass_diag,
        support_diag=support_diag,
        mesh_vectors=vectors,
        mean_stiffness=mean,
        stiffness_amplitude=np.array([m.stiffness_amplitude_n_per_m for m in meshes]),
        stiffness_phase_rad=np.radians([m.stiffness_phase_deg for m in meshes]),
        te_amplitude=np.array([m.te_amplitude_m for m in meshes]),
        te_phase_rad=np.radians([m.te_phase_deg for m in meshes]),
        te_coefficients=_te_coefficients(system),
        static_load=_static_load(system),
        rigid_modes=rigid,
        elastic_basis=basis,
        symmetry_perm=None if symmetry is None else symmetry[0],
        symmetry_sign=None if symmetry is None else symmetry[1],
    )
    _check_elastic_definite(system, assembly)
    return assembly


def check_supported(system: GearSystem) -> None:
    """Raise :class:`ModelError` naming a gear and direction if the system can move freely.

    Called by :class:`GearSystem` at construction; the free rotation of a train
    without torsional supports is allowed (it is handled exactly).
    """
    # Assembling also checks; keep the result so that analyses need not repeat it.
    _ = system.assembly
