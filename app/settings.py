"""Service settings, read once from the environment."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Settings", "user_data_dir"]


def _float(name: str, default: float) -> float:
    text = os.environ.get(name)
    return default if text in (None, "") else float(text)


def _int(name: str, default: int) -> int:
    text = os.environ.get(name)
    return default if text in (None, "") else int(text)


def _flag(name: str, default: bool) -> bool:
    text = os.environ.get(name)
    return default if text in (None, "") else text.strip().lower() not in ("0", "false", "no", "off")


def user_data_dir() -> Path:
    """The per-user data folder of helidyn (XDG on Linux, Application Support on macOS, LOCALAPPDATA on Windows)."""
    if sys.platform == "win32":
        root = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        root = Path.home() / "Library" / "Application Support"
    else:
        root = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return root / "helidyn"


@dataclass(frozen=True)
class Settings:
    """Limits and security switches of one app instance.

    Environment variables: ``HELIDYN_API_TOKEN`` (require ``Authorization: Bearer``
    on endpoints that create or delete), ``HELIDYN_CORS_ORIGINS`` (comma-separated;
    CORS is off when empty), ``HELIDYN_TIME_LIMIT_S``, ``HELIDYN_MAX_BODY_BYTES``,
    ``HELIDYN_WORKERS`` (threads for computations), ``HELIDYN_VIEWER`` (``0`` switches the 3D
    viewer off; on by default when read from the environment, off in a bare ``Settings()`` so that
    tests do not start viser unless they ask for it).

    Batch jobs: ``HELIDYN_DATA_DIR`` (the SQLite job store; default the per-user data folder, and in
    a bare ``Settings()`` a temporary folder per app), ``HELIDYN_EXECUTOR`` (``local`` or ``dask``),
    ``HELIDYN_DASK_SCHEDULER`` (``tcp://host:port``; implies ``dask``), ``HELIDYN_BATCH_WORKERS``
    (local processes; default one per CPU), ``HELIDYN_MAX_JOB_CASES``, ``HELIDYN_MAX_RUNNING_JOBS``,
    ``HELIDYN_MAX_QUEUED_JOBS``, ``HELIDYN_MAX_RESULT_BYTES`` and ``HELIDYN_RESUME_JOBS`` (``0``: jobs
    interrupted by a stop wait for ``POST /api/jobs/{id}/resume``; on by default from the environment,
    off in a bare ``Settings()``).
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
    #: Nonlinear (backlash) sweeps: frequencies × directions per request.
    max_nonlinear_points: int = 400
    workers: int = field(default_factory=lambda: max(2, os.cpu_count() or 2))
    viewer: bool = False
    #: Batch jobs (see the class docstring).
    data_dir: str | None = None
    executor: str = "local"
    dask_scheduler: str | None = None
    batch_workers: int | None = None
    max_job_cases: int = 100_000
    max_running_jobs: int = 2
    max_queued_jobs: int = 100
    max_result_bytes: int = 2_000_000_000
    resume_jobs: bool = False

    def __post_init__(self) -> None:
        if self.executor not in ("local", "dask"):
            raise ValueError(f"executor must be 'local' or 'dask', got {self.executor!r}")

    @classmethod
    def from_env(cls) -> Settings:
        token = os.environ.get("HELIDYN_API_TOKEN") or None
        origins = tuple(o.strip() for o in os.environ.get("HELIDYN_CORS_ORIGINS", "").split(",") if o.strip())
        scheduler = os.environ.get("HELIDYN_DASK_SCHEDULER") or None
        return cls(
            api_token=token,
            cors_origins=origins,
            time_limit_s=_float("HELIDYN_TIME_LIMIT_S", 30.0),
            max_body_bytes=_int("HELIDYN_MAX_BODY_BYTES", 1_048_576),
            workers=_int("HELIDYN_WORKERS", max(2, os.cpu_count() or 2)),
            viewer=os.environ.get("HELIDYN_VIEWER", "1").strip().lower() not in ("0", "false", "no", "off"),
            data_dir=os.environ.get("HELIDYN_DATA_DIR") or str(user_data_dir()),
            executor=os.environ.get("HELIDYN_EXECUTOR") or ("dask" if scheduler else "local"),
            dask_scheduler=scheduler,
            batch_workers=_int("HELIDYN_BATCH_WORKERS", 0) or None,
            max_job_cases=_int("HELIDYN_MAX_JOB_CASES", 100_000),
            max_running_jobs=_int("HELIDYN_MAX_RUNNING_JOBS", 2),
            max_queued_jobs=_int("HELIDYN_MAX_QUEUED_JOBS", 100),
            max_result_bytes=_int("HELIDYN_MAX_RESULT_BYTES", 2_000_000_000),
            resume_jobs=_flag("HELIDYN_RESUME_JOBS", True),
        )
