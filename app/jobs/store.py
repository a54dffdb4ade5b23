"""The durable job store: SQLite in WAL mode, one row per job and one per finished case.

Every chunk of finished cases is committed (``synchronous=FULL``) as it arrives, so a server
killed at any moment loses no finished case.  A case is stored at most once (its primary key is
``(job_id, idx)``; a repeat insert is ignored), and the job's ``done``/``failed`` counters move
in the same transaction as the rows they count.  The database file is created on first write.
"""

from __future__ import annotations

import json
import math
import sqlite3
import threading
import uuid
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

__all__ = ["ACTIVE", "RESUMABLE", "STATUSES", "IdempotencyConflictError", "JobRecord", "JobStore"]

#: Every job status.  ``interrupted``: it was running when the server stopped or died.
STATUSES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
#: Statuses of jobs that hold a place in the queue.
ACTIVE = ("queued", "running")
#: Statuses from which ``resume`` continues a job.
RESUMABLE = ("interrupted", "cancelled", "failed")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    name TEXT NOT NULL DEFAULT '',
    spec TEXT NOT NULL,
    status TEXT NOT NULL,
    total INTEGER NOT NULL,
    done INTEGER NOT NULL DEFAULT 0,
    failed INTEGER NOT NULL DEFAULT 0,
    runs INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    idempotency_key TEXT UNIQUE,
    request_hash TEXT
);
CREATE INDEX IF NOT EXISTS jobs_by_status ON jobs (status, created_at);
CREATE TABLE IF NOT EXISTS cases (
    job_id TEXT NOT NULL REFERENCES jobs (id),
    idx INTEGER NOT NULL,
    status TEXT NOT NULL,
    run INTEGER NOT NULL,
    result TEXT NOT NULL,
    PRIMARY KEY (job_id, idx)
) WITHOUT ROWID;
"""


class IdempotencyConflictError(Exception):
    """An idempotency key already names a job submitted with a different spec."""

    def __init__(self, key: str, job_id: str) -> None:
        super().__init__(f"the Idempotency-Key {key!r} was used for job {job_id} with a different spec")
        self.key = key
        self.job_id = job_id


def now() -> str:
    """The current UTC time, ISO 8601 with milliseconds."""
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def dumps(record: Mapping[str, Any]) -> str:
    """Compact JSON; non-finite numbers (which JSON cannot hold) become null."""
    try:
        return json.dumps(record, separators=(",", ":"), allow_nan=False)
    except ValueError:
        return json.dumps(_clean(record), separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class JobRecord:
    """One job's row (without its spec)."""

    id: str
    name: str
    status: str
    total: int
    done: int
    failed: int
    runs: int
    error: str | None
    created_at: str
    started_at: str | None
    finished_at: str | None

    _COLUMNS = "id, name, status, total, done, failed, runs, error, created_at, started_at, finished_at"

    def to_dict(self) -> dict[str, Any]:
        """The API's status answer."""
        return {
            "id": self.id,
            "name": self.name,
            "status": self.status,
            "done": self.done,
            "failed": self.failed,
            "total": self.total,
            "created_at": self.created_at,
            "started_at": self.started_at,
            "finished_at": self.finished_at,
            "error": self.error,
        }


