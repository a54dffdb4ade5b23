"""Batch-job throughput: the local process pool, then a 2-worker Dask LocalCluster.

Run: ``python bench/batch.py [--cases 10000] [--dask-cases 10000] [--workers N] [--no-dask]``.

Each case is a random variant of the reference stage (asymmetry, helix angle, mesh stiffness,
y support) with modes, a 200-point sweep of z2, u2, y2, wy2 and its peaks (max RMS per output
and its frequency, max dynamic factor per mesh): the job of the batch issue.  Prints the wall
time, cases/s and the load average (the machine may be shared), and checks a few cases against
direct ``run_case`` calls.  Target: 10,000 cases in <= 60 s with the local executor on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")  # as in the workers: one BLAS thread (set before numpy loads)

from helidyn.batch import (  # noqa: E402  (after the environment)
    BatchExecutor,
    DaskExecutor,
    JobSpec,
    LocalExecutor,
    machine_workers,
    run_case,
    run_job,
)


def spec(n: int) -> JobSpec:
    return JobSpec.from_dict(
        {
            "random": {
                "n": n,
                "seed": 1,
                "ranges": {
                    "asymmetry": [0.0, 0.3],
                    "helix_angle_deg": [15.0, 35.0],
                    "mean_stiffness_n_per_m": [1.5e8, 2.5e8],
                    "support_stiffness_n_per_m.y": [1.5e8, 2.5e8],
                },
            },
            "analyses": {
                "modes": True,
                "sweep": {"f_min_hz": 10.0, "f_max_hz": 5000.0, "n_points": 200, "outputs": ["z2", "u2", "y2", "wy2"]},
                "peaks": True,
                "dynamic_factor": True,
            },
        }
    )


def load() -> str:
    try:
        return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "load average unknown"


def cpu_per_case(job: JobSpec, count: int = 200) -> float:
    """CPU seconds per case in this process (one BLAS thread): what an idle core would do."""
    for i in range(10):
        run_case(job.base, job.case(i), job.analyses)
    started = time.process_time()
    for i in range(count):
        run_case(job.base, job.case(i % job.total), job.analyses)
    return (time.process_time() - started) / count


def measure(name: str, executor: BatchExecutor, job: JobSpec) -> dict[str, Any]:
    run_job(spec(executor.capacity * 2), executor, chunk_size=1)  # workers up and warm
    before = load()
    started = time.perf_counter()
    records = run_job(job, executor)
    elapsed = time.perf_counter() - started
    failed = sum(r["status"] != "done" for r in records)
    assert [r["index"] for r in records] == list(range(job.total))
    for i in (0, job.total // 2, job.total - 1):
        direct = run_case(job.base, job.case(i), job.analyses)
        assert records[i] == {"index": i, "parameters": job.case(i), **direct}, i
    print(
        f"{name}: {job.total} cases in {elapsed:.1f} s = {job.total / elapsed:.0f} cases/s "
        f"({executor.capacity} workers, {failed} failed; {before} before, {load()} after)"
    )
    return {"elapsed_s": elapsed, "cases_per_s": job.total / elapsed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--dask-cases", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=machine_workers(), help="local processes (default: CPUs)")
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args()

    job = spec(args.cases)
    cpu = cpu_per_case(job)
    print(
        f"one case: {cpu * 1e3:.2f} ms of CPU; {args.workers} idle cores would give "
        f"{args.workers / cpu:.0f} cases/s ({job.total * cpu / args.workers:.1f} s for {job.total} cases)"
    )
    started = time.perf_counter()
    with LocalExecutor(args.workers) as executor:
        local = measure("local", executor, job)
    print(f"local, including the start of {args.workers} workers: {time.perf_counter() - started:.1f} s")
    target = "met" if local["elapsed_s"] <= 60.0 * args.cases / 10_000 else "NOT met"
    print(f"target (10,000 cases <= 60 s, scaled to {args.cases}): {target}")

    if args.no_dask:
        return
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("dask: skipped (pip install 'helidyn[dask]')")
        return
    with DaskExecutor(workers=2) as executor:
        measure("dask LocalCluster", executor, spec(args.dask_cases))


if __name__ == "__main__":
    main()
