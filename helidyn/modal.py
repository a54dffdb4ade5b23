"""Modal analysis of the mean-stiffness system, with mode classification."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConvergenceError

if TYPE_CHECKING:
    from .system import GearSystem

__all__ = ["ModalResult", "modal_analysis"]

#: Frequencies whose relative difference is below this form one degenerate group.
DEGENERACY_RTOL = 1e-7
#: A mode whose mesh strain-energy fraction is below this deforms no mesh.
MESH_FREE_TOL = 1e-10


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Natural frequencies and mass-normalised mode shapes of a gear system.

    Attributes
    ----------
    frequencies_hz : ndarray, shape (n_modes,)
        Ascending; exactly 0 for the free rotation.
    shapes : ndarray, shape (n_dof, n_modes)
        Mass-normalised (``Φᵀ M Φ = I``); column ``i`` is mode ``i``.  Sign
        convention: the largest mass-weighted component is positive.
    dof_names, gear_names, mesh_names : tuple of str
    symmetry : tuple of {"A", "B", None}
        "A": antisymmetric under the stage's 180° turn that swaps the inputs
        (the document's Type A: inputs move the same way in y, output z2 = u2 = 0);
        "B": symmetric (Type B: y2 = wy2 = 0).  ``None`` for every mode when the
        stage has no such symmetry.
    kind : tuple of {"rigid", "bearing", "mesh"}
        "rigid": free rotation (0 Hz); "bearing": no mesh is deformed;
        "mesh": at least one mesh is deformed.
    mesh_energy_fraction : ndarray, shape (n_modes, n_mesh)
        Strain energy in each mesh over the mode's total strain energy.
    kinetic_energy_by_dof : ndarray, shape (n_modes, n_dof)
        Fractions of the mode's kinetic energy (each row sums to 1).
    support_energy_by_dof : ndarray, shape (n_modes, n_dof)
        Fractions of the strain energy stored in each support spring; with
        ``mesh_energy_fraction`` each row sums to 1 (0 for rigid modes).
    """

    frequencies_hz: np.ndarray
    shapes: np.ndarray
    dof_names: tuple[str, ...]
    gear_names: tuple[str, ...]
    mesh_names: tuple[str, ...]
    symmetry: tuple[str | None, ...]
    kind: tuple[str, ...]
    mesh_energy_fraction: np.ndarray
    kinetic_energy_by_dof: np.ndarray
    support_energy_by_dof: np.ndarray

    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.size)

    def _by_gear(self, by_dof: np.ndarray) -> np.ndarray:
        return by_dof.reshape(by_dof.shape[0], len(self.gear_names), 6).sum(axis=2)

    @property
    def kinetic_energy_by_gear(self) -> np.ndarray:
        """Fractions of kinetic energy per gear, shape (n_modes, n_gears)."""
        return self._by_gear(self.kinetic_energy_by_dof)

    @property
    def support_energy_by_gear(self) -> np.ndarray:
        """Fractions of strain energy in each gear's supports, shape (n_modes, n_gears)."""
        return self._by_gear(self.support_energy_by_dof)

    def shape(self, index: int) -> dict[str, float]:
        """Mode ``index`` as a DOF-name → amplitude mapping."""
        return dict(zip(self.dof_names, self.shapes[:, index].tolist(), strict=True))

    def dominant_dofs(self, index: int, count: int = 3) -> list[str]:
        """The DOFs holding most of mode ``index``'s kinetic energy (largest first)."""
        energy = self.kinetic_energy_by_dof[index]
        order = np.argsort(-np.round(energy, 9), kind="stable")[:count]
        return [self.dof_names[i] for i in order if energy[i] > 1e-6]

    def mode_dict(self, index: int) -> dict[str, Any]:
        """One mode in the JSON form used by the CLI and the API."""
        return {
            "index": index,
            "frequency_hz": float(self.frequencies_hz[index]),
            "symmetry": self.symmetry[index],
            "kind": self.kind[index],
            "mesh_energy_fraction": dict(zip(self.mesh_names, self.mesh_energy_fraction[index].tolist(), strict=True)),
            "kinetic_energy_by_gear": dict(
                zip(self.gear_names, self.kinetic_energy_by_gear[index].tolist(), strict=True)
            ),
            "kinetic_energy_by_dof": self.kinetic_energy_by_dof[index].tolist(),
            "support_energy_by_dof": self.support_energy_by_dof[index].tolist(),
            "dominant_dofs": self.dominant_dofs(index),
            "shape": self.shapes[:, index].tolist(),
        }

    def to_dict(self) -> dict[str, Any]:
        """``{"dof_names", "frequencies_hz", "modes": [...]}`` (JSON-ready)."""
        return {
            "dof_names": list(self.dof_names),
            "gear_names": list(self.gear_names),
            "mesh_names": list(self.mesh_names),
            "frequencies_hz": self.frequencies_hz.tolist(),
            "modes": [self.mode_dict(i) for i in range(self.n_modes)],
        }

    def table(self) -> str:
        """A readable mode table (Hz, class, kind, mesh energy, dominant DOFs)."""
        lines = [f"{'mode':>4}  {'f (Hz)':>10}  {'class':>5}  {'kind':<7}  {'mesh energy':>11}  dominant DOFs"]
        for i in range(self.n_modes):
            lines.append(
                f"{i + 1:>4}  {self.frequencies_hz[i]:>10.1f}  {self.symmetry[i] or '-':>5}  {self.kind[i]:<7}  "
                f"{100 * self.mesh_energy_fraction[i].sum():>10.1f}%  {' '.join(self.dominant_dofs(i))}"
            )
        return "\n".join(lines)