class JobStore:
    """Jobs and their finished cases in ``path`` (a SQLite file, created on first write)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock = threading.RLock()
        self._connection: sqlite3.Connection | None = None

    # ------------------------------------------------------------------ connections
    def _connect(self) -> sqlite3.Connection:
        connection = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
        connection.execute("PRAGMA busy_timeout = 30000")
        return connection

    def _db(self, create: bool = True) -> sqlite3.Connection | None:
        """The writer connection (callers hold the lock); None if the file does not exist and ``create`` is off."""
        if self._connection is None:
            if not create and not self.path.exists():
                return None
            self.path.parent.mkdir(parents=True, exist_ok=True)
            connection = self._connect()
            connection.execute("PRAGMA journal_mode = WAL")
            connection.execute("PRAGMA synchronous = FULL")
            connection.executescript(_SCHEMA)
            self._connection = connection
        return self._connection

    def close(self) -> None:
        with self._lock:
            connection, self._connection = self._connection, None
        if connection is not None:
            connection.close()

    def _one(self, sql: str, args: Iterable[Any] = ()) -> Any:
        with self._lock:
            db = self._db(create=False)
            return None if db is None else db.execute(sql, tuple(args)).fetchone()

    def _all(self, sql: str, args: Iterable[Any] = ()) -> list[Any]:
        with self._lock:
            db = self._db(create=False)
            return [] if db is None else db.execute(sql, tuple(args)).fetchall()

    # ------------------------------------------------------------------ jobs
    def create(
        self,
        spec_json: str,
        total: int,
        name: str = "",
        idempotency_key: str | None = None,
        request_hash: str | None = None,
    ) -> tuple[JobRecord, bool]:
        """Store a new queued job; with a known ``idempotency_key``, the job it names (and False).

        Raises
        ------
        IdempotencyConflictError
            If the key names a job submitted with a different request.
        """
        with self._lock:
            db = self._db()
            assert db is not None
            db.execute("BEGIN IMMEDIATE")
            try:
                if idempotency_key is not None:
                    row = db.execute(
                        "SELECT id, request_hash FROM jobs WHERE idempotency_key = ?", (idempotency_key,)
                    ).fetchone()
                    if row is not None:
                        if row[1] != request_hash:
                            raise IdempotencyConflictError(idempotency_key, row[0])
                        db.execute("COMMIT")
                        job = self.get(row[0])
                        assert job is not None
                        return job, False
                job_id = uuid.uuid4().hex
                db.execute(
                    "INSERT INTO jobs (id, name, spec, status, total, created_at, idempotency_key, request_hash) "
                    "VALUES (?, ?, ?, 'queued', ?, ?, ?, ?)",
                    (job_id, name, spec_json, total, now(), idempotency_key, request_hash),
                )
                db.execute("COMMIT")
            except BaseException:
                db.execute("ROLLBACK")
                raise
        job = self.get(job_id)
        assert job is not None
        return job, True

    def has_key(self, idempotency_key: str) -> bool:
        return self._one("SELECT 1 FROM jobs WHERE idempotency_key = ?", (idempotency_key,)) is not None

    def get(self, job_id: str) -> JobRecord | None:
        row = self._one(f"SELECT {JobRecord._COLUMNS} FROM jobs WHERE id = ?", (job_id,))
        return None if row is None else JobRecord(*row)

    def jobs(self, limit: int = 100, status: str | None = None) -> list[JobRecord]:
        """Newest first."""
        if status is None:
            rows = self._all(f"SELECT {JobRecord._COLUMNS} FROM jobs ORDER BY created_at DESC, id LIMIT ?", (limit,))
        else:
            rows = self._all(
                f"SELECT {JobRecord._COLUMNS} FROM jobs WHERE status = ? ORDER BY created_at DESC, id LIMIT ?",
                (status, limit),
            )
        return [JobRecord(*row) for row in rows]

    def spec(self, job_id: str) -> str | None:
        row = self._one("SELECT spec FROM jobs WHERE id = ?", (job_id,))
        return None if row is None else str(row[0])

    def count(self, statuses: Iterable[str]) -> int:
        names = tuple(statuses)
        row = self._one(f"SELECT COUNT(*) FROM jobs WHERE status IN ({','.join('?' * len(names))})", names)
        return 0 if row is None else int(row[0])

    def queued(self, limit: int) -> list[str]:
        """Ids of queued jobs, oldest first."""
        rows = self._all("SELECT id FROM jobs WHERE status = 'queued' ORDER BY created_at, id LIMIT ?", (limit,))
        return [row[0] for row in rows]

    def set_status(
        self,
        job_id: str,
        status: str,
        only_if: Iterable[str],
        error: str | None = None,
        finished: bool = False,
    ) -> bool:
        """Move a job to ``status`` if its status is one of ``only_if``; True if it moved."""
        allowed = tuple(only_if)
        with self._lock:
            db = self._db(create=False)
            if db is None:
                return False
            cursor = db.execute(
                f"UPDATE jobs SET status = ?, error = ?, finished_at = CASE WHEN ? THEN ? ELSE finished_at END "
                f"WHERE id = ? AND status IN ({','.join('?' * len(allowed))})",
                (status, error, finished, now(), job_id, *allowed),
            )
            return cursor.rowcount == 1

    def requeue(self, job_id: str, only_if: Iterable[str] = RESUMABLE) -> bool:
        """Put a job back in the queue (resume); its finished cases stay."""
        allowed = tuple(only_if)
        with self._lock:
            db = self._db(create=False)
            if db is None:
                return False
            cursor = db.execute(
                f"UPDATE jobs SET status = 'queued', error = NULL, finished_at = NULL "
                f"WHERE id = ? AND status IN ({','.join('?' * len(allowed))})",
                (job_id, *allowed),
            )
            return cursor.rowcount == 1

    def start_run(self, job_id: str) -> int | None:
        """Claim a queued job: status running, ``started_at`` on the first run; the run number (None if not queued)."""
        with self._lock:
            db = self._db(create=False)
            if db is None:
                return None
            cursor = db.execute(
                "UPDATE jobs SET status = 'running', runs = runs + 1, started_at = COALESCE(started_at, ?) "
                "WHERE id = ? AND status = 'queued'",
                (now(), job_id),
            )
            if cursor.rowcount != 1:
                return None
            row = db.execute("SELECT runs FROM jobs WHERE id = ?", (job_id,)).fetchone()
            return int(row[0])

    def mark_interrupted(self) -> list[str]:
        """Jobs left ``running`` by a server that stopped or died become ``interrupted``; their ids."""
        with self._lock:
            db = self._db(create=False)
            if db is None:
                return []
            ids = [row[0] for row in db.execute("SELECT id FROM jobs WHERE status = 'running'").fetchall()]
            db.execute("UPDATE jobs SET status = 'interrupted' WHERE status = 'running'")
            return ids

    def interrupted(self) -> list[str]:
        rows = self._all("SELECT id FROM jobs WHERE status = 'interrupted' ORDER BY created_at, id")
        return [row[0] for row in rows]

    # ------------------------------------------------------------------ cases
    def record(self, job_id: str, run: int, records: Iterable[Mapping[str, Any]]) -> int:
        """Commit finished cases (each at most once); returns how many were new."""
        rows = [(job_id, int(r["index"]), str(r["status"]), run, dumps(r)) for r in records]
        with self._lock:
            db = self._db()
            assert db is not None
            db.execute("BEGIN IMMEDIATE")
            try:
                added = {"done": 0, "failed": 0}
                for status in added:
                    group = [row for row in rows if (row[2] == "done") == (status == "done")]
                    if group:
                        before = db.total_changes
                        db.executemany(
                            "INSERT OR IGNORE INTO cases (job_id, idx, status, run, result) VALUES (?, ?, ?, ?, ?)",
                            group,
                        )
                        added[status] = db.total_changes - before
                db.execute(
                    "UPDATE jobs SET done = done + ?, failed = failed + ? WHERE id = ?",
                    (added["done"], added["failed"], job_id),
                )
                db.execute("COMMIT")
            except BaseException:
                db.execute("ROLLBACK")
                raise
        return added["done"] + added["failed"]

    def finished_indices(self, job_id: str) -> set[int]:
        return {int(row[0]) for row in self._all("SELECT idx FROM cases WHERE job_id = ?", (job_id,))}

    def read_results(self, job_id: str, offset: int = 0, limit: int | None = None) -> tuple[JobRecord, Iterator[str]]:
        """The job and its finished cases (stored JSON, by index) as one consistent snapshot.

        The iterator holds its own read transaction (WAL readers do not block the writer);
        exhaust or close it.
        """
        if not self.path.exists():
            raise KeyError(job_id)
        connection = self._connect()
        try:
            connection.execute("BEGIN")
            row = connection.execute(f"SELECT {JobRecord._COLUMNS} FROM jobs WHERE id = ?", (job_id,)).fetchone()
        except BaseException:
            connection.close()
            raise
        if row is None:
            connection.close()
            raise KeyError(job_id)
        return JobRecord(*row), self._pages(connection, job_id, offset, limit)

    @staticmethod
    def _pages(connection: sqlite3.Connection, job_id: str, offset: int, limit: int | None) -> Iterator[str]:
        page = 1000
        remaining = math.inf if limit is None else limit
        try:
            first = connection.execute(
                "SELECT idx FROM cases WHERE job_id = ? ORDER BY idx LIMIT 1 OFFSET ?", (job_id, offset)
            ).fetchone()
            if first is None:
                return
            start = int(first[0])
            while remaining > 0:
                rows = connection.execute(
                    "SELECT idx, result FROM cases WHERE job_id = ? AND idx >= ? ORDER BY idx LIMIT ?",
                    (job_id, start, int(min(page, remaining))),
                ).fetchall()
                for _, text in rows:
                    yield str(text)
                remaining -= len(rows)
                if len(rows) < page:
                    return
                start = int(rows[-1][0]) + 1
        finally:
            connection.close()
