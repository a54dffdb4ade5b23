"""Benchmark: cost of the 3D viewer's update loop, and time to an interactive page.

Run: ``python bench/viewer_cost.py [--seconds 10] [--browser]``.

* Starts the app with the viewer on (uvicorn in a thread, 127.0.0.1, a port the OS picks) and
  connects one websocket client **through the app's proxy** from a separate process, which
  reads every message (as a browser would) so that viser really serializes and sends 30
  poses per second.  Over ``--seconds`` it prints the CPU fraction of one core used by the
  update thread (target <= 10 %), by each busy thread of the server process and by the whole
  process (update loop + viser's event loop + the uvicorn websocket proxy).
* ``--browser``: opens ``/viewer/`` in headless chromium (SwiftShader WebGL, 640 x 420) a few
  times and prints the time from navigation until the gears are on screen (target < 5 s).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import uvicorn

import helidyn_app
from helidyn_app import Settings, create_app

TICKS = os.sysconf("SC_CLK_TCK")
CONSUMER = r"""
import asyncio, sys, time
import msgspec
from websockets.asyncio.client import connect
# What a browser sends first: its camera (viser counts a client as connected from then on).
CAMERA = {"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.2, -0.6, 0.5],
          "fov": 0.8, "near": 0.01, "far": 100.0, "image_height": 420, "image_width": 640,
          "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]}
async def main(url, protocol, seconds):
    count = size = 0
    # Offers permessage-deflate like a browser does (uvicorn accepts it by default).
    async with connect(url, subprotocols=[protocol], max_size=None) as ws:
        await ws.send(msgspec.msgpack.encode(CAMERA))
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                message = await asyncio.wait_for(ws.recv(), timeout=max(0.01, end - time.monotonic()))
            except asyncio.TimeoutError:
                break
            count += 1
            size += len(message)
    print(count, size)
asyncio.run(main(sys.argv[1], sys.argv[2], float(sys.argv[3])))
"""


@contextmanager
def serve(settings: Settings) -> Iterator[tuple[str, object]]:
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the server did not start")
        time.sleep(0.02)
    port = server.servers[0].sockets[0].getsockname()[1]
    try:
        yield f"http://127.0.0.1:{port}", app
    finally:
        server.should_exit = True
        thread.join(timeout=15)


def thread_cpu_s() -> dict[str, float]:
    """CPU seconds (user + system) of every live Python thread of this process, by name."""
    out: dict[str, float] = {}
    for thread in threading.enumerate():
        tid = thread.native_id
        try:
            with open(f"/proc/self/task/{tid}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[f"{thread.name} ({tid})"] = (int(fields[11]) + int(fields[12])) / TICKS
    return out


def loop_cost(seconds: float) -> None:
    import viser

    with serve(Settings(viewer=True)) as (url, app):
        scene = app.state.viewer.scene  # type: ignore[attr-defined]
        ws_url = url.replace("http", "ws") + "/viewer"
        consumer = subprocess.Popen(
            [sys.executable, "-c", CONSUMER, ws_url, f"viser-v{viser.__version__}", str(seconds + 2)],
            stdout=subprocess.PIPE,
            text=True,
        )
        time.sleep(2.0)  # connected, scene received: measure the steady state only
        cpu0, wall0, frames0 = scene.cpu_s, scene.wall_s, scene.frames_sent
        threads0, process0, t0 = thread_cpu_s(), time.process_time(), time.monotonic()
        time.sleep(seconds)
        cpu1, wall1, frames1 = scene.cpu_s, scene.wall_s, scene.frames_sent
        threads1, process1, t1 = thread_cpu_s(), time.process_time(), time.monotonic()
        out, _ = consumer.communicate(timeout=30)
    elapsed = t1 - t0
    loop_fraction = (cpu1 - cpu0) / max(wall1 - wall0, 1e-9)
    print(f"viewer update loop, reference stage, one websocket client through the proxy, {elapsed:.1f} s")
    print(f"  frames sent: {frames1 - frames0} ({(frames1 - frames0) / elapsed:.1f} frames/s)")
    print(f"  update thread: {100 * loop_fraction:.2f} % of one core (target <= 10 %)")
    for name, value in sorted(threads1.items(), key=lambda kv: -(kv[1] - threads0.get(kv[0], 0.0))):
        busy = (value - threads0.get(name, 0.0)) / elapsed
        if busy >= 0.005:
            print(f"    thread {name}: {100 * busy:.1f} %")
    print(f"  whole server process (loop + viser + uvicorn proxy): {100 * (process1 - process0) / elapsed:.1f} %")
    count, size = (int(v) for v in out.split())
    print(f"  client received {count} messages, {size / 1e3:.0f} kB (scene included)")
    print(f"  target <= 10 %: {'met' if loop_fraction <= 0.10 else 'NOT met'}")


def time_to_interactive(runs: int = 3) -> None:
    import io

    import numpy as np
    from PIL import Image
    from playwright.sync_api import sync_playwright

    chromium = os.environ.get("HELIDYN_CHROMIUM", "/usr/bin/chromium")
    args = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox", "--no-first-run"]

    def gear_pixels(png: bytes) -> int:
        rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        return int(((r - b > 60) & (r > g) & (g > b)).sum())  # the orange of a Type A mode

    with serve(Settings(viewer=True)) as (url, _), sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, headless=True, args=args)
        drawn, seen = [], []
        try:
            for run in range(runs):
                page = browser.new_page(viewport={"width": 640, "height": 420})
                events: dict[str, float] = {}
                try:
                    started = time.monotonic()

                    def on_socket(socket: Any, t0: float = started, marks: dict[str, float] = events) -> None:
                        def on_frame(payload: Any) -> None:
                            if len(payload) > 100_000:  # the scene, gear meshes included
                                marks.setdefault("scene", time.monotonic() - t0)

                        marks.setdefault("socket", time.monotonic() - t0)
                        socket.on("framereceived", on_frame)

                    page.on("websocket", on_socket)
                    page.goto(f"{url}/viewer/")
                    page.wait_for_selector("canvas", timeout=30_000)
                    while "scene" not in events:
                        if time.monotonic() - started > 60:
                            raise RuntimeError("the scene did not arrive within 60 s")
                        page.wait_for_timeout(20)
                    # Two animation frames after the scene arrived: it has been drawn.
                    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
                    drawn.append(time.monotonic() - started)
                    while gear_pixels(page.screenshot()) < 5000:  # and the gears really are on screen
                        if time.monotonic() - started > 60:
                            raise RuntimeError("the gears did not appear within 60 s")
                        time.sleep(0.05)
                    seen.append(time.monotonic() - started)
                    print(
                        f"  run {run + 1}: websocket open {events['socket']:.2f} s, scene received "
                        f"{events['scene']:.2f} s, drawn {drawn[-1]:.2f} s, "
                        f"first screenshot with the gears {seen[-1]:.2f} s"
                    )
                finally:
                    page.close()
        finally:
            browser.close()
    print(
        f"  median: scene drawn after {statistics.median(drawn):.2f} s (target < 5 s), "
        f"screenshot showing it after {statistics.median(seen):.2f} s (a software screenshot takes ~1 s)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--browser", action="store_true", help="also time the page in headless chromium")
    options = parser.parse_args()
    print(f"helidyn_app {helidyn_app.__name__}: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    loop_cost(options.seconds)
    if options.browser:
        print("viewer page in headless chromium (SwiftShader), 640 x 420")
        time_to_interactive()


if __name__ == "__main__":
    main()
