"""Dashboard latency: an input on the asymmetry slider -> the RMS sweep plot updated, in headless chromium.

Starts ``helidyn serve`` in its own process on a free 127.0.0.1 port (as ``make run`` does;
``--viewer`` switches the 3D viewer on, as it is by default there), opens the dashboard, waits until the page
is idle, then makes ``--changes`` slider changes with the keyboard (ArrowRight: e = 0.01, 0.02,
...), each once the previous one has been drawn.  The time is measured in the browser by the page
itself (``window.helidyn.lastRenderMs``): from the input event's timestamp to the plot redrawn
*and* painted (Plotly.react resolved, then the next animation frame).  Each change is a real
round trip (a harmonic-balance sweep of ``--points`` frequencies, 4 outputs) unless the page
already holds that exact answer: the peak-vs-e study computes e = 0, 0.05, ..., 0.5 on the same
grid, so those values come from the page's cache; and after each drawn step the page prefetches
the sweeps one slider step either side (``prefetches`` in the test hook) while it is idle, so a
step taken after ``--pause-ms`` (default 250 ms: deliberate key presses) usually finds its answer
in the cache too.  The summary splits the changes into computed after the change, prefetch still
on its way, and cached; ``--pause-ms 0`` measures back-to-back steps.

Targets: p50 <= 100 ms, p95 <= 250 ms.  The machine is shared: the load average is printed with
the numbers.

    .venv/bin/python bench/dashboard_latency.py [--changes 30] [--points 500] [--pause-ms 250] [--viewer] [--drag]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._server import served  # noqa: E402
from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS  # noqa: E402

WAIT_MS = 30_000


def percentile(values: list[float], q: float) -> float:
    """Nearest-rank percentile (q in 0..100)."""
    ordered = sorted(values)
    rank = max(1, min(len(ordered), round(q / 100 * len(ordered) + 0.5)))
    return ordered[rank - 1]


def line(name: str, values: list[float]) -> str:
    if not values:
        return f"{name}: none"
    return (
        f"{name}: p50 {percentile(values, 50):.0f} ms, p95 {percentile(values, 95):.0f} ms, "
        f"min {min(values):.0f} ms, max {max(values):.0f} ms ({len(values)} changes)"
    )


def wait_idle(page: Any) -> None:
    page.wait_for_function(
        "() => { const h = window.helidyn; return h && h.ready && h.renderCount > 0 && h.inFlight() === 0; }",
        timeout=WAIT_MS,
    )


def sequential(page: Any, changes: int, pause_ms: int) -> list[dict[str, Any]]:
    page.focus("#asymmetry")
    samples = []
    for step in range(1, changes + 1):
        count = page.evaluate("() => { performance.clearResourceTimings(); return window.helidyn.renderCount; }")
        page.keyboard.press("ArrowRight")
        page.wait_for_function(
            "([n, e]) => { const h = window.helidyn; return h.renderCount > n && "
            "Math.abs(h.lastSweepRequest.asymmetry - e) < 1e-9; }",
            arg=[count, step / 100],
            timeout=WAIT_MS,
        )
        sample = page.evaluate(
            "() => { const r = performance.getEntriesByType('resource').filter(e => e.name.endsWith('/api/sweep')); "
            "const last = r[r.length - 1]; const st = last && last.serverTiming.find(t => t.name === 'app'); "
            "return {ms: window.helidyn.lastRenderMs, ...window.helidyn.lastPhases, "
            "server: st ? st.duration : null}; }"
        )
        samples.append(sample)
        wait_idle(page)  # the time history follows the sweep; let it finish before the next change
        if pause_ms:
            page.wait_for_timeout(pause_ms)
    return samples


def drag(page: Any, changes: int) -> tuple[list[float], list[float], int]:
    """Rapid changes (one key press per ~16 ms, like a dragged slider): what the page draws meanwhile."""
    page.focus("#asymmetry")
    start = page.evaluate("() => window.helidyn.latencies.length")
    renders = page.evaluate("() => window.helidyn.renderCount")
    for _ in range(changes):
        page.keyboard.press("ArrowLeft")
        page.wait_for_timeout(16)
    page.wait_for_function(
        "e => Math.abs(window.helidyn.lastSweepRequest.asymmetry - e) < 1e-9 && window.helidyn.inFlight() === 0",
        arg=0.0,
        timeout=WAIT_MS,
    )
    latest = page.evaluate(f"() => window.helidyn.latencies.slice({start})")
    drawn = page.evaluate("() => window.helidyn.renderCount") - renders
    first = [page.evaluate("() => window.helidyn.lastRenderFromFirstMs")]
    return latest, first, drawn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--changes", type=int, default=30)
    parser.add_argument("--points", type=int, default=500, choices=[250, 500, 1000, 2000])
    parser.add_argument("--viewport", default="1440x900")
    parser.add_argument("--pause-ms", type=int, default=250, help="wait between steps once the page is idle")
    parser.add_argument("--no-prefetch", action="store_true", help="switch the page's prefetch off")
    parser.add_argument("--viewer", action="store_true", help="serve with the 3D viewer on (its panel shown)")
    parser.add_argument("--drag", action="store_true", help="also measure a rapid drag (coalesced requests)")
    args = parser.parse_args()
    if args.changes > 50:
        parser.error("--changes must be at most 50 (the slider goes to e = 0.5)")
    width, height = (int(v) for v in args.viewport.split("x"))

    from playwright.sync_api import sync_playwright

    env = {"HELIDYN_VIEWER": "1" if args.viewer else "0"}
    with served(env) as (url, _pid), sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.set_default_timeout(WAIT_MS)
            try:
                page.goto(url + "/", timeout=WAIT_MS)
                if args.points != 500:
                    page.select_option("#n-points", str(args.points))
                page.wait_for_function(
                    "p => { const h = window.helidyn; return h && h.ready && h.renders.peak > 0 && "
                    "h.lastSweepRequest.n_points === p && h.inFlight() === 0; }",
                    arg=args.points,
                    timeout=WAIT_MS * 4,
                )
                viewer = page.evaluate("() => window.helidyn.viewer")
                if args.no_prefetch:
                    page.evaluate("() => { window.helidyn.prefetch = false; }")
                samples = sequential(page, args.changes, args.pause_ms)
                drag_result = drag(page, args.changes) if args.drag else None
            finally:
                page.close()
        finally:
            browser.close()

    load = os.getloadavg()
    print(
        f"dashboard latency, input event -> sweep plot painted ({args.points} points, 4 outputs, {args.viewport}, "
        f"{args.pause_ms} ms between steps, prefetch {'off' if args.no_prefetch else 'on'})"
    )
    panel = "shown" if viewer else "hidden (viewer off)"
    print(f"viewer panel {panel}; load average {load[0]:.2f} on {os.cpu_count()} CPUs")
    all_ms = [s["ms"] for s in samples]
    print(line("all changes", all_ms))
    computed = [s["ms"] for s in samples if not s["cached"] and not s.get("prefetched")]
    print(line("computed by the API after the change", computed))
    print(line("  the prefetch of that value still on its way", [s["ms"] for s in samples if s.get("prefetched")]))
    print(line("answered from the page's cache (prefetched or seen)", [s["ms"] for s in samples if s["cached"]]))
    phases = ("queue", "api", "wait", "draw", "paint")
    medians = ", ".join(f"{p} {statistics.median(s[p] for s in samples):.0f}" for p in phases)
    print(f"median phases (ms): {medians}")
    fresh = [s for s in samples if not s["cached"] and not s.get("prefetched") and s["server"] is not None]
    server = [s["server"] for s in fresh]
    if server:
        api = [s["api"] for s in fresh]
        print(
            f"computed answers: server (Server-Timing) median {statistics.median(server):.0f} ms of the api phase's "
            f"{statistics.median(api):.0f} ms (the rest: network, queueing in the browser, reading the body)"
        )
    p50, p95 = percentile(all_ms, 50), percentile(all_ms, 95)
    verdict = "met" if p50 <= 100 and p95 <= 250 else "NOT met"
    print(f"targets p50 <= 100 ms, p95 <= 250 ms: {verdict} (p50 {p50:.0f} ms, p95 {p95:.0f} ms)")
    if drag_result is not None:
        latest, first, drawn = drag_result
        print(f"drag of {args.changes} changes at ~60 Hz: {drawn} redraws while dragging")
        print(line("  from the latest input in each redraw", latest))
        print(f"  last redraw from the first input it gathered: {first[0]:.0f} ms")


if __name__ == "__main__":
    main()
