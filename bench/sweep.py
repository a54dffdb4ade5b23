"""Benchmark: a 1000-point harmonic-balance sweep against time integration.

Run: ``python bench/sweep.py`` (or ``make bench``).

* The reference stage, 1000 mesh frequencies over 10-5000 Hz, all 18 DOF RMS
  converged to 1e-8 (automatic harmonic count); target median <= 10 ms.  The
  convergence is checked against a fixed 32-harmonic solution.
* Per-point time integration at a few frequencies, at the same accuracy, for
  both of ``simulate``'s methods: ``transient`` (integrate from the static state
  until the slowest mode has decayed by 1e-8, as the seed document's
  Runge-Kutta sweep does) and ``shooting`` (one period of the monodromy
  matrix).  Prints the per-point ratio to harmonic balance (target >= 10,000x).
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from _timing import repeat, summary  # the script's own folder is on sys.path

import helidyn

FREQUENCIES = np.linspace(10.0, 5000.0, 1000)
SIM_FREQUENCIES = (600.0, 2160.0, 4500.0)


def max_relative_error(rms: np.ndarray, reference: np.ndarray) -> float:
    mask = reference > 1e-6 * reference.max(axis=-1, keepdims=True)
    return float((np.abs(rms - reference)[mask] / reference[mask]).max())


def main() -> None:
    stage = helidyn.reference_stage().with_asymmetry(0.1)
    data = stage.to_dict()
    helidyn.forced_response(stage, FREQUENCIES)  # warm-up
    hot = repeat(lambda: helidyn.forced_response(stage, FREQUENCIES), 40)
    cold = repeat(lambda: helidyn.forced_response(helidyn.GearSystem.from_dict(data), FREQUENCIES), 20)
    result = helidyn.forced_response(stage, FREQUENCIES)
    exact = helidyn.forced_response(stage, FREQUENCIES, harmonics=32)
    error = max_relative_error(result.rms_m, exact.rms_m)
    counts = np.bincount(result.harmonics)
    used = ", ".join(f"{h}: {n}" for h, n in enumerate(counts) if n)

    print("harmonic-balance sweep, reference stage with e = 0.1, 1000 points 10-5000 Hz, 18 DOF, tol 1e-8")
    print(f"  sweep on a built system:           {summary(hot, 'ms')}")
    print(f"  from JSON dict (incl. eigen-solve): {summary(cold, 'ms')}")
    print(f"  harmonics used (count: points): {used}")
    print(f"  max relative RMS error vs 32 harmonics (DOFs above 1e-6 of the largest): {error:.2e}")
    per_point_hb = statistics.median(hot) / FREQUENCIES.size
    median = statistics.median(hot) * 1e3
    print(f"  target <= 10 ms: {'met' if median <= 10.0 else 'NOT met'} ({median:.2f} ms)")

    print("\ntime integration per point (DOP853, rtol 1e-10), same stage")
    for method in ("shooting", "transient"):
        times = []
        errors = []
        for f_hz in SIM_FREQUENCIES:
            start = time.perf_counter()
            if method == "transient":
                history = helidyn.simulate(stage, f_hz, method="transient", samples_per_period=64)
                n = 64
                window = history.displacement_m[-n:]
            else:
                history = helidyn.simulate(stage, f_hz, method="shooting")
                window = history.displacement_m
            times.append(time.perf_counter() - start)
            rms = np.sqrt(((window - window.mean(axis=0)) ** 2).mean(axis=0))
            hb = helidyn.forced_response(stage, [f_hz]).rms_m[0]
            errors.append(max_relative_error(rms[None, :], hb[None, :]))
        med = statistics.median(times)
        ratio = med / per_point_hb
        print(
            f"  {method:<9}: median {med:.3f} s per point over {list(SIM_FREQUENCIES)} Hz; "
            f"RMS agrees with harmonic balance to {max(errors):.1e}; ratio to harmonic balance {ratio:,.0f}x "
            f"(target >= 10,000x: {'met' if ratio >= 1e4 else 'NOT met'})"
        )


if __name__ == "__main__":
    main()
