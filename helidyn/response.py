"""Static and periodic steady-state response.

The forced response is the periodic steady state of the linear time-periodic
system

    M Ẍ + C Ẋ + (Kb + Σ k_m(t) V_m V_mᵀ) X = F0 + Σ k_m(t) e_m(t) V_m

by harmonic balance (Hill's method).  Three facts make it fast and exact:

* in the elastic modal coordinates of the mean stiffness (the free rotation is
  excluded exactly: no mesh, load or damping acts on it) everything but the
  stiffness variation is diagonal;
* the variation ``ka·sin(ωt+φk)`` couples harmonic h only to h ± 1, through the
  mesh deflections ``y_m = V_mᵀ X``: the unknowns reduce to ``n_mesh`` numbers
  per harmonic, solved by a block-tridiagonal sweep;
* the solution is real, so harmonics ``h < 0`` are the conjugates of ``h > 0``.

Harmonic coefficients use the two-sided convention
``x(t) = c_0 + 2·Re Σ_{h≥1} c_h·exp(i·h·ω·t)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConvergenceError, ModelError

if TYPE_CHECKING:
    from .assembly import Assembly
    from .system import GearSystem

__all__ = [
    "DEFAULT_OUTPUTS",
    "ForcedResponse",
    "StaticResponse",
    "TimeHistory",
    "default_outputs",
    "forced_response",
    "linear_frequencies",
    "static_response",
]

#: Harmonic counts tried in turn until the estimated truncation error is below tolerance.
HARMONIC_LADDER = (6, 8, 11, 14, 18, 23, 28, 32)
#: The most harmonics a response may use.
MAX_HARMONICS = 32

ProgressCallback = Callable[[int, int], None]


# --------------------------------------------------------------------------- inputs
def as_frequencies(frequencies_hz: float | Sequence[float] | np.ndarray, name: str = "frequencies_hz") -> np.ndarray:
    """Validate mesh frequencies: a non-empty 1-D list of positive finite numbers up to 1e9 Hz.

    The upper bound is far above any gear mesh and keeps (h·ω)² finite in the harmonic balance.
    """
    try:
        values = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers, got {frequencies_hz!r}", field=name, value=frequencies_hz) from None
    if values.ndim != 1 or values.size == 0:
        raise ModelError(f"{name} must be a non-empty list of numbers", field=name, value=frequencies_hz)
    bad = ~np.isfinite(values) | (values <= 0)
    if bad.any():
        first = values[np.argmax(bad)]
        raise ModelError(f"{name} must be positive and finite, got {first!r}", field=name, value=float(first))
    if values.max() > MAX_FREQUENCY_HZ:
        largest = float(values.max())
        raise ModelError(f"{name} must be at most {MAX_FREQUENCY_HZ:g} Hz, got {largest:g}", field=name, value=largest)
    return values


#: The largest mesh frequency accepted (Hz).
MAX_FREQUENCY_HZ = 1e9


#: Outputs shown by default: the output gear's axial, torsional, transverse and tilt DOFs.
DEFAULT_OUTPUTS = ("z2", "u2", "y2", "wy2")


def default_outputs(system: GearSystem) -> tuple[str, ...]:
    """:data:`DEFAULT_OUTPUTS` when the system has them, else the first gear's six DOFs."""
    if all(name in system.dof_names for name in DEFAULT_OUTPUTS):
        return DEFAULT_OUTPUTS
    return system.dof_names[:6]


def linear_frequencies(f_min_hz: float, f_max_hz: float, n_points: int) -> np.ndarray:
    """``n_points`` evenly spaced mesh frequencies from ``f_min_hz`` to ``f_max_hz``, validated."""
    for name, value in (("f_min_hz", f_min_hz), ("f_max_hz", f_max_hz)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ModelError(f"{name} must be a positive finite number, got {value!r}", field=name, value=value)
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 1:
        raise ModelError(f"n_points must be a positive integer, got {n_points!r}", field="n_points", value=n_points)
    if n_points > 1 and not f_max_hz > f_min_hz:
        raise ModelError(
            f"f_max_hz must exceed f_min_hz ({f_min_hz!r}), got {f_max_hz!r}", field="f_max_hz", value=f_max_hz
        )
    return np.linspace(float(f_min_hz), float(f_max_hz), int(n_points))


def dof_indices(system: GearSystem, outputs: Sequence[str] | None) -> list[int]:
    """Indices of the named DOFs (all DOFs when ``outputs`` is None)."""
    if outputs is None:
        return list(range(system.n_dof))
    return [system.dof_index(name) for name in outputs]


# --------------------------------------------------------------------------- static
@dataclass(frozen=True, eq=False)
class StaticResponse:
    """Static deflection under the torques and the mean mesh stiffness.

    Attributes
    ----------
    displacement_m : ndarray, shape (n_dof,)
        With no free-rotation component.
    mesh_deflection_m : ndarray, shape (n_mesh,)
        δ0 = Vᵀ X0 (positive: compression).
    mesh_force_n : ndarray, shape (n_mesh,)
        km·δ0 along the line of action.
    torques_nm : dict
        Torque on every gear (outputs from the balance).
    """

    dof_names: tuple[str, ...]
    mesh_names: tuple[str, ...]
    displacement_m: np.ndarray
    mesh_deflection_m: np.ndarray
    mesh_force_n: np.ndarray
    torques_nm: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "dof_names": list(self.dof_names),
            "mesh_names": list(self.mesh_names),
            "displacement_m": dict(zip(self.dof_names, self.displacement_m.tolist(), strict=True)),
            "mesh_deflection_m": dict(zip(self.mesh_names, self.mesh_deflection_m.tolist(), strict=True)),
            "mesh_force_n": dict(zip(self.mesh_names, self.mesh_force_n.tolist(), strict=True)),
            "torques_nm": dict(self.torques_nm),
        }


