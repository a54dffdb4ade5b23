"""Parametric (Floquet) stability of the linear time-periodic gear stage.

The homogeneous equations in the elastic modal coordinates of the mean
stiffness, with time measured in mesh-cycle phase τ = ω·t, are

    q'' + (2ζ ωn/ω) q' + (ωn/ω)² q + (1/ω²) Uᵀ diag(Δk(τ)) U q = 0,
    Δk_m(τ) = ka_m sin(τ + φk_m),  U = V Φ.

The monodromy matrix (state transition over one mesh period) is built by Strang
splitting: the modal part (uncoupled damped oscillators) is propagated exactly,
and the stiffness variation, which only turns displacements into velocity
changes, is a nilpotent kick ``I + h·B`` applied at mid-step.  The spectral
radius ρ of the monodromy matrix decides: ρ > 1 is parametrically unstable.
Modes that no mesh deforms are not coupled by k(t); their multipliers have
modulus exp(−ζ ωn T) and are included.

Everything is vectorised over the (frequency × ka/km) grid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ModelError
from .response import as_frequencies

if TYPE_CHECKING:
    from .system import GearSystem

__all__ = ["StabilityMap", "Tongue", "floquet_stability", "monodromy_spectral_radius"]

#: Above this spectral radius a grid point counts as unstable (round-off margin).
UNSTABLE_ABOVE = 1.0 + 1e-9


def _oscillator_propagator(omega_hat: np.ndarray, zeta: float, h: float) -> tuple[np.ndarray, ...]:
    """Exact (q, v) propagator over phase step ``h`` of q'' + 2ζŵ q' + ŵ² q = 0, elementwise.

    Returns the 2×2 entries (a, b, c, d): q ← a q + b v, v ← c q + d v.
    """
    damped = omega_hat * math.sqrt(1.0 - zeta**2)
    decay = np.exp(-zeta * omega_hat * h)
    cos, sin = np.cos(damped * h), np.sin(damped * h)
    ratio = zeta * omega_hat / damped
    a = decay * (cos + ratio * sin)
    b = decay * sin / damped
    c = -decay * omega_hat**2 * sin / damped
    d = decay * (cos - ratio * sin)
    return a, b, c, d


def monodromy_spectral_radius(
    omega2: np.ndarray,
    zeta: float,
    participation: np.ndarray,
    stiffness_amplitude: np.ndarray,
    stiffness_phase_rad: np.ndarray,
    omega: np.ndarray,
    steps_per_period: int = 64,
) -> np.ndarray:
    """Spectral radius of the monodromy matrix, for modal data and mesh circular frequencies.

    Parameters
    ----------
    omega2 : ndarray, shape (r,)
        Squared natural circular frequencies of the modes (all > 0).
    zeta : float
        Modal damping ratio, 0 <= ζ < 1.
    participation : ndarray, shape (n_mesh, r)
        U = V Φ, the mesh deflection of each mass-normalised mode.
    stiffness_amplitude : ndarray, shape (n_mesh, n_cases)
        ka of each mesh for each case (e.g. one column per ka/km ratio).
    stiffness_phase_rad : ndarray, shape (n_mesh,)
        φk of each mesh.
    omega : ndarray, shape (n_f,)
        Mesh circular frequencies ω = 2π f_mesh.
    steps_per_period : int
        Strang steps per mesh period (second order; 64 gives about 1e-4 on ρ).

    Returns
    -------
    ndarray, shape (n_cases, n_f)

    Examples
    --------
    The damped Mathieu equation x'' + 2ζx' + (1 + ε sin ωt) x = 0 inside its first tongue (ω ≈ 2):

    >>> import numpy as np
    >>> rho = monodromy_spectral_radius(np.array([1.0]), 0.0, np.array([[1.0]]),
    ...                                 np.array([[0.2]]), np.array([0.0]), np.array([2.0, 3.0]))
    >>> bool(rho[0, 0] > 1.0), bool(abs(rho[0, 1] - 1.0) < 1e-6)
    (True, True)
    """
    omega2 = np.asarray(omega2, dtype=float)
    u = np.asarray(participation, dtype=float)
    ka = np.asarray(stiffness_amplitude, dtype=float)
    omega = np.asarray(omega, dtype=float)
    r = omega2.size
    n_cases, n_f = ka.shape[1], omega.size
    h = 2.0 * math.pi / steps_per_period
    omega_hat = np.sqrt(omega2)[:, None] / omega[None, :]  # (r, n_f)
    half = _oscillator_propagator(omega_hat, zeta, 0.5 * h)
    full = _oscillator_propagator(omega_hat, zeta, h)

    # State matrix: rows (q, v) per mode, columns the 2r unit initial states; grid axes last.
    q = np.zeros((r, 2 * r, n_f, n_cases))
    v = np.zeros((r, 2 * r, n_f, n_cases))
    idx = np.arange(r)
    q[idx, idx] = 1.0
    v[idx, r + idx] = 1.0

    def propagate(entries: tuple[np.ndarray, ...], q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b, c, d = (e[:, None, :, None] for e in entries)
        return a * q + b * v, c * q + d * v

    # The kick's scale per case and frequency: h / ω², times ka per mesh and case.
    scale = h / omega**2  # (n_f,)
    q, v = propagate(half, q, v)
    for step in range(steps_per_period):
        tau = (step + 0.5) * h
        variation = ka * np.sin(tau + stiffness_phase_rad)[:, None]  # (n_mesh, n_cases)
        deflection = (u @ q.reshape(r, -1)).reshape(u.shape[0], 2 * r, n_f, n_cases)
        deflection *= variation[:, None, None, :] * scale[None, None, :, None]
        v -= (u.T @ deflection.reshape(u.shape[0], -1)).reshape(r, 2 * r, n_f, n_cases)
        q, v = propagate(full if step < steps_per_period - 1 else half, q, v)
    monodromy = np.concatenate([q, v], axis=0)  # (2r, 2r, n_f, n_cases)
    matrices = np.moveaxis(monodromy, (0, 1), (-2, -1)).reshape(-1, 2 * r, 2 * r)
    rho = np.abs(np.linalg.eigvals(matrices)).max(axis=-1).reshape(n_f, n_cases)
    result: np.ndarray = rho.T
    return result


@dataclass(frozen=True)
class Tongue:
    """A connected unstable frequency interval at one ka/km, with its likely origin."""

    ka_over_km: float
    f_low_hz: float
    f_high_hz: float
    max_spectral_radius: float
    origin: str
    origin_frequency_hz: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class StabilityMap:
    """Spectral radius of the monodromy matrix over a (ka/km × mesh frequency) grid.

    Attributes
    ----------
    frequency_hz : ndarray, shape (n_f,)
    ka_over_km : ndarray, shape (n_r,)
    spectral_radius : ndarray, shape (n_r, n_f)
        > 1: parametrically unstable.
    candidates : list of (label, frequency_hz)
        Where tongues can open: 2·fn/k and (fi + fj)/k over mesh-deforming modes.
    """

    frequency_hz: np.ndarray
    ka_over_km: np.ndarray
    spectral_radius: np.ndarray
    candidates: tuple[tuple[str, float], ...]

    @property
    def unstable(self) -> np.ndarray:
        """Boolean grid, True where ρ > 1."""
        result: np.ndarray = self.spectral_radius > UNSTABLE_ABOVE
        return result

    def tongues(self) -> list[Tongue]:
        """Unstable intervals per ka/km row, each labelled by the nearest candidate origin."""
        out = []
        f = self.frequency_hz
        for row, ratio in enumerate(self.ka_over_km):
            flags = self.unstable[row]
            start = None
            for i in range(f.size + 1):
                inside = i < f.size and flags[i]
                if inside and start is None:
                    start = i
                elif not inside and start is not None:
                    lo, hi = f[start], f[i - 1]
                    centre = 0.5 * (lo + hi)
                    label, where = (
                        min(self.candidates, key=lambda c: abs(c[1] - centre)) if self.candidates else ("?", math.nan)
                    )
                    peak = float(self.spectral_radius[row, start:i].max())
                    out.append(Tongue(float(ratio), float(lo), float(hi), peak, label, float(where)))
                    start = None
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "frequency_hz": self.frequency_hz.tolist(),
            "ka_over_km": self.ka_over_km.tolist(),
            "spectral_radius": self.spectral_radius.tolist(),
            "tongues": [t.to_dict() for t in self.tongues()],
            "candidates": [{"origin": label, "frequency_hz": freq} for label, freq in self.candidates],
        }


def _candidates(system: GearSystem, max_order: int = 3) -> tuple[tuple[str, float], ...]:
    from .modal import modal_analysis

    modes = modal_analysis(system)
    active = [i for i, kind in enumerate(modes.kind) if kind == "mesh"]
    out: list[tuple[str, float]] = []
    for a, i in enumerate(active):
        for j in active[a:]:
            if modes.symmetry[i] != modes.symmetry[j]:
                continue  # in-phase meshes couple modes of one class only
            total = modes.frequencies_hz[i] + modes.frequencies_hz[j]
            for order in range(1, max_order + 1):
                name = f"2·f{i + 1}" if i == j else f"f{i + 1}+f{j + 1}"
                out.append((name if order == 1 else f"({name})/{order}", float(total / order)))
    return tuple(out)


def _symmetric_excitation(system: GearSystem) -> bool:
    """Whether the 180° symmetry also maps each mesh's stiffness variation onto its partner's."""
    assembly = system.assembly
    if assembly.symmetry_perm is None:
        return False
    vectors = assembly.mesh_vectors
    mapped = assembly.apply_symmetry(vectors.T).T  # row m: P V_m
    for m, row in enumerate(mapped):
        partners = [j for j in range(len(vectors)) if np.allclose(row, vectors[j], atol=1e-12)]
        if len(partners) != 1:
            return False
        j = partners[0]
        same_phase = math.isclose(
            math.remainder(assembly.stiffness_phase_rad[m] - assembly.stiffness_phase_rad[j], 2 * math.pi),
            0.0,
            abs_tol=1e-12,
        )
        if not same_phase or assembly.mean_stiffness[m] != assembly.mean_stiffness[j]:
            return False
    return True


def _mode_groups(system: GearSystem) -> list[tuple[np.ndarray, np.ndarray]]:
    """(ω², U) of groups of elastic modes that the stiffness variation does not couple.

    With the 180° symmetry and symmetric meshes the P-odd (A) and P-even (B)
    modes decouple exactly, which halves the monodromy matrices.
    """
    assembly = system.assembly
    if _symmetric_excitation(system):
        from .modal import modal_analysis

        modes = modal_analysis(system)
        elastic = np.array([kind != "rigid" for kind in modes.kind])
        omega2 = (2 * math.pi * modes.frequencies_hz) ** 2
        groups = []
        for cls in ("A", "B"):
            members = elastic & (np.array(modes.symmetry) == cls)
            if members.any():
                groups.append((omega2[members], assembly.mesh_vectors @ modes.shapes[:, members]))
        return groups
    omega2, shapes = assembly.elastic_modes
    return [(omega2, assembly.mesh_vectors @ shapes)]


def floquet_stability(
    system: GearSystem,
    frequencies_hz: float | Sequence[float] | np.ndarray,
    ka_ratios: float | Sequence[float] | np.ndarray,
    steps_per_period: int = 32,
) -> StabilityMap:
    """Parametric stability map: spectral radius of the monodromy matrix over one mesh period.

    Parameters
    ----------
    system : GearSystem
        Its stiffness amplitudes are replaced: ``ka = ratio × km`` on every mesh
        (the meshes' stiffness phases are kept).
    frequencies_hz : array_like
        Mesh frequencies (positive).
    ka_ratios : array_like
        Values of ka/km in [0, 1].
    steps_per_period : int
        Least number of Strang steps per period (16..4096; default 32, about 1e-3 on ρ up to
        ka/km = 0.5).  Low mesh frequencies get more, so that no mode turns by more than a radian
        per step, and rows of ka/km above 0.5 (0.7) twice (four times) as many.

    Returns
    -------
    StabilityMap

    Examples
    --------
    >>> import helidyn
    >>> stage = helidyn.reference_stage()
    >>> stable = helidyn.floquet_stability(stage, [600.0, 1782.0, 5300.0], [0.025])
    >>> bool(stable.spectral_radius.max() < 1.0)
    True
    """
    f_hz = as_frequencies(frequencies_hz)
    try:
        ratios = np.atleast_1d(np.asarray(ka_ratios, dtype=float))
    except (TypeError, ValueError):
        raise ModelError(f"ka_ratios must be numbers, got {ka_ratios!r}", field="ka_ratios", value=ka_ratios) from None
    if ratios.ndim != 1 or ratios.size == 0 or not np.all(np.isfinite(ratios)) or np.any((ratios < 0) | (ratios > 1)):
        raise ModelError(
            f"ka_ratios must be a list of numbers in [0, 1], got {ka_ratios!r}", field="ka_ratios", value=None
        )
    if (
        isinstance(steps_per_period, bool)
        or not isinstance(steps_per_period, int)
        or not 16 <= steps_per_period <= 4096
    ):
        raise ModelError(
            f"steps_per_period must be an integer from 16 to 4096, got {steps_per_period!r}",
            field="steps_per_period",
            value=steps_per_period,
        )
    assembly = system.assembly
    if assembly.elastic_basis.shape[1] == 0:
        raise ModelError("the system has no elastic modes", field="system", value=None)
    omega = 2 * math.pi * f_hz
    zeta = system.damping_ratio
    ka = assembly.mean_stiffness[:, None] * ratios[None, :]
    rho = np.zeros((ratios.size, f_hz.size))
    for omega2, participation in _mode_groups(system):
        active = assembly.mesh_active(omega2, participation)
        if active.any():
            # Split methods resonate when a mode turns by more than about a radian per step:
            # each frequency gets at least 2π·(ωn_max/ω) steps, in power-of-two bins.
            needed = 2 * math.pi * math.sqrt(float(omega2[active].max())) / omega
            counts = np.maximum(steps_per_period, 2 ** np.ceil(np.log2(np.maximum(needed, 1.0)))).astype(int)
            # The splitting error grows with the kick, ka²: rows of large ka/km get more steps
            # (against the exact monodromy: about 6e-4 on ρ at ka/km = 0.7, 3e-3 at 0.9 this way).
            multiples = np.where(ratios > 0.7, 4, np.where(ratios > 0.5, 2, 1))
            for multiple in np.unique(multiples):
                rows = multiples == multiple
                for count in np.unique(counts):
                    columns = counts == count
                    group = monodromy_spectral_radius(
                        omega2[active],
                        zeta,
                        participation[:, active],
                        ka[:, rows],
                        assembly.stiffness_phase_rad,
                        omega[columns],
                        int(count * multiple),
                    )
                    rho[np.ix_(rows, columns)] = np.maximum(rho[np.ix_(rows, columns)], group)
        if (~active).any():
            # Mesh-free modes: multipliers of modulus exp(-ζ ωn T).
            passive = np.exp(-zeta * np.sqrt(omega2[~active]).min() * 2 * math.pi / omega)
            rho = np.maximum(rho, passive[None, :])
    return StabilityMap(frequency_hz=f_hz, ka_over_km=ratios, spectral_radius=rho, candidates=_candidates(system))
