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


def serve(
    host: str = "127.0.0.1",
    port: int = 8000,
    log_level: str = "info",
    executor: str | None = None,
    scheduler: str | None = None,
) -> None:
    """Run the app until interrupted; ``executor``/``scheduler`` override the environment for batch jobs."""
    import dataclasses

    import uvicorn

    from .main import create_app
    from .settings import Settings

    settings = Settings.from_env()
    if executor is not None or scheduler is not None:
        chosen = executor or ("dask" if scheduler else settings.executor)
        address = (scheduler or settings.dask_scheduler) if chosen == "dask" else None
        settings = dataclasses.replace(settings, executor=chosen, dask_scheduler=address)

    if not is_loopback(host):
        sys.stderr.write(
            f"helidyn: warning: serving on {host}, reachable from other machines; "
            "set HELIDYN_API_TOKEN to protect endpoints that create or delete\n"
        )
    # No permessage-deflate on websockets: the 3D viewer streams many small binary frames.
    uvicorn.run(
        create_app(settings), host=host, port=port, workers=1, log_level=log_level, ws_per_message_deflate=False
    )