def _static_displacement(assembly: Assembly) -> np.ndarray:
    omega2, shapes = assembly.elastic_modes
    result: np.ndarray = shapes @ ((shapes.T @ assembly.static_load) / omega2)
    return result


def static_response(system: GearSystem) -> StaticResponse:
    """Static mesh deflections and forces, and the static DOF displacements.

    Examples
    --------
    >>> import helidyn
    >>> static = helidyn.static_response(helidyn.reference_stage())
    >>> (static.mesh_deflection_m * 1e6).round(2).tolist()  # µm, compression
    [86.99, 86.99]
    """
    assembly = system.assembly
    displacement = _static_displacement(assembly)
    deflection = assembly.mesh_vectors @ displacement
    return StaticResponse(
        dof_names=system.dof_names,
        mesh_names=system.mesh_names,
        displacement_m=displacement,
        mesh_deflection_m=deflection,
        mesh_force_n=assembly.mean_stiffness * deflection,
        torques_nm=system.torques_nm(),
    )


# --------------------------------------------------------------------------- time history
@dataclass(frozen=True, eq=False)
class TimeHistory:
    """Sampled response: DOF displacements, mesh deflections and mesh forces.

    Attributes
    ----------
    t_s : ndarray, shape (n_t,)
    displacement_m : ndarray, shape (n_t, n_dof)
    mesh_deflection_m : ndarray, shape (n_t, n_mesh)
        δ = Vᵀ X − e(t), the dynamic transmission error.
    mesh_force_n : ndarray, shape (n_t, n_mesh)
        k(t)·δ (positive: compression).
    f_mesh_hz : float
    velocity_m_per_s : ndarray or None
        Present for time-integrated histories.
    method : str
        ``"harmonic-balance"``, ``"shooting"`` or ``"transient"``.
    """

    t_s: np.ndarray
    dof_names: tuple[str, ...]
    mesh_names: tuple[str, ...]
    displacement_m: np.ndarray
    mesh_deflection_m: np.ndarray
    mesh_force_n: np.ndarray
    f_mesh_hz: float
    method: str
    velocity_m_per_s: np.ndarray | None = None

    def series(self, name: str) -> np.ndarray:
        """Displacement of one DOF over time."""
        return np.asarray(self.displacement_m[:, self._dof(name)])

    def _dof(self, name: str) -> int:
        try:
            return self.dof_names.index(name)
        except ValueError:
            raise ModelError(
                f"unknown DOF {name!r}; DOF names are {', '.join(self.dof_names)}", field="outputs", value=name
            ) from None

    def rms(self, name: str) -> float:
        """RMS of a DOF with its mean removed (the record should span whole periods)."""
        x = self.series(name)
        return float(np.sqrt(np.mean((x - x.mean()) ** 2)))

    def to_dict(self, outputs: Sequence[str] | None = None) -> dict[str, Any]:
        names = list(self.dof_names) if outputs is None else list(outputs)
        return {
            "f_mesh_hz": self.f_mesh_hz,
            "method": self.method,
            "t_s": self.t_s.tolist(),
            "displacement_m": {name: self.series(name).tolist() for name in names},
            "mesh_deflection_m": {m: self.mesh_deflection_m[:, i].tolist() for i, m in enumerate(self.mesh_names)},
            "mesh_force_n": {m: self.mesh_force_n[:, i].tolist() for i, m in enumerate(self.mesh_names)},
        }


