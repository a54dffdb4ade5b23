"""Benchmark: modal analysis of the reference stage (target: median <= 0.5 ms).

Run: ``python bench/modes.py`` (or ``make bench``).  Prints medians of
* modal_analysis on a validated system, eigen-solve included (a new system each run);
* the same with the system built from its JSON dict inside the timer.
"""

from __future__ import annotations

import statistics

from _timing import repeat, summary  # the script's own folder is on sys.path

import helidyn

REPEATS = 2000


def main() -> None:
    data = helidyn.reference_stage().to_dict()
    helidyn.modal_analysis(helidyn.GearSystem.from_dict(data))  # warm-up
    systems: list[helidyn.GearSystem] = []

    def new_system() -> None:
        systems[:] = [helidyn.GearSystem.from_dict(data)]  # keep one: a growing heap slows the collector

    def analyse_latest() -> None:
        helidyn.modal_analysis(systems[-1])

    modal = repeat(analyse_latest, REPEATS, setup=new_system)
    full = repeat(lambda: helidyn.modal_analysis(helidyn.GearSystem.from_dict(data)), REPEATS // 2)
    print("modal analysis, reference stage (18 DOF)")
    print(f"  modal_analysis(system), eigen-solve included: {summary(modal, 'ms')}")
    print(f"  from JSON dict (validate + assemble + modal):  {summary(full, 'ms')}")
    median = statistics.median(modal) * 1e3
    print(f"  target <= 0.5 ms: {'met' if median <= 0.5 else 'NOT met'} ({median:.3f} ms)")


if __name__ == "__main__":
    main()
