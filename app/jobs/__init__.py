"""Batch jobs of the web app: a durable SQLite store and a background runner.

:class:`JobService` ties them to one app's :class:`~helidyn_app.Settings`: the store lives in
``settings.data_dir`` (a temporary folder per app when it is None), the runner starts with the
app's lifespan (or on the first submission where no lifespan runs) and stops with it.
"""

from __future__ import annotations

import tempfile
import threading
from pathlib import Path

from ..settings import Settings
from .runner import JobRunner, executor_factory
from .store import JobStore

__all__ = ["JobService"]

DATABASE_NAME = "jobs.sqlite3"


class JobService:
    """The job store and runner of one app."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self._temporary: tempfile.TemporaryDirectory[str] | None = None
        if settings.data_dir is None:
            self._temporary = tempfile.TemporaryDirectory(prefix="helidyn-jobs-")
            self.data_dir = Path(self._temporary.name)
        else:
            self.data_dir = Path(settings.data_dir).expanduser()
        self.store = JobStore(self.data_dir / DATABASE_NAME)
        self.runner = JobRunner(self.store, executor_factory(settings), max_running=settings.max_running_jobs)
        self._lock = threading.Lock()

    def start(self) -> None:
        """Start the runner (resuming interrupted jobs if the settings say so)."""
        with self._lock:
            self.runner.start(resume=self.settings.resume_jobs)

    def ensure_started(self) -> None:
        """Start the runner if no lifespan did, then look at the queue."""
        if not self.runner.started:
            self.start()
        self.runner.wake()

    def stop(self) -> None:
        with self._lock:
            self.runner.stop()
            self.store.close()
