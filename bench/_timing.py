"""Small timing helpers shared by the benchmarks (medians, not means: the machines are shared)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


def repeat(function: Callable[[], Any], repeats: int, setup: Callable[[], Any] | None = None) -> list[float]:
    """Wall-clock seconds of ``function`` over ``repeats`` runs (``setup`` is not timed)."""
    times = []
    for _ in range(repeats):
        if setup is not None:
            setup()
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return times


def summary(times: list[float], unit: str = "ms") -> str:
    scale = {"ms": 1e3, "us": 1e6, "s": 1.0}[unit]
    ordered = sorted(times)
    p90 = ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]
    return (
        f"median {statistics.median(times) * scale:.3f} {unit}, min {ordered[0] * scale:.3f} {unit}, "
        f"p90 {p90 * scale:.3f} {unit} ({len(times)} runs)"
    )
