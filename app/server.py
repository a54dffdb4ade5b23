"""``helidyn serve``: one uvicorn worker (state lives in the process)."""

from __future__ import annotations

import ipaddress
import sys

__all__ = ["is_loopback", "serve"]


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve(host: str = "127.0.0.1", port: int = 8000, log_level: str = "info") -> None:
    """Run the app until interrupted."""
    import uvicorn

    from .main import create_app

    if not is_loopback(host):
        sys.stderr.write(
            f"helidyn: warning: serving on {host}, reachable from other machines; "
            "set HELIDYN_API_TOKEN to protect endpoints that create or delete\n"
        )
    uvicorn.run(create_app(), host=host, port=port, workers=1, log_level=log_level)
