"""A deliberately plain Hill's method, for cross-checking the fast solver.

Dense, in physical coordinates, two-sided harmonics -H..H, the free rotation
removed by the same elastic basis the time integrator uses.  Slow and simple.
"""

from __future__ import annotations

import numpy as np

import helidyn
from helidyn.simulate import damping_matrix


def dense_hill(system: helidyn.GearSystem, f_hz: float, n_harmonics: int) -> np.ndarray:
    """Two-sided DOF coefficients c_h, h = -H..H, shape (2H+1, n_dof)."""
    a = system.assembly
    b = a.elastic_basis
    r = b.shape[1]
    w = 2 * np.pi * f_hz
    k_mean = b.T @ a.stiffness_matrix @ b
    c = b.T @ damping_matrix(system) @ b
    u = a.mesh_vectors @ b  # (n_mesh, r)
    ka, phk = a.stiffness_amplitude, a.stiffness_phase_rad
    te = a.te_coefficients  # (n_mesh, P+1): e(t) = 2 Re Σ_p c_p e^{ipωt}
    # k(t) = km + ka sin(wt + phk): coefficient of e^{+iwt} is ka e^{i phk} / 2i.
    kp = ka * np.exp(1j * phk) / 2j
    km = a.mean_stiffness

    def e_coefficient(p: int) -> np.ndarray:
        if p == 0 or abs(p) >= te.shape[1]:
            return np.zeros(te.shape[0], dtype=complex)
        return te[:, p] if p > 0 else np.conj(te[:, -p])

    n_h = 2 * n_harmonics + 1
    big = np.zeros((n_h * r, n_h * r), dtype=complex)
    rhs = np.zeros(n_h * r, dtype=complex)

    def block(i: int) -> slice:
        return slice(i * r, (i + 1) * r)

    for i, h in enumerate(range(-n_harmonics, n_harmonics + 1)):
        big[block(i), block(i)] = k_mean - (h * w) ** 2 * np.eye(r) + 1j * h * w * c
        for j, p in ((i - 1, 1), (i + 1, -1)):  # harmonic h gets k_p * x_{h-p}
            if 0 <= j < n_h:
                coeff = kp if p == 1 else np.conj(kp)
                big[block(i), block(j)] += (u.T * coeff) @ u
        # forcing: F0 at h = 0 and k(t) e(t) V, harmonic by harmonic
        ke = km * e_coefficient(h) + kp * e_coefficient(h - 1) + np.conj(kp) * e_coefficient(h + 1)
        rhs[block(i)] += u.T @ ke
        if h == 0:
            rhs[block(i)] += b.T @ a.static_load
    eta = np.linalg.solve(big, rhs).reshape(n_h, r)
    return eta @ b.T
