"""Bounded load run against a real server on loopback.

Run: ``python bench/load.py [--clients 8] [--seconds 20] [--points 500]``.

Starts ``helidyn serve`` in a subprocess on a free 127.0.0.1 port, then runs
``--clients`` concurrent clients sending 500-point sweeps with varying
asymmetry for ``--seconds`` (and at most 100,000 requests).  Prints
requests/s, p50/p99 latency, errors and the server's resident memory.
Targets: zero errors, p99 under 1 s, memory under 600 MB.
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import sys
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _server import served

MAX_REQUESTS = 100_000


def memory_mb(pid: int) -> tuple[float, float]:
    """Current and peak resident memory of a process, MB (Linux /proc)."""
    fields = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        fields[key] = value.strip()
    return int(fields["VmRSS"].split()[0]) / 1024, int(fields["VmHWM"].split()[0]) / 1024


async def client(base: str, stop_at: float, points: int, latencies: list[float], errors: list[str], seed: int) -> None:
    rng = random.Random(seed)
    async with httpx.AsyncClient(base_url=base, timeout=30.0) as http:
        while time.monotonic() < stop_at and len(latencies) + len(errors) < MAX_REQUESTS:
            body = {"asymmetry": round(rng.uniform(0.0, 0.5), 4), "n_points": points}
            started = time.perf_counter()
            try:
                answer = await http.post("/api/sweep", json=body, headers={"Accept-Encoding": "gzip"})
                if answer.status_code == 200 and len(answer.json()["frequency_hz"]) == points:
                    latencies.append(time.perf_counter() - started)
                else:
                    errors.append(f"HTTP {answer.status_code}")
            except httpx.HTTPError as error:
                errors.append(type(error).__name__)


async def run(base: str, clients: int, seconds: float, points: int) -> tuple[list[float], list[str], float]:
    latencies: list[float] = []
    errors: list[str] = []
    started = time.monotonic()
    stop_at = started + seconds
    await asyncio.gather(*(client(base, stop_at, points, latencies, errors, i) for i in range(clients)))
    return latencies, errors, time.monotonic() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--points", type=int, default=500)
    args = parser.parse_args()

    with served() as (base, pid):
        idle_mb, _ = memory_mb(pid)
        latencies, errors, elapsed = asyncio.run(run(base, args.clients, args.seconds, args.points))
        rss_mb, peak_mb = memory_mb(pid)

    ordered = sorted(latencies)
    p99 = ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))] if ordered else float("nan")
    print(f"load: {args.clients} clients, {args.seconds:g} s, {args.points}-point sweeps with random asymmetry")
    print(f"  requests: {len(latencies)} ok, {len(errors)} errors {sorted(set(errors)) if errors else ''}")
    print(f"  throughput: {len(latencies) / elapsed:.1f} requests/s")
    if latencies:
        print(f"  latency: p50 {statistics.median(latencies) * 1e3:.1f} ms, p99 {p99 * 1e3:.1f} ms")
    print(f"  server memory: idle {idle_mb:.0f} MB, after {rss_mb:.0f} MB, peak {peak_mb:.0f} MB")
    ok = not errors and p99 < 1.0 and peak_mb < 600
    print(f"  targets (0 errors, p99 < 1 s, memory < 600 MB): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
