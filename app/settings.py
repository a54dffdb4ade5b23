"""Service settings, read once from the environment."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

__all__ = ["Settings"]


def _float(name: str, default: float) -> float:
    text = os.environ.get(name)
    return default if text in (None, "") else float(text)


def _int(name: str, default: int) -> int:
    text = os.environ.get(name)
    return default if text in (None, "") else int(text)


@dataclass(frozen=True)
class Settings:
    """Limits and security switches of one app instance.

    Environment variables: ``HELIDYN_API_TOKEN`` (require ``Authorization: Bearer``
    on endpoints that create or delete), ``HELIDYN_CORS_ORIGINS`` (comma-separated;
    CORS is off when empty), ``HELIDYN_TIME_LIMIT_S``, ``HELIDYN_MAX_BODY_BYTES``,
    ``HELIDYN_WORKERS`` (threads for computations), ``HELIDYN_VIEWER`` (``0`` switches the 3D
    viewer off; on by default when read from the environment, off in a bare ``Settings()`` so that
    tests do not start viser unless they ask for it).
    """

    api_token: str | None = None
    cors_origins: tuple[str, ...] = ()
    time_limit_s: float = 30.0
    max_body_bytes: int = 1_048_576
    max_sweep_points: int = 20_000
    max_harmonics: int = 32
    max_time_samples: int = 200_000
    #: Time integration (shooting) may span at most this many periods of the highest mode.
    max_shooting_cycles: int = 20_000
    max_stability_cells: int = 40_000
    workers: int = field(default_factory=lambda: max(2, os.cpu_count() or 2))
    viewer: bool = False

    @classmethod
    def from_env(cls) -> Settings:
        token = os.environ.get("HELIDYN_API_TOKEN") or None
        origins = tuple(o.strip() for o in os.environ.get("HELIDYN_CORS_ORIGINS", "").split(",") if o.strip())
        return cls(
            api_token=token,
            cors_origins=origins,
            time_limit_s=_float("HELIDYN_TIME_LIMIT_S", 30.0),
            max_body_bytes=_int("HELIDYN_MAX_BODY_BYTES", 1_048_576),
            workers=_int("HELIDYN_WORKERS", max(2, os.cpu_count() or 2)),
            viewer=os.environ.get("HELIDYN_VIEWER", "1").strip().lower() not in ("0", "false", "no", "off"),
        )