def _greedy_basis(factor: np.ndarray, count: int) -> np.ndarray:
    """A reproducible orthonormal basis of the subspace with projector ``factor @ factor.T``.

    Greedy pivoting: the first vector is the projection of the DOF that the
    subspace carries most of, the next one the same within what is left, and
    so on.  For uncoupled local modes this gives one DOF (or one symmetric
    pair) per mode, whatever basis the eigen-solver returned.  Works in the
    mass-weighted space, where the mode shapes are orthonormal.
    """
    vectors = []
    rest = factor
    for _ in range(count):
        pivot = int(np.argmax(np.einsum("nk,nk->n", rest, rest)))
        vector = rest @ rest[pivot]
        vector /= np.linalg.norm(vector)
        vectors.append(vector)
        rest = rest - np.outer(vector, vector @ rest)
    return np.stack(vectors, axis=1)


def _fix_signs(shapes: np.ndarray, mass_diag: np.ndarray) -> np.ndarray:
    weighted = np.abs(np.sqrt(mass_diag)[:, None] * shapes)
    # First DOF within round-off of the largest: stable when several tie.
    leading = np.argmax(weighted >= weighted.max(axis=0) * (1 - 1e-9), axis=0)
    signs = np.sign(shapes[leading, np.arange(shapes.shape[1])])
    signs[signs == 0] = 1.0
    return shapes * signs


def _degenerate_groups(omega: np.ndarray) -> list[np.ndarray]:
    """Index groups (of two or more) of equal frequencies, within DEGENERACY_RTOL."""
    scale = max(float(omega.max(initial=0.0)), 1.0)
    gaps = np.diff(omega) > DEGENERACY_RTOL * np.maximum(omega[1:], 1e-6 * scale)
    bounds = [0, *(np.flatnonzero(gaps) + 1).tolist(), omega.size]
    return [np.arange(a, b) for a, b in itertools.pairwise(bounds) if b - a > 1]


def modal_analysis(system: GearSystem) -> ModalResult:
    """Natural frequencies and mode shapes of the mean-stiffness system.

    Parameters
    ----------
    system : GearSystem

    Returns
    -------
    ModalResult
        Frequencies ascending (the free rotation first, at exactly 0 Hz),
        mass-normalised shapes, symmetry class, kind and energy fractions.
        Inside a group of equal frequencies the basis is symmetry-adapted
        and made reproducible.

    Examples
    --------
    >>> import helidyn
    >>> modes = helidyn.modal_analysis(helidyn.reference_stage())
    >>> modes.frequencies_hz[:4].round(1).tolist()
    [0.0, 612.1, 891.5, 1019.9]
    >>> modes.symmetry[1], modes.kind[1]
    ('A', 'mesh')
    """
    assembly = system.assembly
    mass = assembly.mass_diag
    omega2, elastic = assembly.elastic_modes
    n_rigid = assembly.rigid_modes.shape[1]
    omega = np.concatenate([np.zeros(n_rigid), np.sqrt(omega2)])
    shapes = np.concatenate([assembly.rigid_modes, elastic], axis=1)

    has_symmetry = assembly.symmetry_perm is not None
    sqrt_m = np.sqrt(mass)
    weighted = sqrt_m[:, None] * shapes  # orthonormal columns
    for group in _degenerate_groups(omega):
        block = weighted[:, group]
        if has_symmetry:
            # P maps equal masses onto each other, so it acts unchanged on weighted shapes.
            # Inside the group, (I ± C)/2 with C = Wᵀ P W project onto the P-even / P-odd modes.
            c = block.T @ assembly.apply_symmetry(block)
            eye = np.eye(group.size)
            parts = []
            for sign in (-1.0, 1.0):  # odd (Type A) first, then even (Type B)
                projector = 0.5 * (eye + sign * c)
                count = round(float(np.trace(projector)))
                if count:
                    parts.append(_greedy_basis(block @ projector, count))
            block = np.concatenate(parts, axis=1)
        else:
            block = _greedy_basis(block, group.size)
        weighted[:, group] = block
    shapes = _fix_signs(weighted / sqrt_m[:, None], mass)
    parity = np.zeros(shapes.shape[1])
    if has_symmetry:
        parity = np.einsum("ij,ij->j", weighted, assembly.apply_symmetry(weighted))
        if np.any(np.abs(np.abs(parity) - 1.0) > 1e-6):
            raise ConvergenceError("symmetry adaptation failed: a mode is neither symmetric nor antisymmetric")

    # Energies: for mass-normalised shapes the strain energy is ω² (×½).
    safe_omega2 = np.where(omega > 0, omega**2, 1.0)
    deflection = assembly.mesh_vectors @ shapes  # (n_mesh, n_modes)
    mesh_energy = (assembly.mean_stiffness[:, None] * deflection**2 / safe_omega2).T
    support_energy = (assembly.support_diag[:, None] * shapes**2 / safe_omega2).T
    rigid = omega == 0
    mesh_energy[rigid] = 0.0
    support_energy[rigid] = 0.0
    kinetic = (mass[:, None] * shapes**2).T

    mesh_total = mesh_energy.sum(axis=1)
    kinds = tuple(
        "rigid" if rigid[i] else ("mesh" if mesh_total[i] > MESH_FREE_TOL else "bearing") for i in range(omega.size)
    )
    symmetry = tuple(("A" if p < 0 else "B") if has_symmetry else None for p in parity)
    return ModalResult(
        frequencies_hz=omega / (2 * math.pi),
        shapes=shapes,
        dof_names=system.dof_names,
        gear_names=system.gear_names,
        mesh_names=system.mesh_names,
        symmetry=symmetry,
        kind=kinds,
        mesh_energy_fraction=mesh_energy,
        kinetic_energy_by_dof=kinetic,
        support_energy_by_dof=support_energy,
    )