# --------------------------------------------------------------------------- harmonic balance
@dataclass(frozen=True)
class _Problem:
    """What every harmonic-balance solve of one system needs, precomputed once.

    Only the mesh-active elastic modes take part in the harmonic balance: a mode
    that no mesh deforms is neither forced dynamically nor coupled by k(t), so
    it only contributes its static deflection (``static_passive``).
    """

    omega2: np.ndarray  # (r,) mesh-active elastic modes
    damping: np.ndarray  # (r,) 2ζω
    shapes_t: np.ndarray  # (r, n) their shapes, transposed
    participation: np.ndarray  # (n_mesh, r): U = V Φ
    static_modal: np.ndarray  # (r,) Φᵀ F0
    static_passive: np.ndarray  # (n,) static deflection carried by mesh-free modes
    stiffness_plus: np.ndarray  # (n_mesh,) complex: coefficient of e^{+iωt} in ka·sin(ωt+φk)
    mean_stiffness: np.ndarray  # (n_mesh,)
    te_coefficients: np.ndarray  # (n_mesh, P+1) complex: coefficients of e^{+ipωt} in e(t)
    excitation: np.ndarray  # (P+2, n_mesh) complex: harmonics 0..P+1 of k(t)·e(t)

    @classmethod
    def build(cls, system: GearSystem) -> _Problem:
        assembly = system.assembly
        omega2, shapes = assembly.elastic_modes
        participation = assembly.mesh_vectors @ shapes
        active = assembly.mesh_active(omega2, participation)
        passive = ~active
        s_plus = assembly.stiffness_amplitude * np.exp(1j * assembly.stiffness_phase_rad) / 2j
        te = assembly.te_coefficients  # (n_mesh, P+1)
        km = assembly.mean_stiffness
        # (km + S+ e^{iωt} + S- e^{-iωt}) Σ_p (E_p e^{ipωt} + conj(E_p) e^{-ipωt}), S- = conj(S+):
        # harmonic h gets km E_h + S+ E_{h-1} + S- E_{h+1}, with E_{-p} = conj(E_p).
        top = te.shape[1] - 1
        two_sided = np.zeros((te.shape[0], 2 * top + 3), dtype=complex)  # p = -(top+1)..top+1
        centre = top + 1
        two_sided[:, centre : centre + top + 1] = te
        two_sided[:, centre - top : centre] = np.conj(te[:, :0:-1])
        excitation = np.array(
            [
                km * two_sided[:, centre + h]
                + s_plus * two_sided[:, centre + h - 1]
                + np.conj(s_plus) * (two_sided[:, centre + h + 1] if h + 1 <= top + 1 else 0.0)
                for h in range(top + 2)
            ]
        )
        modal_load = shapes.T @ assembly.static_load
        return cls(
            omega2=omega2[active],
            damping=2 * system.damping_ratio * np.sqrt(omega2[active]),
            shapes_t=np.ascontiguousarray(shapes[:, active].T),
            participation=participation[:, active],
            static_modal=modal_load[active],
            static_passive=shapes[:, passive] @ (modal_load[passive] / omega2[passive]),
            stiffness_plus=s_plus,
            mean_stiffness=km,
            te_coefficients=te,
            excitation=excitation,
        )

    def to_dofs(self, modal: np.ndarray) -> np.ndarray:
        """DOF coefficients from modal ones: (r, ...) -> (n, ...), one BLAS call."""
        flat = self.shapes_t.T @ modal.reshape(modal.shape[0], -1)
        return flat.reshape(self.shapes_t.shape[1], *modal.shape[1:])


# The solver keeps the frequency axis last: the per-harmonic work is on tiny
# n_mesh × n_mesh blocks, and numpy is fast on them only when each block entry
# is a contiguous vector over frequencies.


