"""The installed package serves everything itself: build the wheel, install it (not editable)
into a fresh venv, start ``helidyn serve`` from there and fetch the page and every file it names.

This is also what the Dockerfile does (``pip install ".[web]"``, ``helidyn serve``).
"""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.timeout(600)
def test_wheel_install_serves_dashboard(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(dist), str(ROOT)],
        check=True,
        timeout=300,
    )
    wheels = list(dist.glob("helidyn-*.whl"))
    assert len(wheels) == 1
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = venv / "bin" / "pip"
    subprocess.run(
        [str(pip), "install", "--quiet", "--disable-pip-version-check", f"{wheels[0]}[web]"], check=True, timeout=480
    )
    # The installed package must not be the working tree.
    where = subprocess.run(
        [
            str(venv / "bin" / "python"),
            "-c",
            "import helidyn_app, helidyn; print(helidyn_app.__file__, helidyn.__file__)",
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
        timeout=60,
    ).stdout
    assert str(ROOT) not in where and "site-packages" in where

    port = _free_port()
    server = subprocess.Popen(
        [str(venv / "bin" / "helidyn"), "serve", "--host", "127.0.0.1", "--port", str(port)],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if time.monotonic() > deadline or server.poll() is not None:
                raise AssertionError("server did not come up")
            time.sleep(0.2)
        with httpx.Client(base_url=base, timeout=30) as http:
            assert http.get("/api/health").json()["status"] == "ok"
            page = http.get("/")
            assert page.status_code == 200
            assets = re.findall(r'<script[^>]*\ssrc="([^"]+)"', page.text)
            assets += re.findall(r'<link[^>]*\shref="([^"]+)"', page.text)
            local = [a for a in assets if not a.startswith(("http:", "https:", "//", "data:"))]
            for asset in local:
                answer = http.get(asset if asset.startswith("/") else "/" + asset)
                assert answer.status_code == 200, asset
                assert answer.content, asset
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
