"""``helidyn serve`` in a subprocess on a free 127.0.0.1 port, as ``make run`` starts it (for benchmarks).

A server in its own process does not share the GIL with the benchmark's client, so what is
measured is what a user of ``make run`` sees.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@contextlib.contextmanager
def served(env: dict[str, str] | None = None, startup_timeout_s: float = 60.0) -> Iterator[tuple[str, int]]:
    """Yield (base URL, server pid) of a running ``helidyn serve``; ``env`` adds environment variables."""
    port = free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "helidyn", "serve", "--host", "127.0.0.1", "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, **(env or {})},
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + startup_timeout_s
        while True:
            try:
                with urllib.request.urlopen(f"{base}/api/health", timeout=2) as answer:
                    if answer.status == 200:
                        break
            except (urllib.error.URLError, OSError):
                pass
            if time.monotonic() > deadline or server.poll() is not None:
                raise SystemExit("the server did not start")
            time.sleep(0.2)
        yield base, server.pid
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
