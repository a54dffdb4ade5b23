"""Benchmark: a 200 x 100 Floquet stability map of the reference stage (target <= 2 s).

Run: ``python bench/stability.py``.  The grid is 200 mesh frequencies over 500-10000 Hz (where
the stage's tongues lie: 2·fn/k and fi + fj of its mesh modes) by 100 values of ka/km over
0.005-0.5.  Prints the median of a few runs, the unstable fraction and the load average.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

import helidyn


def main() -> None:
    stage = helidyn.reference_stage()
    frequencies = np.linspace(500.0, 10000.0, 200)
    ratios = np.linspace(0.005, 0.5, 100)
    helidyn.floquet_stability(stage, frequencies[:10], ratios[:5])  # warm-up
    times = []
    result = None
    for _ in range(3):
        started = time.perf_counter()
        result = helidyn.floquet_stability(stage, frequencies, ratios)
        times.append(time.perf_counter() - started)
    assert result is not None
    median = statistics.median(times)
    print("Floquet stability map, reference stage, 200 frequencies x 100 ka/km values")
    print(
        f"  median {median:.2f} s over {len(times)} runs (min {min(times):.2f} s); "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print(f"  unstable cells: {int(result.unstable.sum())} of {result.unstable.size}; tongues at ka/km = 0.5:")
    for tongue in result.tongues():
        if tongue.ka_over_km == ratios[-1]:
            print(f"    {tongue.f_low_hz:.0f}-{tongue.f_high_hz:.0f} Hz near {tongue.origin}")
    print(f"  target <= 2 s: {'met' if median <= 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
