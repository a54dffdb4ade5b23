"""Tooth separation and backlash: the nonlinear periodic steady state by time integration.

A mesh with backlash ``b`` (``Mesh.backlash_m``) transmits

    f = k(t)·(δ − b/2)   for δ > b/2       (drive-side contact)
    f = 0                for |δ| <= b/2    (the teeth are apart)
    f = k(t)·(δ + b/2)   for δ < −b/2      (back-side contact)

with δ = Vᵀ X − e(t) as in the linear model.  The force is continuous in δ, so the
equations of motion are piecewise linear with a continuous right-hand side.

How it is integrated (``_Integrator``)
--------------------------------------
In the elastic coordinates of the linear model (free rotation excluded) and for
one *contact pattern* (which meshes touch, on which side), the equations are a
linear time-invariant system driven by the known load plus, per touching mesh,

    w(t) = f − k̄·uᵀη = k̃(t)·(δ − c·b/2) − k̄·(e(t) + c·b/2),     c = ±1,

the part of the mesh force that is not the mean stiffness.  Over one step the
LTI part is propagated exactly (a matrix exponential, so stiff high modes, the
free pinion rotation inside the gap and the damping cost nothing in accuracy),
and ``w`` is held as the cubic Hermite interpolant of its values and slopes at
the step's ends.  The end values depend on the end state: a small linear solve
per step (2 × meshes unknowns).  The method is of fourth order in the step; the
tests show it by a convergence study.

A change of contact pattern inside a step is located on the Hermite cubic of δ
and then polished on the exact sub-step (secant on δ(τ) = ±b/2), the step is
split there, and integration goes on with the new pattern: switches are events,
not smeared over a step.

The periodic steady state is found by shooting: Newton on ``P(y0) − y0 = 0``
where ``P`` maps the state over one mesh period.  Its Jacobian, the monodromy
matrix, is the product of the steps' exact Jacobians (the right-hand side is
continuous, so the saltation matrices at switches are the identity).  Its
eigenvalues are the Floquet multipliers: a solution is *stable* when all lie
inside the unit circle.  When Newton fails, or finds an unstable orbit (the
middle branch inside a jump), the state is integrated forward period by period
until it settles on what attracts it; periodic orbits of 2–8 mesh periods
(subharmonics) are recognised, and anything else is reported as not periodic.

A sweep continues each point from the previous one's state, upwards and
downwards in frequency, so that the two directions follow different branches
where solutions coexist and jump where a branch ends.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ConvergenceError, ModelError
from .response import ProgressCallback, TimeHistory, as_frequencies, dof_indices, static_response

if TYPE_CHECKING:
    from .system import GearSystem

__all__ = [
    "NonlinearBranch",
    "NonlinearSteadyState",
    "NonlinearSweep",
    "UnboundedMotionError",
    "nonlinear_steady_state",
    "nonlinear_sweep",
]

#: Default integration steps per mesh period (the convergence study in the tests shows 1e-7 at 128).
DEFAULT_STEPS_PER_PERIOD = 128
#: Longest subharmonic period (in mesh periods) that is recognised.
MAX_PERIOD_MULTIPLE = 8
DIRECTIONS = ("up", "down")

DRIVE, GAP, BACK = 1, 0, -1


# --------------------------------------------------------------------------- the integrator
class _StepOperator:
    """One step of length h in one contact pattern: y1 = E y0 + g + G0 x0 + G1 x1.

    ``x = (w, h_grid·ẇ)``: Hermite data of the non-mean mesh forces at the step's
    ends.  E = W·diag(e^{λh})·W⁻¹ is formed only when asked for (Jacobians, grid
    maps); a sub-step applies it to a vector.
    """

    __slots__ = ("_e", "decay", "g", "g0", "g1", "inv", "vecs")

    def __init__(
        self, decay: np.ndarray, vecs: np.ndarray, inv: np.ndarray, g: np.ndarray, g0: np.ndarray, g1: np.ndarray
    ) -> None:
        self.decay, self.vecs, self.inv = decay, vecs, inv
        self.g, self.g0, self.g1 = g, g0, g1
        self._e: np.ndarray | None = None

    @property
    def e(self) -> np.ndarray:
        if self._e is None:
            self._e = np.real((self.vecs * self.decay) @ self.inv)
        return self._e

    def apply_e(self, y: np.ndarray) -> np.ndarray:
        if self._e is not None:
            return np.asarray(self._e @ y)
        return np.real(self.vecs @ (self.decay * (self.inv @ y)))


class _Integrator:
    """Piecewise-exact integration of one system at one mesh frequency (see the module docstring)."""

    def __init__(
        self,
        system: GearSystem,
        f_hz: float,
        steps_per_period: int,
        modes: dict[tuple[int, ...], tuple[np.ndarray, ...]] | None = None,
    ) -> None:
        from .simulate import damping_matrix

        a = system.assembly
        self.system = system
        self.f_hz = f_hz
        self.omega = 2 * math.pi * f_hz
        self.period = 1.0 / f_hz
        self.n_steps = int(steps_per_period)
        self.h = self.period / self.n_steps
        basis = a.elastic_basis
        self.basis = basis
        r = basis.shape[1]
        self.r = r
        u = a.mesh_vectors @ basis  # (m, r)
        self.u = u
        m = u.shape[0]
        self.m = m
        self.k_mean = a.mean_stiffness.astype(float)
        self.k_amp = a.stiffness_amplitude.astype(float)
        self.k_phase = a.stiffness_phase_rad.astype(float)
        self.te = a.te_coefficients
        orders = np.arange(self.te.shape[1])
        self._te_rate = 1j * self.omega * orders
        self._te_t = np.ascontiguousarray(self.te.T)
        self._te_rate_t = np.ascontiguousarray((self.te * self._te_rate).T)
        self.half_gap = np.array([mesh.backlash_m / 2 for mesh in system.meshes])
        self.nonlinear = self.half_gap > 0
        # A crossing counts once δ is this far past a boundary (switch times are polished to 1e-3 of it).
        self.event_tol = 1e-9 * np.maximum(self.half_gap, 1e-12)
        self.k_support = basis.T @ a.support_stiffness_matrix @ basis
        self.c = basis.T @ damping_matrix(system) @ basis
        self.load = basis.T @ a.static_load
        full = self.k_support + (u.T * self.k_mean) @ u
        self.full_contact_stiffness = full
        # Velocity scale: the state is (η, η̇/ω_s) so that both halves are of one size.
        self.w_s = math.sqrt(float(np.linalg.eigvalsh(full)[-1]))
        self.obs = np.zeros((2 * m, 2 * r))  # (δ + e, δ̇ + ė) = obs @ y
        self.obs[:m, :r] = u
        self.obs[m:, r:] = self.w_s * u
        self.s_obs = self.obs.copy()  # S: S y = (δ + e, h·(δ̇ + ė)), the Hermite data's scaling
        self.s_obs[m:] *= self.h
        self._ops: dict[tuple[tuple[int, ...], float], _StepOperator] = {}
        self._modes: dict[tuple[int, ...], tuple[np.ndarray, ...]] = {} if modes is None else modes
        self._bounds: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._grid: dict[tuple[int, ...], _GridMaps] = {}
        t = np.arange(self.n_steps + 1) * self.h
        self.grid_t = t
        self._grid_excitation = self.excitation(t)

    # ------------------------------------------------------------ excitation at times t
    def excitation(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """k̃, dk̃/dt, e, de/dt at times t, each (len(t), m)."""
        t = np.asarray(t, dtype=float)
        phase = self.omega * t[:, None] + self.k_phase
        k_var = self.k_amp * np.sin(phase)
        k_rate = self.k_amp * self.omega * np.cos(phase)
        rot = np.exp(self._te_rate * t[:, None])  # (n_t, P+1): e^{ipωt}
        e = 2 * (rot @ self._te_t).real
        e_rate = 2 * (rot @ self._te_rate_t).real
        return k_var, k_rate, e, e_rate

    def contact_law(
        self, pattern: tuple[int, ...], k_var: np.ndarray, k_rate: np.ndarray, e: np.ndarray, e_rate: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """x = D·(δ, h·δ̇) + d at times given by rows of the (n_t, m) inputs: D (n_t, 2m, 2m), d (n_t, 2m)."""
        m, h = self.m, self.h
        c = np.array(pattern, dtype=float)
        on = (c != 0).astype(float)
        offset = c * self.half_gap
        n_t = k_var.shape[0]
        d_mat = np.zeros((n_t, 2 * m, 2 * m))
        idx = np.arange(m)
        d_mat[:, idx, idx] = on * k_var
        d_mat[:, m + idx, idx] = on * h * k_rate
        d_mat[:, m + idx, m + idx] = on * k_var
        d_vec = np.concatenate(
            [on * (-k_var * offset - self.k_mean * (e + offset)), on * h * (-k_rate * offset - self.k_mean * e_rate)],
            axis=1,
        )
        return d_mat, d_vec

    def deflection(self, y: np.ndarray, e: np.ndarray, e_rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """δ and δ̇ of a state (1-D)."""
        z = self.obs @ y
        return z[: self.m] - e, z[self.m :] - e_rate

    def hermite_data(self, pattern: tuple[int, ...], t: float, y: np.ndarray) -> np.ndarray:
        """x = (w, h·ẇ) at time t for state y in ``pattern``."""
        k_var, k_rate, e, e_rate = self.excitation(np.array([t]))
        d_mat, d_vec = self.contact_law(pattern, k_var, k_rate, e, e_rate)
        delta, delta_rate = self.deflection(y, e[0], e_rate[0])
        return np.asarray(d_mat[0] @ np.concatenate([delta, self.h * delta_rate]) + d_vec[0])

    # ------------------------------------------------------------ step operators
    def modes(self, pattern: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Eigen-decomposition of one pattern's state matrix: λ, W, W⁻¹·b_const, W⁻¹·b_w.

        It does not depend on the mesh frequency, so a sweep shares it between points.
        With damping the eigenvalues are distinct (the free pinion rotation inside
        a gap is a simple zero), so W is a basis.
        """
        cached = self._modes.get(pattern)
        if cached is None:
            r, m = self.r, self.m
            n = 2 * r
            active = np.array([c != 0 for c in pattern], dtype=float)
            stiffness = self.k_support + (self.u.T * (self.k_mean * active)) @ self.u
            a_mat = np.zeros((n, n))
            a_mat[:r, r:] = self.w_s * np.eye(r)
            a_mat[r:, :r] = -stiffness / self.w_s
            a_mat[r:, r:] = -self.c
            b_const = np.zeros(n)
            b_const[r:] = self.load / self.w_s
            b_w = np.zeros((n, m))
            b_w[r:] = -self.u.T / self.w_s
            lam, vecs = np.linalg.eig(a_mat)
            inv = np.linalg.inv(vecs)
            cached = (lam, vecs, inv @ b_const, inv @ b_w, inv)
            self._modes[pattern] = cached
        return cached[0], cached[1], cached[2], cached[3]

    def operator(self, pattern: tuple[int, ...], h: float) -> _StepOperator:
        """Exact step of length h for the LTI part and a cubic Hermite input (φ-functions per eigenvalue)."""
        key = (pattern, h)
        op = self._ops.get(key)
        if op is not None:
            return op
        lam, vecs, b_const, b_w = self.modes(pattern)
        inv = self._modes[pattern][4]
        phi = _phi_functions(lam * h, 4)  # φ0..φ4 of z = λh
        g = np.real(vecs @ (h * phi[1] * b_const))
        # response to the input (s/h)^k/k! over the step: h·φ_{k+1}(λh)
        p = [np.real(vecs @ ((h * phi[k + 1])[:, None] * b_w)) for k in range(4)]
        scale = h / self.h  # x holds h_grid·ẇ; this step's Hermite slope weight is h·ẇ
        g0 = np.hstack([p[0] - 6 * p[2] + 12 * p[3], scale * (p[1] - 4 * p[2] + 6 * p[3])])
        g1 = np.hstack([6 * p[2] - 12 * p[3], scale * (-2 * p[2] + 6 * p[3])])
        op = _StepOperator(phi[0], vecs, inv, g, g0, g1)
        if len(self._ops) > 64:
            self._ops.clear()
        self._ops[key] = op
        return op

    def end_solve(
        self, op: _StepOperator, pattern: tuple[int, ...], t_end: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For end times t_end (n,): Q (n, 2m, 2r), s (n, 2m) with x1 = Q y_pred + s, and D, d − D·ε.

        At any time x = D·(S y − ε) + d = D·S·y + (d − D·ε), with S y = (δ + e, h·(δ̇ + ė)).
        """
        k_var, k_rate, e, e_rate = self.excitation(t_end)
        m = self.m
        d_mats, d_vecs = self.contact_law(pattern, k_var, k_rate, e, e_rate)
        # (δ, h δ̇) = S y - ε
        eps = np.concatenate([e, self.h * e_rate], axis=1)
        lhs = np.eye(2 * m) - d_mats @ (self.s_obs @ op.g1)
        inv = np.linalg.inv(lhs)
        q = inv @ (d_mats @ self.s_obs)
        d_free = d_vecs - np.einsum("nij,nj->ni", d_mats, eps)
        return q, np.einsum("nij,nj->ni", inv, d_free), d_mats, d_free

    def grid(self, pattern: tuple[int, ...]) -> _GridMaps:
        """The affine map y_{j+1} = T_j y_j + c_j of every grid step in ``pattern`` (cached)."""
        cached = self._grid.get(pattern)
        if cached is None:
            op = self.operator(pattern, self.h)
            q, s, d_mats, d_free = self.end_solve(op, pattern, self.grid_t)
            s_obs = self.s_obs
            # x_j = D_j S y_j + (d_j − D_j ε_j); the step's end solve uses time t_{j+1}
            after = np.eye(2 * self.r)[None] + op.g1[None] @ q[1:]
            transition = after @ (op.e[None] + op.g0[None] @ (d_mats[:-1] @ s_obs))
            offset = np.einsum("nij,nj->ni", after, op.g[None] + np.einsum("ij,nj->ni", op.g0, d_free[:-1]))
            offset += np.einsum("ij,nj->ni", op.g1, s[1:])
            cached = _GridMaps(transition, offset)
            self._grid[pattern] = cached
        return cached

    def sub_step(
        self, pattern: tuple[int, ...], t0: float, y0: np.ndarray, x0: np.ndarray, h: float, jacobian: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """A step of arbitrary length h from t0 (for event splitting): (y1, x1, J)."""
        op = self.operator(pattern, h)
        q, s, _, _ = self.end_solve(op, pattern, np.array([t0 + h]))
        y_pred = op.apply_e(y0) + op.g + op.g0 @ x0
        x1 = q[0] @ y_pred + s[0]
        y1 = y_pred + op.g1 @ x1
        jac = None
        if jacobian:
            d0, _ = self.contact_law(pattern, *self.excitation(np.array([t0])))
            jac = (np.eye(2 * self.r) + op.g1 @ q[0]) @ (op.e + op.g0 @ (d0[0] @ self.s_obs))
        return y1, x1, jac

    # ------------------------------------------------------------ contact patterns
    def pattern_of(self, y: np.ndarray, t: float) -> tuple[int, ...]:
        """The contact pattern a state is in (moving towards, when exactly on a boundary)."""
        _, _, e, e_rate = (v[0] for v in self.excitation(np.array([t])))
        delta, rate = self.deflection(y, e, e_rate)
        out = []
        for i in range(self.m):
            if not self.nonlinear[i]:
                out.append(DRIVE)
                continue
            b = self.half_gap[i]
            d = delta[i] + 1e-12 * b * np.sign(rate[i])
            out.append(DRIVE if d > b else BACK if d < -b else GAP)
        return tuple(out)

    # ------------------------------------------------------------ one period
    def run(
        self,
        y0: np.ndarray,
        periods: int = 1,
        jacobian: bool = False,
        record: bool = False,
        each_period: Callable[[int], None] | None = None,
    ) -> _Run:
        """Integrate ``periods`` mesh periods from y0 at t = 0.

        Grid steps are applied in chunks (one matrix-vector product each) and
        checked for contact changes together; the step where one may happen is
        redone with the switch located.  Contact fractions are tallied over the
        last period, or over all of them when recording.
        """
        n_steps = self.n_steps
        n = 2 * self.r
        m = self.m
        h = self.h
        pattern = self.pattern_of(y0, 0.0)
        y = np.array(y0, dtype=float)
        jac = np.eye(n) if jacobian else None
        states = np.empty((periods * n_steps + 1, n)) if record else None
        patterns = np.empty((periods * n_steps + 1, m), dtype=int) if record else None
        if states is not None and patterns is not None:
            states[0] = y
            patterns[0] = pattern
        spent: dict[tuple[int, ...], float] = {}  # seconds in each contact pattern
        tol = 1e-12 * max(float(self.half_gap.max(initial=0.0)), 1e-12)  # switch-time polish, on δ
        any_nonlinear = bool(self.nonlinear.any())
        e_grid, erate_grid = self._grid_excitation[2], self._grid_excitation[3]
        eps_grid = np.concatenate([e_grid, h * erate_grid], axis=1)  # (n_steps + 1, 2m)
        s_obs = self.s_obs
        switches = 0
        chunk = 16
        for period in range(periods):
            if each_period is not None:
                each_period(period)
            tally = record or period == periods - 1
            if tally and not record:
                spent.clear()
            j = 0
            while j < n_steps:
                maps = self.grid(pattern)
                stop = min(n_steps, j + chunk)
                block = np.empty((stop - j + 1, n))
                block[0] = y
                for k in range(j, stop):
                    block[k - j + 1] = maps.transition[k] @ block[k - j] + maps.offset[k]
                accepted = stop - j
                if any_nonlinear:
                    z = block @ s_obs.T - eps_grid[j : stop + 1]  # (δ, h·δ̇) at the block's grid times
                    flagged = self._flag_steps(self.bounds(pattern), z[:, :m], z[:, m:])
                    if flagged.size:
                        accepted = int(flagged[0])
                if accepted:
                    if jac is not None:
                        for k in range(j, j + accepted):
                            jac = maps.transition[k] @ jac
                    if tally:
                        spent[pattern] = spent.get(pattern, 0.0) + accepted * h
                    if states is not None and patterns is not None:
                        base = period * n_steps + j
                        states[base + 1 : base + accepted + 1] = block[1 : accepted + 1]
                        patterns[base + 1 : base + accepted + 1] = pattern
                    y = block[accepted]
                    j += accepted
                    chunk = min(2 * chunk, n_steps)
                    continue
                # step j may change the contact: redo it with the switches located
                chunk = 16
                y, pattern, jac, count = self._event_step(
                    pattern, j, y, block[1] if stop > j else None, jac, spent if tally else None, tol
                )
                switches += count
                j += 1
                if states is not None and patterns is not None:
                    states[period * n_steps + j] = y
                    patterns[period * n_steps + j] = pattern
                if switches > 50 * n_steps * periods:
                    raise ConvergenceError(
                        f"contact chatter at {self.f_hz:g} Hz: more than {50 * n_steps} switches per period"
                    )
        tallied = periods if record else 1
        time_in = np.zeros((m, 3))  # seconds per mesh in DRIVE, GAP, BACK
        for key, seconds in spent.items():
            for i, c in enumerate(key):
                time_in[i, 0 if c == DRIVE else 1 if c == GAP else 2] += seconds
        return _Run(y, jac, states, patterns, time_in / (tallied * self.period), switches)

    def _flag_steps(self, bounds: tuple[np.ndarray, np.ndarray], delta: np.ndarray, slope: np.ndarray) -> np.ndarray:
        """Indices of the block's steps in which some mesh may leave its contact state (bound on the Hermite cubic)."""
        d0, d1 = delta[:-1], delta[1:]
        change = d1 - d0
        # the cubic departs from the chord by at most 4/27 of each end slope's excess over the chord
        wobble = (4 / 27) * (np.abs(slope[:-1] - change) + np.abs(slope[1:] - change))
        lower, upper = bounds
        out = (np.minimum(d0, d1) - wobble < lower) | (np.maximum(d0, d1) + wobble > upper)
        return np.flatnonzero(out.any(axis=1))

    def _event_step(
        self,
        pattern: tuple[int, ...],
        j: int,
        y: np.ndarray,
        y_full: np.ndarray | None,
        jac: np.ndarray | None,
        spent: dict[tuple[int, ...], float] | None,
        tol: float,
    ) -> tuple[np.ndarray, tuple[int, ...], np.ndarray | None, int]:
        """Grid step j from state y, split at every contact switch inside it (``y_full``: the unsplit step)."""
        t = j * self.h
        t_end = t + self.h
        x = self.hermite_data(pattern, t, y)
        switches = 0
        while True:
            rest = t_end - t
            if y_full is not None:
                y_try, jac_try = y_full, (self.grid(pattern).transition[j] if jac is not None else None)
                y_full = None
            else:
                y_try, _, jac_try = self.sub_step(pattern, t, y, x, rest, jac is not None)
            guess = self._first_event(pattern, t, y, y_try, rest)
            if guess is None:
                if jac is not None and jac_try is not None:
                    jac = jac_try @ jac
                if spent is not None:
                    spent[pattern] = spent.get(pattern, 0.0) + rest
                return y_try, pattern, jac, switches
            tau, mesh = guess
            y_sw, _, jac_sw, tau = self._locate(pattern, t, y, x, tau, mesh, jac is not None, tol, rest)
            if jac is not None and jac_sw is not None:
                jac = jac_sw @ jac
            if spent is not None:
                spent[pattern] = spent.get(pattern, 0.0) + tau
            t += tau
            y = y_sw
            pattern = self._switched(pattern, mesh, y, t)
            x = self.hermite_data(pattern, t, y)
            switches += 1
            if t_end - t <= 1e-9 * self.h:
                return y, pattern, jac, switches

    def _switched(self, pattern: tuple[int, ...], mesh: int, y: np.ndarray, t: float) -> tuple[int, ...]:
        _, _, e, e_rate = (v[0] for v in self.excitation(np.array([t])))
        _, rate = self.deflection(y, e, e_rate)
        new = list(pattern)
        c = pattern[mesh]
        if c == GAP:
            new[mesh] = DRIVE if rate[mesh] > 0 else BACK
        else:
            new[mesh] = GAP
        return tuple(new)

    def bounds(self, pattern: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper limits of δ inside a pattern, moved in by the event tolerance (±inf: no limit)."""
        cached = self._bounds.get(pattern)
        if cached is None:
            b, tol = self.half_gap, self.event_tol
            c = np.array(pattern)
            lower = np.where(c == DRIVE, b, np.where(c == GAP, -b, -np.inf)) - tol
            upper = np.where(c == BACK, -b, np.where(c == GAP, b, np.inf)) + tol
            lower[~self.nonlinear] = -np.inf
            upper[~self.nonlinear] = np.inf
            cached = (lower, upper)
            self._bounds[pattern] = cached
        return cached

    def _first_event(
        self, pattern: tuple[int, ...], t0: float, y0: np.ndarray, y1: np.ndarray, h: float | None = None
    ) -> tuple[float, int] | None:
        """(τ, mesh) of the first boundary crossing on the step's Hermite cubic of δ, or None."""
        h = self.h if h is None else h
        ex = self.excitation(np.array([t0, t0 + h]))
        d0, r0 = self.deflection(y0, ex[2][0], ex[3][0])
        d1, r1 = self.deflection(y1, ex[2][1], ex[3][1])
        sigma = np.linspace(0.0, 1.0, 9)[1:]
        # cubic Hermite basis on [0, 1]
        h00 = 2 * sigma**3 - 3 * sigma**2 + 1
        h10 = sigma**3 - 2 * sigma**2 + sigma
        h01 = -2 * sigma**3 + 3 * sigma**2
        h11 = sigma**3 - sigma**2
        curve = np.outer(h00, d0) + np.outer(h10, h * r0) + np.outer(h01, d1) + np.outer(h11, h * r1)  # (9, m)
        best: tuple[float, int] | None = None
        for i, c in enumerate(pattern):
            if not self.nonlinear[i]:
                continue
            b = self.half_gap[i]
            if c == DRIVE:
                inside = curve[:, i] - b
            elif c == BACK:
                inside = -b - curve[:, i]
            else:
                inside = np.minimum(b - curve[:, i], curve[:, i] + b)
            out = np.flatnonzero(inside < -self.event_tol[i])
            if out.size == 0:
                continue
            k = int(out[0])
            lo = 0.0 if k == 0 else float(sigma[k - 1])
            hi = float(sigma[k])
            # bisection on the cubic for the crossing in (lo, hi)
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                v = (
                    (2 * mid**3 - 3 * mid**2 + 1) * d0[i]
                    + (mid**3 - 2 * mid**2 + mid) * h * r0[i]
                    + (-2 * mid**3 + 3 * mid**2) * d1[i]
                    + (mid**3 - mid**2) * h * r1[i]
                )
                if c == DRIVE:
                    g = v - b
                elif c == BACK:
                    g = -b - v
                else:
                    g = min(b - v, v + b)
                if g < -self.event_tol[i]:
                    hi = mid
                else:
                    lo = mid
            tau = hi * h
            if best is None or tau < best[0]:
                best = (tau, i)
        return best

    def _locate(
        self,
        pattern: tuple[int, ...],
        t0: float,
        y0: np.ndarray,
        x0: np.ndarray,
        tau: float,
        mesh: int,
        jacobian: bool,
        tol: float,
        limit: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, float]:
        """Polish the switch time by secant steps on the exact sub-step; returns the state on the boundary."""
        c = pattern[mesh]
        b = self.half_gap[mesh]

        def boundary_value(y: np.ndarray, t: float) -> tuple[float, float]:
            _, _, e, e_rate = (v[0] for v in self.excitation(np.array([t])))
            delta, rate = self.deflection(y, e, e_rate)
            d, r = float(delta[mesh]), float(rate[mesh])
            if c == DRIVE:
                return d - b, r
            if c == BACK:
                return -b - d, -r
            # inside the gap: the nearer boundary
            return (b - d, -r) if d > 0 else (d + b, r)

        y1, x1, jac = self.sub_step(pattern, t0, y0, x0, tau, jacobian)
        for _ in range(3):
            value, rate = boundary_value(y1, t0 + tau)
            if abs(value) <= tol or rate == 0:
                break
            new_tau = tau - value / rate
            if not (0.0 < new_tau <= limit * (1 + 1e-9)):
                break
            tau = new_tau
            y1, x1, jac = self.sub_step(pattern, t0, y0, x0, tau, jacobian)
        return y1, x1, jac, tau


_SERIES_TERMS = 24  # |z| < 1: the terms fall below 1e-24
_SERIES_COEFFICIENTS = np.array([[1.0 / math.factorial(j + k) for k in range(6)] for j in range(_SERIES_TERMS)])


def _phi_functions(z: np.ndarray, order: int) -> list[np.ndarray]:
    """φ_0..φ_order of complex z: φ_0 = e^z, φ_{k+1}(z) = (φ_k(z) − 1/k!)/z (Taylor series near 0)."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1.0
    safe = np.where(small, 1.0, z)
    out = [np.exp(z)]
    for k in range(order):
        out.append((out[-1] - 1.0 / math.factorial(k)) / safe)
    # near 0 the recurrence cancels: sum the series Σ_j z^j/(j+k)! instead
    if small.any():
        powers = z[small, None] ** np.arange(_SERIES_TERMS)
        series = powers @ _SERIES_COEFFICIENTS[:, : order + 1]
        for k in range(order + 1):
            out[k] = out[k].copy()
            out[k][small] = series[:, k]
    return out


@dataclass(frozen=True)
class _GridMaps:
    transition: np.ndarray  # (n_steps, 2r, 2r): T_j, also the step's Jacobian
    offset: np.ndarray  # (n_steps, 2r): c_j


@dataclass
class _Run:
    state: np.ndarray
    jacobian: np.ndarray | None
    states: np.ndarray | None
    patterns: np.ndarray | None
    fractions: np.ndarray  # (m, 3): time fractions in DRIVE, GAP, BACK
    switches: int


# --------------------------------------------------------------------------- steady state
@dataclass(frozen=True)
class NonlinearSteadyState:
    """The steady state at one mesh frequency, with backlash.

    Attributes
    ----------
    f_mesh_hz : float
    history : TimeHistory
        ``period_multiple`` mesh periods (16 when not periodic) sampled at the
        integration grid, with velocities; ``mesh_force_n`` is the nonlinear force.
    period_multiple : int
        1 for an orbit of one mesh period, k = 2..8 for a subharmonic of k
        periods, 0 when no periodic orbit was found (chaos or a very slow decay);
        in a sweep, −1 where the motion grows without bound (a parametric
        instability: the point's figures are NaN).  A single
        :func:`nonlinear_steady_state` raises :class:`UnboundedMotionError` there.
    stable : bool
        Every Floquet multiplier inside the unit circle (False when not periodic).
    max_multiplier : float
        Spectral radius of the monodromy matrix (NaN when not periodic).
    loss_of_contact_fraction, back_contact_fraction : ndarray, shape (n_mesh,)
        Fraction of the record each mesh spends with its teeth apart, and on the back flank.
    static_mesh_force_n : ndarray, shape (n_mesh,)
    iterations : int
        Newton iterations plus settling periods spent.
    """

    f_mesh_hz: float
    history: TimeHistory
    period_multiple: int
    stable: bool
    max_multiplier: float
    loss_of_contact_fraction: np.ndarray
    back_contact_fraction: np.ndarray
    static_mesh_force_n: np.ndarray
    iterations: int
    state: np.ndarray = field(repr=False)
    max_mesh_force_n: np.ndarray = field(repr=False)

    def rms(self, name: str) -> float:
        """RMS of one DOF, mean removed, over the record (m)."""
        return self.history.rms(name)

    @cached_property
    def rms_m(self) -> np.ndarray:
        """RMS of every DOF, mean removed, (n_dof,)."""
        x = self.history.displacement_m
        return np.asarray(np.sqrt(np.mean((x - x.mean(axis=0)) ** 2, axis=0)))

    @cached_property
    def dte_rms_m(self) -> np.ndarray:
        """RMS of the mesh deflection δ, mean removed, per mesh."""
        d = self.history.mesh_deflection_m
        return np.asarray(np.sqrt(np.mean((d - d.mean(axis=0)) ** 2, axis=0)))

    @cached_property
    def dynamic_factor(self) -> np.ndarray:
        """Largest mesh force over the static mesh force, per mesh (NaN without load)."""
        static = self.static_mesh_force_n
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(np.abs(static) > 0, self.max_mesh_force_n / static, np.nan)

    def to_dict(self, outputs: Sequence[str] | None = None) -> dict[str, Any]:
        names = self.history.mesh_names
        return {
            "f_mesh_hz": self.f_mesh_hz,
            "period_multiple": self.period_multiple,
            "stable": self.stable,
            "max_multiplier": _finite_or_none(self.max_multiplier),
            "loss_of_contact_fraction": dict(zip(names, self.loss_of_contact_fraction.tolist(), strict=True)),
            "back_contact_fraction": dict(zip(names, self.back_contact_fraction.tolist(), strict=True)),
            "dynamic_factor": {m: _finite_or_none(v) for m, v in zip(names, self.dynamic_factor.tolist(), strict=True)},
            "iterations": self.iterations,
            "history": self.history.to_dict(outputs),
        }


def _finite_list(values: np.ndarray) -> list[float | None]:
    return [v if math.isfinite(v) else None for v in np.asarray(values, dtype=float).tolist()]


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


@dataclass
class _Solver:
    """Newton shooting with a settling fallback, for one integrator."""

    integ: _Integrator
    scale: float
    max_newton: int = 30
    settle_periods: int = 240

    def newton(
        self, y: np.ndarray, periods: int = 1, max_iter: int | None = None, halvings: int = 10
    ) -> tuple[np.ndarray, _Run, int, bool]:
        """Newton on P^periods(y) − y = 0; returns (y, its run with Jacobian, iterations, converged)."""
        eye = np.eye(len(y))
        run = self.integ.run(y, periods, jacobian=True)
        residual = run.state - y
        norm = float(np.linalg.norm(residual))
        tol = 1e-10 * self.scale
        iterations = 0
        for _ in range(self.max_newton if max_iter is None else max_iter):
            if norm <= tol:
                return y, run, iterations, True
            assert run.jacobian is not None
            try:
                step = np.linalg.solve(run.jacobian - eye, -residual)
            except np.linalg.LinAlgError:
                return y, run, iterations, False
            iterations += 1
            lam = 1.0
            for _ in range(halvings):
                y_try = y + lam * step
                run_try = self.integ.run(y_try, periods, jacobian=True)
                residual_try = run_try.state - y_try
                norm_try = float(np.linalg.norm(residual_try))
                if not math.isfinite(norm_try):
                    norm_try = math.inf
                if norm_try < (1 - 1e-4 * lam) * norm or norm_try <= tol:
                    break
                lam /= 2
            else:
                return y, run, iterations, False
            y, run, residual, norm = y_try, run_try, residual_try, norm_try
        return y, run, iterations, norm <= tol

    def steady_state(self, y_start: np.ndarray) -> tuple[np.ndarray, int, bool, float, int]:
        """(start state, period multiple (0: none), stable, spectral radius, iterations)."""
        y, run, iterations, ok = self.newton(y_start)
        if ok:
            radius = _spectral_radius(run.jacobian)
            if radius < 1.0:
                return y, 1, True, radius, iterations
        # Settle by integrating forward from where we started, Newton from the settled state while the
        # motion still closes in on an orbit (in the basin of an attracting orbit Newton takes a few
        # iterations, settling hundreds of periods); stop when it no longer closes in (chaos, or a
        # quasi-periodic motion).
        y = np.array(y_start, dtype=float)
        history = [y]
        spent = iterations
        tol_periodic = 1e-6 * self.scale
        returns: list[float] = []
        chunk = 12
        while spent < self.settle_periods:
            for _ in range(chunk):
                y = self.integ.run(y).state
                history.append(y)
                # A bounded motion with backlash stays within a few static deflections or gaps.
                if not np.all(np.isfinite(y)) or float(np.linalg.norm(y)) > 1e3 * self.scale:
                    raise UnboundedMotionError(
                        f"the motion at {self.integ.f_hz:g} Hz grows without bound (beyond 1000 times the static "
                        "deflection and backlash): parametrically unstable there, see floquet_stability"
                    )
            spent += chunk
            history = history[-(MAX_PERIOD_MULTIPLE + 1) :]
            distances = [
                float(np.linalg.norm(history[-1] - history[-1 - k])) for k in range(1, MAX_PERIOD_MULTIPLE + 1)
            ]
            k = int(np.argmin(distances)) + 1
            returns.append(distances[k - 1])
            closing = len(returns) == 1 or returns[-1] < 0.7 * returns[-2] or returns[-1] <= tol_periodic
            if closing:
                y_k, run_k, used, ok_k = self.newton(history[-1], periods=k, max_iter=5, halvings=3)
                spent += used * k
                if ok_k:
                    radius = _spectral_radius(run_k.jacobian)
                    if radius < 1.0:
                        return y_k, k, True, radius, spent
            if len(returns) >= 4 and returns[-1] > 0.8 * returns[-4]:
                if returns[-1] > 4 * returns[-4] and returns[-2] > returns[-3] > returns[-4]:
                    continue  # still growing: let it show whether it is bounded
                break
        if len(returns) >= 4 and returns[-1] > 4 * returns[-4] and returns[-2] > returns[-3] > returns[-4]:
            raise UnboundedMotionError(
                f"the motion at {self.integ.f_hz:g} Hz keeps growing: parametrically unstable there, "
                "see floquet_stability"
            )
        return y, 0, False, math.nan, spent


class UnboundedMotionError(ConvergenceError):
    """The motion grows without bound (a parametric instability): there is no steady state."""


def _spectral_radius(jacobian: np.ndarray | None) -> float:
    assert jacobian is not None
    return float(np.abs(np.linalg.eigvals(jacobian)).max())


def _static_state(integ: _Integrator) -> np.ndarray:
    """Static equilibrium with every mesh on its drive flank (the linear static load plus b/2 of travel)."""
    eta = np.linalg.solve(integ.full_contact_stiffness, integ.load + integ.u.T @ (integ.k_mean * integ.half_gap))
    return np.concatenate([eta, np.zeros(integ.r)])


def _check_steps(steps_per_period: int) -> int:
    if (
        isinstance(steps_per_period, bool)
        or not isinstance(steps_per_period, (int, np.integer))
        or not (16 <= steps_per_period <= 4096)
    ):
        raise ModelError(
            f"steps_per_period must be an integer from 16 to 4096, got {steps_per_period!r}",
            field="steps_per_period",
            value=steps_per_period,
        )
    return int(steps_per_period)


def _check_damped(system: GearSystem) -> None:
    if not system.damping_ratio > 0:
        raise ModelError(
            "a nonlinear steady state needs damping: damping_ratio must be > 0",
            field="damping_ratio",
            value=system.damping_ratio,
        )


def _state_scale(integ: _Integrator, y_static: np.ndarray) -> float:
    te = float(np.abs(integ.te).sum(axis=1).max(initial=0.0)) * 2
    travel = max(float(np.abs(integ.u).max()), 1e-300)
    return float(np.linalg.norm(y_static)) + (te + float(integ.half_gap.max(initial=0.0))) / travel + 1e-300


def _record(
    integ: _Integrator,
    y0: np.ndarray,
    periods: int,
    method: str = "shooting",
    stride: int = 1,
    include_end: bool = False,
    each_period: Callable[[int], None] | None = None,
) -> tuple[TimeHistory, _Run]:
    """Sample ``periods`` periods from y0 on the integration grid (every ``stride``-th grid point)."""
    run = integ.run(y0, periods, record=True, each_period=each_period)
    assert run.states is not None
    n = periods * integ.n_steps + (1 if include_end else 0)
    keep = np.arange(0, n, stride)
    states = run.states[keep]
    t = keep * integ.h
    k_var, _, e, _e_rate = integ.excitation(t % integ.period)
    eta = states[:, : integ.r]
    eta_rate = integ.w_s * states[:, integ.r :]
    x = eta @ integ.basis.T
    v = eta_rate @ integ.basis.T
    delta = eta @ integ.u.T - e
    force = (integ.k_mean + k_var) * _contact_deflection(delta, integ.half_gap)
    history = TimeHistory(
        t_s=t,
        dof_names=integ.system.dof_names,
        mesh_names=integ.system.mesh_names,
        displacement_m=x,
        mesh_deflection_m=delta,
        mesh_force_n=force,
        f_mesh_hz=integ.f_hz,
        method=method,
        velocity_m_per_s=v,
    )
    return history, run


def _contact_deflection(delta: np.ndarray, half_gap: np.ndarray) -> np.ndarray:
    """δ − b/2, 0 or δ + b/2: the deflection the teeth actually carry."""
    return np.where(delta > half_gap, delta - half_gap, np.where(delta < -half_gap, delta + half_gap, 0.0))


def _max_force(integ: _Integrator, history: TimeHistory) -> np.ndarray:
    """Largest mesh force: the largest sample, refined on a dense Hermite interpolant around it."""
    f = history.mesh_force_n
    t = history.t_s
    n = len(t)
    best = f.max(axis=0)
    delta = history.mesh_deflection_m
    # slopes of the force: k̇·g + k·δ̇ where the teeth touch
    assert history.velocity_m_per_s is not None
    k_var, k_rate, _e, e_rate = integ.excitation(t % integ.period)
    delta_rate = history.velocity_m_per_s @ integ.system.assembly.mesh_vectors.T - e_rate
    touching = np.abs(delta) > integ.half_gap
    slope = np.where(
        touching, k_rate * _contact_deflection(delta, integ.half_gap) + (integ.k_mean + k_var) * delta_rate, 0
    )
    sigma = np.linspace(0, 1, 33)
    h00 = 2 * sigma**3 - 3 * sigma**2 + 1
    h10 = sigma**3 - 2 * sigma**2 + sigma
    h01 = -2 * sigma**3 + 3 * sigma**2
    h11 = sigma**3 - sigma**2
    for i in range(f.shape[1]):
        j = int(np.argmax(f[:, i]))
        for a_idx, b_idx in ((j - 1) % n, j), (j, (j + 1) % n):
            dense = (
                h00 * f[a_idx, i]
                + h10 * integ.h * slope[a_idx, i]
                + h01 * f[b_idx, i]
                + h11 * integ.h * slope[b_idx, i]
            )
            best[i] = max(best[i], float(dense.max()))
    return np.asarray(best)


def _solution(
    integ: _Integrator,
    y0: np.ndarray,
    multiple: int,
    stable: bool,
    radius: float,
    iterations: int,
    static_force: np.ndarray,
) -> NonlinearSteadyState:
    periods = multiple if multiple > 0 else 16
    history, run = _record(integ, y0, periods)
    fractions = run.fractions
    return NonlinearSteadyState(
        f_mesh_hz=integ.f_hz,
        history=history,
        period_multiple=multiple,
        stable=stable,
        max_multiplier=radius,
        loss_of_contact_fraction=fractions[:, 1],
        back_contact_fraction=fractions[:, 2],
        static_mesh_force_n=static_force,
        iterations=iterations,
        state=y0,
        max_mesh_force_n=_max_force(integ, history),
    )


def nonlinear_steady_state(
    system: GearSystem,
    f_mesh_hz: float,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    initial_state: np.ndarray | None = None,
) -> NonlinearSteadyState:
    """The steady state at one mesh frequency with tooth separation and backlash.

    Newton shooting from ``initial_state`` (a previous solution's ``state``) or
    from the static equilibrium; when that fails or finds an unstable orbit,
    the motion is integrated forward until it settles.  See the module
    docstring for the method.

    Parameters
    ----------
    system : GearSystem
        Meshes with ``backlash_m`` > 0 can separate; ``damping_ratio`` must be > 0.
    f_mesh_hz : float
    steps_per_period : int
        Integration steps per mesh period (16 to 4096).
    initial_state : ndarray, optional
        The ``state`` of a nearby solution, to continue from it.

    Returns
    -------
    NonlinearSteadyState

    Examples
    --------
    A lightly loaded stage with 40 µm of backlash separates near a mesh resonance:

    >>> import helidyn
    >>> stage = helidyn.reference_stage().with_input_torque(50.0)
    >>> stage = stage.with_meshes(backlash_m=40e-6)
    >>> s = helidyn.nonlinear_steady_state(stage, 2600.0)
    >>> bool(s.loss_of_contact_fraction.max() > 0)
    True
    """
    f_hz = float(as_frequencies(f_mesh_hz, "f_mesh_hz")[0])
    steps = _check_steps(steps_per_period)
    _check_damped(system)
    integ = _Integrator(system, f_hz, steps)
    y_static = _static_state(integ)
    start = y_static if initial_state is None else _checked_state(initial_state, integ)
    solver = _Solver(integ, _state_scale(integ, y_static))
    y0, multiple, stable, radius, iterations = solver.steady_state(start)
    return _solution(integ, y0, multiple, stable, radius, iterations, static_response(system).mesh_force_n)


def _unbounded(integ: _Integrator, static_force: np.ndarray) -> NonlinearSteadyState:
    """A sweep point without a steady state: NaN figures, ``period_multiple`` −1."""
    nan_mesh = np.full(integ.m, np.nan)
    empty = np.empty((0, integ.system.assembly.n_dof))
    history = TimeHistory(
        t_s=np.empty(0),
        dof_names=integ.system.dof_names,
        mesh_names=integ.system.mesh_names,
        displacement_m=empty,
        mesh_deflection_m=np.empty((0, integ.m)),
        mesh_force_n=np.empty((0, integ.m)),
        f_mesh_hz=integ.f_hz,
        method="shooting",
        velocity_m_per_s=empty,
    )
    solution = NonlinearSteadyState(
        f_mesh_hz=integ.f_hz,
        history=history,
        period_multiple=-1,
        stable=False,
        max_multiplier=math.inf,
        loss_of_contact_fraction=nan_mesh,
        back_contact_fraction=nan_mesh,
        static_mesh_force_n=static_force,
        iterations=0,
        state=np.full(2 * integ.r, np.nan),
        max_mesh_force_n=nan_mesh,
    )
    # the cached figures of an empty record are NaN too
    object.__setattr__(solution, "rms_m", np.full(integ.system.assembly.n_dof, np.nan))
    object.__setattr__(solution, "dte_rms_m", nan_mesh)
    return solution


def _checked_state(state: np.ndarray, integ: _Integrator) -> np.ndarray:
    y = np.asarray(state, dtype=float)
    if y.shape != (2 * integ.r,) or not np.all(np.isfinite(y)):
        raise ModelError(
            f"initial_state must be the state of a solution of this system ({2 * integ.r} finite values)",
            field="initial_state",
            value=None,
        )
    return y


# --------------------------------------------------------------------------- sweeps
@dataclass(frozen=True)
class NonlinearBranch:
    """One sweep direction, stored in ascending frequency (``order`` gives the sweep's order).

    Arrays are (n_f, n_dof) or (n_f, n_mesh) or (n_f,), like those of
    :class:`~helidyn.ForcedResponse`.
    """

    direction: str
    frequency_hz: np.ndarray
    rms_m: np.ndarray
    dte_rms_m: np.ndarray
    max_mesh_force_n: np.ndarray
    dynamic_factor: np.ndarray
    loss_of_contact_fraction: np.ndarray
    back_contact_fraction: np.ndarray
    period_multiple: np.ndarray
    stable: np.ndarray
    max_multiplier: np.ndarray


@dataclass(frozen=True)
class NonlinearSweep:
    """Steady states over mesh frequency, swept up and/or down with continuation.

    Attributes
    ----------
    frequency_hz : ndarray
        Ascending.
    branches : dict
        ``"up"`` and/or ``"down"`` -> :class:`NonlinearBranch`.
    static_mesh_force_n : ndarray, shape (n_mesh,)
    """

    system: GearSystem = field(repr=False)
    frequency_hz: np.ndarray
    branches: dict[str, NonlinearBranch]
    static_mesh_force_n: np.ndarray
    steps_per_period: int

    @property
    def dof_names(self) -> tuple[str, ...]:
        return self.system.dof_names

    @property
    def mesh_names(self) -> tuple[str, ...]:
        return self.system.mesh_names

    def rms(self, name: str, direction: str = "up") -> np.ndarray:
        """RMS of one DOF on one branch (m), ascending frequency."""
        return np.asarray(self._branch(direction).rms_m[:, self.system.dof_index(name)])

    def _branch(self, direction: str) -> NonlinearBranch:
        try:
            return self.branches[direction]
        except KeyError:
            raise ModelError(
                f"no {direction!r} branch; this sweep has {', '.join(self.branches)}",
                field="direction",
                value=direction,
            ) from None

    def hysteresis(self, name: str, rtol: float = 0.05) -> np.ndarray:
        """Frequencies where the up and down branches differ in the RMS of ``name`` by more than ``rtol``.

        Differences below 1e-9 of the largest RMS of any DOF are round-off (y2 and wy2 of a symmetric
        stage), not hysteresis.
        """
        up, down = self.rms(name, "up"), self.rms(name, "down")
        largest = max(float(np.nanmax(b.rms_m, initial=0.0)) for b in self.branches.values())
        floor = 1e-9 * max(largest, 1e-300)
        with np.errstate(invalid="ignore"):
            differ = np.abs(up - down) > rtol * np.maximum(np.maximum(up, down), floor)
        return np.asarray(self.frequency_hz[differ])

    def to_dict(self, outputs: Sequence[str] | None = None) -> dict[str, Any]:
        """JSON form: per branch the RMS of ``outputs`` and per-mesh contact figures."""
        indices = dof_indices(self.system, outputs)
        meshes = self.mesh_names

        def per_mesh(values: np.ndarray) -> dict[str, list[float | None]]:
            return {m: [v if math.isfinite(v) else None for v in values[:, i].tolist()] for i, m in enumerate(meshes)}

        return {
            "frequency_hz": self.frequency_hz.tolist(),
            "steps_per_period": self.steps_per_period,
            "static_mesh_force_n": dict(zip(meshes, self.static_mesh_force_n.tolist(), strict=True)),
            "branches": {
                name: {
                    "rms_m": {self.dof_names[i]: _finite_list(b.rms_m[:, i]) for i in indices},
                    "dte_rms_m": per_mesh(b.dte_rms_m),
                    "dynamic_factor": per_mesh(b.dynamic_factor),
                    "loss_of_contact_fraction": per_mesh(b.loss_of_contact_fraction),
                    "back_contact_fraction": per_mesh(b.back_contact_fraction),
                    "period_multiple": b.period_multiple.tolist(),
                    "stable": b.stable.tolist(),
                    "max_multiplier": _finite_list(b.max_multiplier),
                }
                for name, b in self.branches.items()
            },
        }


def nonlinear_sweep(
    system: GearSystem,
    frequencies_hz: Sequence[float] | np.ndarray,
    directions: Sequence[str] = DIRECTIONS,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    progress: ProgressCallback | None = None,
) -> NonlinearSweep:
    """Steady states with backlash over mesh frequency, each continued from the previous one.

    Sweeping up and down follows different branches where solutions coexist;
    the jumps between them show where a branch ends.

    Parameters
    ----------
    system : GearSystem
    frequencies_hz : sequence of float
        Sorted into ascending order; "up" visits them in that order, "down" in reverse.
    directions : sequence of {"up", "down"}
    steps_per_period : int
    progress : callable, optional
        ``progress(done, total)`` after each point (it may raise to stop the sweep).

    Returns
    -------
    NonlinearSweep

    Examples
    --------
    >>> import helidyn, numpy as np
    >>> stage = helidyn.reference_stage().with_input_torque(50.0).with_meshes(backlash_m=40e-6)
    >>> sweep = helidyn.nonlinear_sweep(stage, np.linspace(2000, 3400, 8))
    >>> sorted(sweep.branches)
    ['down', 'up']
    """
    freqs = np.sort(as_frequencies(frequencies_hz))
    steps = _check_steps(steps_per_period)
    _check_damped(system)
    wanted = list(dict.fromkeys(directions))
    if not wanted or any(d not in DIRECTIONS for d in wanted):
        raise ModelError(
            f"directions must be a non-empty list of 'up' and 'down', got {list(directions)!r}",
            field="directions",
            value=list(directions),
        )
    static_force = static_response(system).mesh_force_n
    modes: dict[tuple[int, ...], tuple[np.ndarray, ...]] = {}  # per contact pattern, whatever the frequency
    total = len(freqs) * len(wanted)
    done = 0
    branches: dict[str, NonlinearBranch] = {}
    for direction in wanted:
        order = np.arange(len(freqs)) if direction == "up" else np.arange(len(freqs))[::-1]
        results: dict[int, NonlinearSteadyState] = {}
        state: np.ndarray | None = None
        for i in order:
            integ = _Integrator(system, float(freqs[i]), steps, modes)
            y_static = _static_state(integ)
            solver = _Solver(integ, _state_scale(integ, y_static))
            try:
                y0, multiple, stable, radius, iterations = solver.steady_state(y_static if state is None else state)
            except UnboundedMotionError:
                results[int(i)] = _unbounded(integ, static_force)
                state = None  # the next point starts again from rest
            else:
                results[int(i)] = _solution(integ, y0, multiple, stable, radius, iterations, static_force)
                state = y0
            done += 1
            if progress is not None:
                progress(done, total)
        ordered = [results[i] for i in range(len(freqs))]
        branches[direction] = NonlinearBranch(
            direction=direction,
            frequency_hz=freqs,
            rms_m=np.array([r.rms_m for r in ordered]),
            dte_rms_m=np.array([r.dte_rms_m for r in ordered]),
            max_mesh_force_n=np.array([r.max_mesh_force_n for r in ordered]),
            dynamic_factor=np.array([r.dynamic_factor for r in ordered]),
            loss_of_contact_fraction=np.array([r.loss_of_contact_fraction for r in ordered]),
            back_contact_fraction=np.array([r.back_contact_fraction for r in ordered]),
            period_multiple=np.array([r.period_multiple for r in ordered], dtype=int),
            stable=np.array([r.stable for r in ordered], dtype=bool),
            max_multiplier=np.array([r.max_multiplier for r in ordered]),
        )
    return NonlinearSweep(system, freqs, branches, static_force, steps)


# --------------------------------------------------------------------------- simulate() with backlash
def simulate_backlash(
    system: GearSystem,
    f_hz: float,
    periods: int | None,
    method: str,
    samples_per_period: int,
    initial_state: tuple[np.ndarray, np.ndarray] | None,
    steps_per_period: int | None,
    progress: Callable[[float], None] | None = None,
) -> TimeHistory:
    """:func:`helidyn.simulate` for a system with backlash (see there); ``progress(fraction)``."""
    _check_damped(system)
    wanted = DEFAULT_STEPS_PER_PERIOD if steps_per_period is None else _check_steps(steps_per_period)
    stride = max(1, math.ceil(wanted / samples_per_period))
    integ = _Integrator(system, f_hz, samples_per_period * stride)
    y_static = _static_state(integ)
    if method == "shooting":
        solver = _Solver(integ, _state_scale(integ, y_static))
        y0, *_ = solver.steady_state(y_static)
        if progress is not None:
            progress(0.9)
        history, _ = _record(integ, y0, periods or 1, "shooting", stride)
        return history
    if initial_state is None:
        y0 = y_static
    else:
        x0, v0 = (np.asarray(part, dtype=float) for part in initial_state)
        n = system.assembly.n_dof
        if x0.shape != (n,) or v0.shape != (n,) or not (np.all(np.isfinite(x0)) and np.all(np.isfinite(v0))):
            raise ModelError(
                f"initial_state must be two finite arrays of {n} values", field="initial_state", value=None
            )
        projector = integ.basis.T * system.assembly.mass_diag  # η = Bᵀ M x
        y0 = np.concatenate([projector @ x0, projector @ v0 / integ.w_s])
    if periods is None:
        raise ModelError("periods must be given for a transient", field="periods", value=None)  # simulate() sets it
    total = periods

    def each_period(done: int) -> None:
        if progress is not None:
            progress(done / total)

    history, _ = _record(integ, y0, periods, "transient", stride, include_end=True, each_period=each_period)
    return history