def _bmm(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Batched product of tiny matrices, (i, j, f) × (j, k, f) -> (i, k, f)."""
    result: np.ndarray = (left[:, :, None, :] * right[None, :, :, :]).sum(axis=1)
    return result


def _solve_small(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched solve of tiny systems, (n, n, f) and (n, k, f); closed form up to 2×2."""
    n = matrix.shape[0]
    if n == 1:
        return rhs / matrix
    if n == 2:
        a, b, c, d = matrix[0, 0], matrix[0, 1], matrix[1, 0], matrix[1, 1]
        inv_det = 1.0 / (a * d - b * c)
        out = np.empty_like(rhs)
        np.multiply(d * rhs[0] - b * rhs[1], inv_det, out=out[0])
        np.multiply(a * rhs[1] - c * rhs[0], inv_det, out=out[1])
        return out
    moved = np.linalg.solve(np.moveaxis(matrix, -1, 0), np.moveaxis(rhs, -1, 0))
    return np.moveaxis(moved, 0, -1)


@dataclass(frozen=True, eq=False)
class _Harmonics:
    modal: np.ndarray  # (r, H+1, n_f) mesh-active modal coordinates, harmonics 0..H
    deflection: np.ndarray  # (n_mesh, H+1, n_f): y = Vᵀ X (without e)
    # Estimated truncation error in modal coordinates: the change of harmonic H and
    # the first neglected harmonic H+1, each (r, n_f).
    error_top: np.ndarray
    error_next: np.ndarray


def _solve(problem: _Problem, omega: np.ndarray, n_harmonics: int) -> _Harmonics:
    """Harmonic balance at circular mesh frequencies ``omega`` with harmonics 0..H."""
    n_f = omega.size
    u = problem.participation
    n_mesh, r = u.shape
    n_h = n_harmonics + 1
    h_omega = np.arange(n_h)[:, None] * omega[None, :]  # (H+1, n_f)
    # Modal dynamic stiffness, diagonal: ω_r² − (hω)² + i·2ζω_r·hω.
    # Its inverse in real arithmetic (complex division is several times slower).
    d_real = problem.omega2[:, None, None] - h_omega**2
    d_imag = problem.damping[:, None, None] * h_omega
    scale = 1.0 / (d_real * d_real + d_imag * d_imag)
    inv_d = np.empty((r, n_h, n_f), dtype=complex)
    np.multiply(d_real, scale, out=inv_d.real)
    np.multiply(d_imag, -scale, out=inv_d.imag)
    # Mesh receptance G_h = U diag(1/d_h) Uᵀ and the modal forcing f_h (harmonics 0..2 only).
    pair_products = (u[:, None, :] * u[None, :, :]).reshape(n_mesh * n_mesh, r)
    g_matrix = (pair_products @ inv_d.reshape(r, -1)).reshape(n_mesh, n_mesh, n_h, n_f)
    n_forced = min(problem.excitation.shape[0], n_h)
    forcing = np.zeros((r, n_h), dtype=complex)
    forcing[:, :n_forced] = (problem.excitation[:n_forced] @ u).T
    forcing[:, 0] += problem.static_modal
    g_rhs = np.zeros((n_mesh, n_h, n_f), dtype=complex)
    g_rhs[:, :n_forced] = (u @ (inv_d[:, :n_forced] * forcing[:, :n_forced, None]).reshape(r, -1)).reshape(
        n_mesh, n_forced, n_f
    )

    s_plus = problem.stiffness_plus[None, :, None]  # couples y_{h-1} into harmonic h
    s_minus = np.conj(s_plus)  # couples y_{h+1} into harmonic h
    eye = np.eye(n_mesh)[:, :, None]
    # Backward sweep: y_h = a_h + B_h y_{h-1} for h = H..1.
    a = np.zeros((n_mesh, n_h, n_f), dtype=complex)
    b = np.zeros((n_mesh, n_mesh, n_h, n_f), dtype=complex)
    a_next = np.zeros((n_mesh, 1, n_f), dtype=complex)
    b_next = np.zeros((n_mesh, n_mesh, n_f), dtype=complex)
    rhs = np.empty((n_mesh, n_mesh + 1, n_f), dtype=complex)
    for k in range(n_harmonics, 0, -1):
        g_k = g_matrix[:, :, k]
        g_sm = g_k * s_minus
        rhs[:, :1] = g_rhs[:, k, None] - _bmm(g_sm, a_next)
        rhs[:, 1:] = g_k * (-s_plus)
        sol = _solve_small(eye + _bmm(g_sm, b_next), rhs)
        a_next, b_next = sol[:, :1], sol[:, 1:]
        a[:, k], b[:, :, k] = a_next[:, 0], b_next
    # Harmonic 0 is real: y0 + 2 G0 Re(S- y1) = g0 with y1 = a1 + B1 y0.
    g0 = g_matrix[:, :, 0].real
    if n_harmonics >= 1:
        # S- multiplies y1 from the left: it scales the rows of B1 and the entries of a1.
        sm_rows = np.conj(problem.stiffness_plus)[:, None]
        w0 = eye + 2 * _bmm(g0, (sm_rows[:, :, None] * b[:, :, 1]).real)
        rhs0 = g_rhs[:, 0].real - 2 * _bmm(g0, (sm_rows * a[:, 1]).real[:, None])[:, 0]
        y0 = _solve_small(w0, rhs0[:, None])[:, 0]
    else:
        y0 = g_rhs[:, 0].real
    y = np.zeros((n_mesh, n_h, n_f), dtype=complex)
    y[:, 0] = y0
    for k in range(1, n_h):
        y[:, k] = a[:, k] + _bmm(b[:, :, k], y[:, k - 1, None])[:, 0]

    # Parametric force z_h = S+ y_{h-1} + S- y_{h+1} (y_{-1} = conj(y_1)), then the modes.
    sp, sm = s_plus[0], s_minus[0]  # (n_mesh, 1)
    z = np.zeros_like(y)
    z[:, 1:] += sp[:, :, None] * y[:, :-1]
    z[:, :-1] += sm[:, :, None] * y[:, 1:]
    if n_harmonics >= 1:
        z[:, 0] += sp * np.conj(y[:, 1])
    modal = (u.T @ z.reshape(n_mesh, -1)).reshape(r, n_h, n_f)
    np.subtract(forcing[:, :, None], modal, out=modal)
    modal *= inv_d
    # Truncation error, to leading order: the first neglected harmonic is driven by
    # S+ y_H (no direct forcing beyond harmonic 2), and feeds back on harmonic H through S- y_{H+1}.
    h_next = (n_harmonics + 1) * omega
    next_real = problem.omega2[:, None] - h_next**2
    next_imag = problem.damping[:, None] * h_next
    inv_next = (next_real - 1j * next_imag) / (next_real**2 + next_imag**2)
    error_next = -inv_next * (u.T @ (sp * y[:, -1]))
    if n_harmonics + 1 < problem.excitation.shape[0]:
        error_next += inv_next * (problem.excitation[n_harmonics + 1] @ u)[:, None]
    y_next = u @ error_next
    error_top = -inv_d[:, -1] * (u.T @ (sm * y_next))
    return _Harmonics(modal=modal, deflection=y, error_top=error_top, error_next=error_next)


def _rms_from_harmonics(coefficients: np.ndarray, axis: int) -> np.ndarray:
    """RMS with the mean removed: sqrt(2 Σ_{h≥1} |c_h|²) along ``axis`` (harmonic index)."""
    dynamic = np.moveaxis(coefficients, axis, 0)[1:]
    result: np.ndarray = np.sqrt(2.0 * (dynamic.real**2 + dynamic.imag**2).sum(axis=0))
    return result


def _eval_series(coefficients: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Evaluate c_0 + 2 Re Σ c_h e^{i h φ} at phases φ (last axis of ``phase``).

    ``coefficients`` has shape (..., H+1, k); the result (..., n_phase, k).
    """
    h = np.arange(coefficients.shape[-2])
    basis = np.exp(1j * np.multiply.outer(phase, h))  # (n_phase, H+1)
    weights = np.where(h == 0, 1.0, 2.0)
    return np.real(np.einsum("ph,...hk->...pk", basis * weights, coefficients))


class ForcedResponse:
    """Periodic steady state over a sweep of mesh frequencies.

    Built by :func:`forced_response`.  All arrays are SI.

    Attributes
    ----------
    frequency_hz : ndarray, shape (n_f,)
        Mesh frequencies.
    dof_names, mesh_names : tuple of str
    harmonics : ndarray of int, shape (n_f,)
        Harmonic count used at each frequency.
    displacement_harmonics : ndarray, shape (n_f, H+1, n_dof), complex
        Two-sided coefficients c_0..c_H of each DOF (zero beyond a frequency's count).
    mesh_deflection_harmonics : ndarray, shape (n_f, H+1, n_mesh), complex
        Coefficients of δ = Vᵀ X − e.
    rms_m : ndarray, shape (n_f, n_dof)
        RMS of every DOF with the mean removed.
    natural_frequencies_hz : ndarray
        Of the mean-stiffness system (for plot markers).
    static : StaticResponse
    """

    def __init__(self, system: GearSystem, problem: _Problem, frequency_hz: np.ndarray, pieces: list[_Piece]) -> None:
        self.system = system
        self._problem = problem
        self._pieces = pieces
        self.frequency_hz = frequency_hz
        self.dof_names = system.dof_names
        self.mesh_names = system.mesh_names
        n_f = frequency_hz.size
        self.harmonics = np.zeros(n_f, dtype=int)
        power = np.zeros((n_f, system.n_dof))
        for piece in pieces:
            self.harmonics[piece.index] = piece.count
            power[piece.index] = piece.power.T
        self.rms_m = np.sqrt(2.0 * power)

    @cached_property
    def natural_frequencies_hz(self) -> np.ndarray:
        """Natural frequencies of the mean-stiffness system (Hz)."""
        assembly = self.system.assembly
        omega2 = np.concatenate([np.zeros(assembly.rigid_modes.shape[1]), assembly.elastic_modes[0]])
        return np.sqrt(omega2) / (2 * math.pi)

    @cached_property
    def static(self) -> StaticResponse:
        """The static response under the mean mesh stiffness."""
        return static_response(self.system)

    def _gather(self, attribute: str, width: int) -> np.ndarray:
        n_top = int(self.harmonics.max()) + 1
        out = np.zeros((self.frequency_hz.size, n_top, width), dtype=complex)
        for piece in self._pieces:
            out[piece.index, : piece.count + 1] = getattr(piece, attribute).transpose(2, 1, 0)
        return out

    @cached_property
    def displacement_harmonics(self) -> np.ndarray:
        """Coefficients c_0..c_H of every DOF, shape (n_f, H+1, n_dof), complex."""
        out = self._gather("displacement", self.system.n_dof)
        out[:, 0] += self._problem.static_passive
        return out

    @cached_property
    def mesh_deflection_harmonics(self) -> np.ndarray:
        """Coefficients of δ = Vᵀ X − e, shape (n_f, H+1, n_mesh), complex."""
        out = self._gather("deflection", len(self.mesh_names))
        te = self._problem.te_coefficients
        shared = min(out.shape[1], te.shape[1])
        out[:, :shared] -= te[:, :shared].T
        return out

    def __repr__(self) -> str:
        f = self.frequency_hz
        return f"ForcedResponse({f.size} frequencies, {f.min():g}-{f.max():g} Hz, system={self.system.name!r})"

    # ---------------------------------------------------------------- per DOF
    def rms(self, name: str) -> np.ndarray:
        """RMS of one DOF (m, mean removed) at every frequency."""
        return np.asarray(self.rms_m[:, self.system.dof_index(name)])

    def _mesh(self, name: str) -> int:
        try:
            return self.mesh_names.index(name)
        except ValueError:
            raise ModelError(
                f"unknown mesh {name!r}; meshes are {', '.join(self.mesh_names)}", field="mesh", value=name
            ) from None

    # ---------------------------------------------------------------- per mesh
    @cached_property
    def dte_rms_m(self) -> np.ndarray:
        """RMS of the dynamic transmission error δ per mesh, shape (n_f, n_mesh)."""
        return _rms_from_harmonics(self.mesh_deflection_harmonics, axis=1)

    @cached_property
    def mesh_force_harmonics(self) -> np.ndarray:
        """Coefficients of the mesh force k(t)·δ(t), harmonics 0..H+1, (n_f, H+2, n_mesh)."""
        delta = self.mesh_deflection_harmonics
        n_f, n_h, n_mesh = delta.shape
        padded = np.zeros((n_f, n_h + 2, n_mesh), dtype=complex)  # δ_0..δ_{H+1}, plus one zero
        padded[:, :n_h] = delta
        force = self._problem.mean_stiffness * padded[:, : n_h + 1]
        s_plus = self._problem.stiffness_plus
        force[:, 1:] += s_plus * padded[:, :n_h]
        force[:, :n_h] += np.conj(s_plus) * padded[:, 1 : n_h + 1]
        force[:, 0] += s_plus * np.conj(padded[:, 1])
        return force

    @cached_property
    def mesh_force_rms_n(self) -> np.ndarray:
        """RMS of the dynamic mesh force (mean removed) per mesh, shape (n_f, n_mesh)."""
        return _rms_from_harmonics(self.mesh_force_harmonics, axis=1)

    @cached_property
    def max_mesh_force_n(self) -> np.ndarray:
        """Largest mesh force over a period, shape (n_f, n_mesh)."""
        return _series_maximum(self.mesh_force_harmonics)

    @cached_property
    def dynamic_factor(self) -> np.ndarray:
        """Max mesh force over the static mesh force, shape (n_f, n_mesh); NaN without load."""
        static = self.static.mesh_force_n
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = self.max_mesh_force_n / static
        return np.where(np.abs(static) > 0, factor, np.nan)

    def dynamic_factor_of(self, mesh: str) -> np.ndarray:
        """Dynamic factor of one mesh (by name, e.g. ``"1-2"``)."""
        return np.asarray(self.dynamic_factor[:, self._mesh(mesh)])

    # ---------------------------------------------------------------- time domain
    def time_history(
        self,
        f_hz: float,
        t_s: Sequence[float] | np.ndarray | None = None,
        periods: int = 1,
        samples_per_period: int = 64,
    ) -> TimeHistory:
        """The steady state at mesh frequency ``f_hz`` sampled at times ``t_s``.

        If ``f_hz`` is not one of the sweep's frequencies, it is solved anew.
        Without ``t_s``, ``periods`` whole periods are sampled uniformly.
        """
        f_hz = float(as_frequencies(f_hz, "f_hz")[0])
        match = np.flatnonzero(np.abs(self.frequency_hz - f_hz) <= 1e-12 * f_hz)
        if match.size == 0:
            single = forced_response(self.system, [f_hz], harmonics=None)
            return single.time_history(f_hz, t_s, periods, samples_per_period)
        i = int(match[0])
        if t_s is None:
            n = int(periods) * int(samples_per_period)
            t = np.arange(n) / (samples_per_period * f_hz)
        else:
            t = np.asarray(t_s, dtype=float)
        phase = 2 * math.pi * f_hz * t
        n_h = int(self.harmonics[i]) + 1
        x = _eval_series(self.displacement_harmonics[i, :n_h], phase)
        delta = _eval_series(self.mesh_deflection_harmonics[i, :n_h], phase)
        force = _eval_series(self.mesh_force_harmonics[i, : n_h + 1], phase)
        return TimeHistory(
            t_s=t,
            dof_names=self.dof_names,
            mesh_names=self.mesh_names,
            displacement_m=x,
            mesh_deflection_m=delta,
            mesh_force_n=force,
            f_mesh_hz=f_hz,
            method="harmonic-balance",
        )

    # ---------------------------------------------------------------- export
    def to_dict(self, outputs: Sequence[str] | None = None) -> dict[str, Any]:
        """JSON form: ``frequency_hz``, ``rms_m`` per DOF, per-mesh factors."""
        indices = dof_indices(self.system, outputs)

        def per_mesh(values: np.ndarray) -> dict[str, list[float | None]]:
            return {
                m: [None if not math.isfinite(v) else v for v in values[:, i].tolist()]
                for i, m in enumerate(self.mesh_names)
            }

        return {
            "frequency_hz": self.frequency_hz.tolist(),
            "rms_m": {self.dof_names[i]: self.rms_m[:, i].tolist() for i in indices},
            "dynamic_factor": per_mesh(self.dynamic_factor),
            "dte_rms_m": per_mesh(self.dte_rms_m),
            "mesh_force_rms_n": per_mesh(self.mesh_force_rms_n),
            "static_mesh_force_n": dict(zip(self.mesh_names, self.static.mesh_force_n.tolist(), strict=True)),
            "natural_frequencies_hz": self.natural_frequencies_hz.tolist(),
            "harmonics": self.harmonics.tolist(),
        }


def _series_maximum(coefficients: np.ndarray) -> np.ndarray:
    """Maximum over a period of c_0 + 2 Re Σ c_h e^{ihφ}, for (n_f, H+1, k) coefficients.

    Dense sampling brackets the maximum, Newton steps on the trigonometric
    polynomial then pin it to round-off.
    """
    n_h = coefficients.shape[1]
    n_samples = max(64, 8 * n_h)
    phase = 2 * math.pi * np.arange(n_samples) / n_samples
    # Uniform samples of the series are an inverse real FFT of its coefficients.
    values = n_samples * np.fft.irfft(coefficients, n=n_samples, axis=1)  # (n_f, n_s, k)
    best = np.argmax(values, axis=1)  # (n_f, k)
    phi = phase[best]
    h = np.arange(n_h)
    weights = np.where(h == 0, 1.0, 2.0)
    c = np.moveaxis(coefficients, 1, -1)  # (n_f, k, H+1)
    top = np.max(values, axis=1)
    for _ in range(4):
        e = np.exp(1j * phi[..., None] * h) * weights
        first = np.real(np.sum(1j * h * c * e, axis=-1))
        second = np.real(np.sum(-(h**2) * c * e, axis=-1))
        step = np.where(second < 0, -first / np.where(second < 0, second, -1.0), 0.0)
        phi = phi + np.clip(step, -phase[1], phase[1])
    e = np.exp(1j * phi[..., None] * h) * weights
    refined = np.real(np.sum(c * e, axis=-1))
    result: np.ndarray = np.maximum(top, refined)
    return result


# --------------------------------------------------------------------------- driver
@dataclass
class _Progress:
    callback: ProgressCallback | None
    total: int
    done: int = field(default=0)

    def advance(self, count: int) -> None:
        self.done += count
        if self.callback is not None:
            self.callback(self.done, self.total)


def forced_response(
    system: GearSystem,
    frequencies_hz: float | Sequence[float] | np.ndarray,
    harmonics: int | None = None,
    tol: float = 1e-8,
    progress: ProgressCallback | None = None,
    chunk_size: int = 2048,
) -> ForcedResponse:
    """Periodic steady state at each mesh frequency, by harmonic balance.

    Parameters
    ----------
    system : GearSystem
    frequencies_hz : array_like
        Mesh frequencies (positive).
    harmonics : int, optional
        Fixed harmonic count (1..32).  By default the count is raised per
        frequency until two successive counts agree to ``tol``.
    tol : float
        Relative tolerance on every DOF's harmonic content (default 1e-8).
    progress : callable, optional
        ``progress(done, total)`` after each chunk of frequencies.
    chunk_size : int
        Frequencies solved together (bounds memory).

    Returns
    -------
    ForcedResponse

    Raises
    ------
    ConvergenceError
        If 32 harmonics do not reach ``tol`` (e.g. deep inside a parametric
        instability, where no stable periodic state exists).

    Examples
    --------
    >>> import helidyn
    >>> stage = helidyn.reference_stage()
    >>> sweep = helidyn.forced_response(stage, [600.0, 2160.0])
    >>> bool(sweep.rms("y2").max() < 1e-18)          # symmetric load: y2 vanishes
    True
    >>> asym = helidyn.forced_response(stage.with_asymmetry(0.1), [600.0, 2160.0])
    >>> bool(asym.rms("y2").min() > 1e-9)
    True
    """
    omega_hz = as_frequencies(frequencies_hz)
    if harmonics is not None and (
        isinstance(harmonics, bool)
        or not isinstance(harmonics, (int, np.integer))
        or not 1 <= harmonics <= MAX_HARMONICS
    ):
        raise ModelError(
            f"harmonics must be an integer in [1, {MAX_HARMONICS}], got {harmonics!r}",
            field="harmonics",
            value=harmonics,
        )
    if not (isinstance(tol, (int, float)) and 0 < tol < 1):
        raise ModelError(f"tol must be in (0, 1), got {tol!r}", field="tol", value=tol)
    problem = _Problem.build(system)
    top_order = problem.te_coefficients.shape[1] - 1
    if harmonics is not None and harmonics < top_order:
        raise ModelError(
            f"harmonics must be at least the highest transmission-error order ({top_order}), got {harmonics}",
            field="harmonics",
            value=harmonics,
        )
    n_f = omega_hz.size
    progress_state = _Progress(progress, n_f)
    omega_all = 2 * math.pi * omega_hz
    pieces: list[_Piece] = []
    for start in range(0, n_f, chunk_size):
        chunk = np.arange(start, min(start + chunk_size, n_f))
        if harmonics is not None:
            sol = _solve(problem, omega_all[chunk], harmonics)
            x = problem.to_dofs(sol.modal)
            dynamic = x[:, 1:]
            power = (dynamic.real**2 + dynamic.imag**2).sum(axis=1)
            pieces.append(_Piece(chunk, harmonics, x, sol.deflection, power))
        else:
            pieces.extend(_adaptive(problem, omega_all, chunk, tol))
        progress_state.advance(chunk.size)
    result = ForcedResponse(system, problem, omega_hz, pieces)
    if not np.all(np.isfinite(result.rms_m)):
        raise ConvergenceError(
            "the response is not finite: an undamped mode is excited exactly at resonance; give damping_ratio > 0"
        )
    return result


@dataclass(frozen=True, eq=False)
class _Piece:
    """Converged frequencies of one solve: indices, harmonic count, (quantity, harmonic, freq) arrays."""

    index: np.ndarray
    count: int
    displacement: np.ndarray
    deflection: np.ndarray
    power: np.ndarray  # (n, n_freq): Σ_{h≥1} |X_h|², so that RMS = sqrt(2·power)


def _pair_sum(interleaved: np.ndarray) -> np.ndarray:
    """Add real and imaginary parts' contributions: (n, 2k) -> (n, k)."""
    result: np.ndarray = interleaved[:, 0::2] + interleaved[:, 1::2]
    return result


def _adaptive(problem: _Problem, omega_all: np.ndarray, chunk: np.ndarray, tol: float) -> list[_Piece]:
    """Raise the harmonic count per frequency until the truncation error is below ``tol``.

    The error of a solve with H harmonics is estimated from that solve: the
    first neglected harmonic (driven by harmonic H through the stiffness
    variation) and its feedback on harmonic H.  Each DOF must have both below
    ``0.1·tol`` of its own RMS content (with a floor of 1e-6 of the largest DOF,
    for DOFs that vanish by symmetry).  Arrays are (quantity, harmonic, frequency).
    """
    pieces = []
    pending = chunk
    safety = 0.1
    ladder = [count for count in HARMONIC_LADDER if count >= problem.excitation.shape[0]] or [MAX_HARMONICS]
    for count in ladder:
        current = _solve(problem, omega_all[pending], count)
        x_now = problem.to_dofs(current.modal)  # (n, H+1, n_p)
        dynamic = x_now[:, 1:].view(float)
        size = _pair_sum(np.einsum("nhf,nhf->nf", dynamic, dynamic))  # (n, n_p)
        top = problem.to_dofs(current.error_top)
        nxt = problem.to_dofs(current.error_next)
        error = top.real**2 + top.imag**2 + nxt.real**2 + nxt.imag**2
        floor = 1e-12 * size.max(axis=0)  # (1e-6)² on squared sizes
        done = np.all(error <= (safety * tol) ** 2 * np.maximum(size, floor), axis=0)
        if done.all():
            pieces.append(_Piece(pending, count, x_now, current.deflection, size))
            return pieces
        if done.any():
            pieces.append(
                _Piece(pending[done], count, x_now[:, :, done], current.deflection[:, :, done], size[:, done])
            )
        pending = pending[~done]
    worst = omega_all[pending[0]] / (2 * math.pi)
    raise ConvergenceError(
        f"harmonic balance did not converge to tol={tol:g} with {HARMONIC_LADDER[-1]} harmonics at "
        f"{pending.size} frequencies (first: {worst:.6g} Hz); the stage may be parametrically unstable there"
    )
