"""Time integration of the gear stage (scipy ``solve_ivp``).

Two uses:

* ``method="transient"``: integrate the equations of motion in physical
  coordinates from a given state (default: the static equilibrium at rest), to
  watch start-up transients or to reach the steady state the slow way;
* ``method="shooting"``: find the periodic steady state directly.  The system
  is linear and periodic, so one period of integration of the state-transition
  (monodromy) matrix gives the periodic initial state exactly; the free rotation
  is excluded by working in an M-orthonormal basis of the elastic subspace.

Both are independent of the harmonic-balance solver (no Fourier series, no
modal truncation), which makes them its cross-check.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

from .assembly import transmission_error
from .errors import ConvergenceError, ModelError
from .response import ProgressCallback, TimeHistory, as_frequencies, static_response

if TYPE_CHECKING:
    from .system import GearSystem

__all__ = ["damping_matrix", "simulate"]


@dataclass
class _Report:
    """Turns integration time into ``progress(done, total)`` calls, at most ten a second."""

    callback: ProgressCallback | None
    total: int = 1000
    last: float = field(default=-1.0)

    def at(self, fraction: float) -> None:
        now = time.monotonic()
        if self.callback is not None and now - self.last >= 0.1:
            self.last = now
            self.callback(min(int(self.total * fraction), self.total - 1), self.total)

    def finish(self) -> None:
        if self.callback is not None:
            self.callback(self.total, self.total)

    def track(
        self, rhs: Callable[[float, np.ndarray], np.ndarray], t_end: float, start: float, stop: float
    ) -> Callable[[float, np.ndarray], np.ndarray]:
        """``rhs`` reporting progress from ``start`` to ``stop`` as t runs to ``t_end``."""
        if self.callback is None:
            return rhs

        def tracked(t: float, y: np.ndarray) -> np.ndarray:
            self.at(start + (stop - start) * t / t_end)
            return rhs(t, y)

        return tracked


def damping_matrix(system: GearSystem) -> np.ndarray:
    """Modal damping ``C = M Φ diag(2 ζ ωn) Φᵀ M`` over the elastic modes."""
    assembly = system.assembly
    omega2, shapes = assembly.elastic_modes
    m_phi = assembly.mass_diag[:, None] * shapes
    c: np.ndarray = (m_phi * (2 * system.damping_ratio * np.sqrt(omega2))) @ m_phi.T
    return c


@dataclass(frozen=True)
class _Excitation:
    """k_m(t) and e_m(t) of every mesh."""

    mean: np.ndarray
    amplitude: np.ndarray
    stiffness_phase: np.ndarray
    te_coefficients: np.ndarray  # (n_mesh, P+1): e(t) = 2 Re Σ_p c_p e^{ipωt}
    omega: float

    def stiffness(self, t: float) -> np.ndarray:
        return self.mean + self.amplitude * np.sin(self.omega * t + self.stiffness_phase)

    def te(self, t: float | np.ndarray) -> np.ndarray:
        return transmission_error(self.te_coefficients, self.omega * np.asarray(t, dtype=float))

    def stiffness_at(self, t: np.ndarray) -> np.ndarray:
        return self.mean + self.amplitude * np.sin(self.omega * t[..., None] + self.stiffness_phase)


def _excitation(system: GearSystem, omega: float) -> _Excitation:
    a = system.assembly
    return _Excitation(a.mean_stiffness, a.stiffness_amplitude, a.stiffness_phase_rad, a.te_coefficients, omega)


def _history(
    system: GearSystem, t: np.ndarray, x: np.ndarray, v: np.ndarray, exc: _Excitation, f_hz: float, method: str
) -> TimeHistory:
    a = system.assembly
    delta = x @ a.mesh_vectors.T - exc.te(t)
    force = exc.stiffness_at(t) * delta
    return TimeHistory(
        t_s=t,
        dof_names=system.dof_names,
        mesh_names=system.mesh_names,
        displacement_m=x,
        mesh_deflection_m=delta,
        mesh_force_n=force,
        f_mesh_hz=f_hz,
        method=method,
        velocity_m_per_s=v,
    )


def simulate(
    system: GearSystem,
    f_mesh_hz: float,
    periods: int | None = None,
    method: str = "shooting",
    samples_per_period: int = 64,
    initial_state: tuple[np.ndarray, np.ndarray] | None = None,
    rtol: float = 1e-10,
    progress: ProgressCallback | None = None,
    steps_per_period: int | None = None,
) -> TimeHistory:
    """Integrate the equations of motion at mesh frequency ``f_mesh_hz``.

    Parameters
    ----------
    system : GearSystem
    f_mesh_hz : float
        Mesh frequency (positive).
    periods : int, optional
        Mesh periods to return.  Shooting: periods of the steady state
        (default 1).  Transient: the whole record from ``t = 0`` (default: long
        enough for the slowest elastic mode to decay by 1e-8).
    method : {"shooting", "transient"}
    samples_per_period : int
        Uniform output samples per mesh period.
    initial_state : (displacement, velocity), optional
        Transient only; default: static equilibrium, at rest.
    rtol : float
        Relative tolerance of the integrator (DOP853).
    progress : callable, optional
        ``progress(done, total)`` a few times a second while integrating.
    steps_per_period : int, optional
        With backlash only: integration steps per mesh period (default 128,
        rounded up to a multiple of ``samples_per_period``).

    Notes
    -----
    When a mesh has ``backlash_m`` > 0 the teeth can separate: the equations
    are piecewise linear and both methods use the event-splitting integrator of
    :mod:`helidyn.backlash` (``rtol`` does not apply; ``steps_per_period`` sets
    the accuracy).  ``shooting`` is then Newton shooting with a settling
    fallback (:func:`helidyn.nonlinear_steady_state`), and the mesh forces are
    the nonlinear ones.

    Returns
    -------
    TimeHistory
        With ``velocity_m_per_s``; ``method`` tells which integration.

    Examples
    --------
    >>> import helidyn
    >>> stage = helidyn.reference_stage()
    >>> sim = helidyn.simulate(stage, 2000.0)
    >>> hb = helidyn.forced_response(stage, [2000.0])
    >>> bool(abs(sim.rms("z2") / hb.rms("z2")[0] - 1) < 1e-6)
    True
    """
    f_hz = float(as_frequencies(f_mesh_hz, "f_mesh_hz")[0])
    if method not in ("shooting", "transient"):
        raise ModelError(f"method must be 'shooting' or 'transient', got {method!r}", field="method", value=method)
    if (
        isinstance(samples_per_period, bool)
        or not isinstance(samples_per_period, (int, np.integer))
        or samples_per_period < 4
    ):
        raise ModelError(
            f"samples_per_period must be an integer >= 4, got {samples_per_period!r}",
            field="samples_per_period",
            value=samples_per_period,
        )
    if periods is not None and (isinstance(periods, bool) or not isinstance(periods, (int, np.integer)) or periods < 1):
        raise ModelError(f"periods must be a positive integer, got {periods!r}", field="periods", value=periods)
    if method == "shooting" and initial_state is not None:
        raise ModelError("initial_state applies to method='transient' only", field="initial_state", value=None)
    if method == "transient" and periods is None:
        omega2, _ = system.assembly.elastic_modes
        decay_rate = system.damping_ratio * math.sqrt(float(omega2[0]))
        if decay_rate <= 0:
            raise ModelError("an undamped system never settles: give periods explicitly", field="periods", value=None)
        periods = max(1, math.ceil(math.log(1e8) / decay_rate * f_hz))
    omega = 2 * math.pi * f_hz
    report = _Report(progress)
    if any(mesh.backlash_m > 0 for mesh in system.meshes):
        from .backlash import simulate_backlash

        history = simulate_backlash(
            system, f_hz, periods, method, samples_per_period, initial_state, steps_per_period, report.at
        )
    elif method == "shooting":
        history = _shooting(system, f_hz, omega, periods or 1, samples_per_period, rtol, report)
    else:
        assert periods is not None
        history = _transient(system, f_hz, omega, periods, samples_per_period, initial_state, rtol, report)
    report.finish()
    return history


def _transient(
    system: GearSystem,
    f_hz: float,
    omega: float,
    periods: int,
    samples_per_period: int,
    initial_state: tuple[np.ndarray, np.ndarray] | None,
    rtol: float,
    report: _Report,
) -> TimeHistory:
    a = system.assembly
    n = a.n_dof
    inv_m = 1.0 / a.mass_diag
    c = damping_matrix(system)
    v = a.mesh_vectors
    exc = _excitation(system, omega)
    support = a.support_stiffness_matrix

    def rhs(t: float, state: np.ndarray) -> np.ndarray:
        x, xd = state[:n], state[n:]
        k = exc.stiffness(t)
        delta = v @ x - exc.te(t)
        force = a.static_load - support @ x - c @ xd - v.T @ (k * delta)
        return np.concatenate([xd, inv_m * force])

    if initial_state is None:
        x0 = static_response(system).displacement_m
        xd0 = np.zeros(n)
    else:
        x0, xd0 = (np.asarray(part, dtype=float) for part in initial_state)
        if x0.shape != (n,) or xd0.shape != (n,) or not (np.all(np.isfinite(x0)) and np.all(np.isfinite(xd0))):
            raise ModelError(
                f"initial_state must be two finite arrays of {n} values", field="initial_state", value=None
            )
    period = 1.0 / f_hz
    t_eval = np.arange(periods * samples_per_period + 1) * (period / samples_per_period)
    scale = _displacement_scale(system)
    atol = np.concatenate([np.full(n, scale), np.full(n, scale * omega)]) * rtol * 1e-3
    sol = solve_ivp(
        report.track(rhs, t_eval[-1], 0.0, 1.0),
        (0.0, t_eval[-1]),
        np.concatenate([x0, xd0]),
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise ConvergenceError(f"time integration failed at {f_hz:g} Hz: {sol.message}")
    return _history(system, sol.t, sol.y[:n].T, sol.y[n:].T, exc, f_hz, "transient")


def _displacement_scale(system: GearSystem) -> float:
    a = system.assembly
    static = float(np.abs(static_response(system).displacement_m).max())
    return max(static, 2.0 * float(np.abs(a.te_coefficients).sum(axis=1).max(initial=0.0)), 1e-12)


def _shooting(
    system: GearSystem, f_hz: float, omega: float, periods: int, samples_per_period: int, rtol: float, report: _Report
) -> TimeHistory:
    a = system.assembly
    basis = a.elastic_basis  # X = B η, Bᵀ M B = I
    r = basis.shape[1]
    exc = _excitation(system, omega)
    u = a.mesh_vectors @ basis  # (n_mesh, r)
    k_support = basis.T @ a.support_stiffness_matrix @ basis
    c = basis.T @ damping_matrix(system) @ basis
    load = basis.T @ a.static_load
    outer = np.einsum("mi,mj->mij", u, u)
    omega2, _ = a.elastic_modes
    w_s = math.sqrt(float(omega2[-1]))  # velocity scale: w = η̇ / w_s keeps entries O(1)

    def system_matrix(t: float) -> tuple[np.ndarray, np.ndarray]:
        k_t = exc.stiffness(t)
        stiffness = k_support + np.tensordot(k_t, outer, axes=1)
        e_t = exc.te(t)
        force = load + u.T @ (k_t * e_t)
        return stiffness, force

    def rhs(t: float, flat: np.ndarray) -> np.ndarray:
        y = flat.reshape(2 * r, -1)
        stiffness, force = system_matrix(t)
        eta, w = y[:r], y[r:]
        d_eta = w_s * w
        d_w = -(stiffness @ eta) / w_s - c @ w
        d_w[:, -1] += force / w_s
        return np.concatenate([d_eta, d_w]).ravel()

    period = 1.0 / f_hz
    scale = _displacement_scale(system)
    # Columns 0..2r-1: state-transition matrix; column 2r: response to the forcing from rest.
    start = np.zeros((2 * r, 2 * r + 1))
    start[:, : 2 * r] = np.eye(2 * r)
    atol = np.ones((2 * r, 2 * r + 1)) * rtol * 1e-3
    atol[:, -1] *= scale
    sol = solve_ivp(
        report.track(rhs, period, 0.0, 0.8), (0.0, period), start.ravel(), method="DOP853", rtol=rtol, atol=atol.ravel()
    )
    if not sol.success:
        raise ConvergenceError(f"monodromy integration failed at {f_hz:g} Hz: {sol.message}")
    end = sol.y[:, -1].reshape(2 * r, 2 * r + 1)
    monodromy, particular = end[:, : 2 * r], end[:, -1]
    periodic_start = np.linalg.solve(np.eye(2 * r) - monodromy, particular)

    def rhs_single(t: float, state: np.ndarray) -> np.ndarray:
        stiffness, force = system_matrix(t)
        eta, w = state[:r], state[r:]
        return np.concatenate([w_s * w, (force - stiffness @ eta) / w_s - c @ w])

    t_eval = np.arange(periods * samples_per_period) * (period / samples_per_period)
    run = solve_ivp(
        report.track(rhs_single, periods * period, 0.8, 1.0),
        (0.0, periods * period),
        periodic_start,
        method="DOP853",
        t_eval=t_eval,
        rtol=rtol,
        atol=np.concatenate([np.full(r, scale), np.full(r, scale)]) * rtol * 1e-3,
    )
    if not run.success:
        raise ConvergenceError(f"steady-state integration failed at {f_hz:g} Hz: {run.message}")
    x = (basis @ run.y[:r]).T
    xd = (basis @ (w_s * run.y[r:])).T
    return _history(system, run.t, x, xd, exc, f_hz, "shooting")
