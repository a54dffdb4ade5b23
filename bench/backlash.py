"""Benchmark: nonlinear steady states with backlash (targets: one point <= 0.5 s, 200-point up/down sweep <= 60 s).

Run: ``python bench/backlash.py [--points 200]``.  The stage is the reference stage at 50 N·m
input torque with 40 µm of backlash on both meshes, so that the teeth part over roughly
2.2–2.8 kHz (and coexisting solutions appear there).

* single points: ``nonlinear_steady_state`` from the static equilibrium (no continuation) at
  frequencies in and out of the separation range; median and the slowest;
* sweep: ``nonlinear_sweep`` over 500–5000 Hz, up and down with continuation; total time, the
  slowest points, how many points are not period-1 and the hysteresis interval.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import repeat, summary

import helidyn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    args = parser.parse_args()
    stage = helidyn.reference_stage().with_input_torque(50.0).with_meshes(backlash_m=40e-6)
    helidyn.nonlinear_steady_state(stage, 1000.0)  # warm-up

    print("backlash: reference stage, 50 N·m per input, 40 µm backlash per mesh, 128 steps per period")
    worst = 0.0
    medians = []
    for f_hz in (1000.0, 2000.0, 2400.0, 2600.0, 2800.0, 4000.0):
        times = repeat(lambda f=f_hz: helidyn.nonlinear_steady_state(stage, f), 3)
        point = helidyn.nonlinear_steady_state(stage, f_hz)
        worst = max(worst, statistics.median(times))
        medians.append(statistics.median(times))
        print(
            f"  one point at {f_hz:6.0f} Hz from rest: {summary(times)}; "
            f"period x{point.period_multiple}, out of contact {point.loss_of_contact_fraction.max():.0%}"
        )
    print(f"  single point: median of medians {statistics.median(medians) * 1e3:.0f} ms, slowest {worst * 1e3:.0f} ms")

    freqs = np.linspace(500.0, 5000.0, args.points)
    stamps: list[float] = []
    started = time.perf_counter()
    sweep = helidyn.nonlinear_sweep(stage, freqs, progress=lambda done, total: stamps.append(time.perf_counter()))
    elapsed = time.perf_counter() - started
    per_point = np.diff([started, *stamps])
    print(
        f"  sweep of {args.points} points up and down: {elapsed:.1f} s "
        f"({elapsed / (2 * args.points) * 1e3:.0f} ms/point)"
    )
    print(f"    slowest points: {', '.join(f'{v:.2f}' for v in np.sort(per_point)[-5:])} s")
    for name, branch in sweep.branches.items():
        odd = int(np.sum(branch.period_multiple != 1))
        print(
            f"    {name}: {odd} points not period-1, "
            f"largest loss of contact {branch.loss_of_contact_fraction.max():.0%}"
        )
    loop = sweep.hysteresis("z2")
    if loop.size:
        print(f"    up and down differ (z2, > 5 %) at {loop.size} points in {loop.min():.0f}-{loop.max():.0f} Hz")
    print(f"  load average {os.getloadavg()[0]:.1f}")
    ok_point = worst <= 0.5
    ok_sweep = elapsed <= 60.0 * args.points / 200
    print(
        f"  targets: one point <= 0.5 s {'met' if ok_point else 'NOT met'}; "
        f"sweep <= 60 s {'met' if ok_sweep else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
