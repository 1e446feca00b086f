"""The records of the service's jobs: one SQLite file (stdlib ``sqlite3``, WAL) under the state dir.

A job's files live beside the database, in ``<state dir>/jobs/<id>/``: ``in/``
(an upload, until the job ends), ``out/`` (the resulting layer),
``report.json`` (the report, as the worker rendered it) and ``result.json`` (the
rest of the answer).  The database says what each job is: its owner (a
SHA-256 of the bearer token that created it, never the token), the operation and
what to run (:class:`JobRecord` ``spec``, JSON), its state, progress, timestamps
(seconds since the epoch) and, when it failed, why.

States: ``queued`` -> ``running`` -> ``succeeded`` | ``failed``; ``queued`` or
``running`` -> ``cancelled``.  A job found ``running`` when the store is opened was
interrupted (the service stopped or died): it is queued again, at most
:data:`MAX_ATTEMPTS` times in all.  A finished job is kept ``ttl`` seconds; after
that it is gone (readers stop seeing it at once, :meth:`JobStore.sweep` removes it).

Every call is one short transaction on the store's own thread (one connection,
``busy_timeout`` for other processes on the same file); the ``async`` methods run
there, so the event loop never waits on the disk.
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import shutil
import sqlite3
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: States of a job that has not ended.
UNFINISHED = ("queued", "running")
#: How many times a job is started before an interruption fails it.
MAX_ATTEMPTS = 3

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    owner TEXT NOT NULL,
    operation TEXT NOT NULL,
    label TEXT NOT NULL,
    spec TEXT NOT NULL,
    state TEXT NOT NULL,
    done INTEGER NOT NULL DEFAULT 0,
    total INTEGER,
    created REAL NOT NULL,
    started REAL,
    finished REAL,
    attempts INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    result_bytes INTEGER
);
CREATE INDEX IF NOT EXISTS jobs_by_owner ON jobs (owner, created);
CREATE INDEX IF NOT EXISTS jobs_by_state ON jobs (state, created);
"""
_COLUMNS = "id, owner, operation, label, spec, state, done, total, created, started, finished, attempts, error, result_bytes"


def owner_of(token: str | None) -> str:
    """The owner recorded for a bearer token: its SHA-256 (hex); ``""`` without a token."""
    return hashlib.sha256(token.encode()).hexdigest() if token else ""


@dataclass(frozen=True)
class JobRecord:
    """One row of the store.  ``spec`` is what the executor runs
    (:class:`service.executor.JobSpec` as a dict); ``error`` is
    ``{"status", "error", "detail"}`` for a failed job."""

    id: str
    owner: str
    operation: str
    label: str
    spec: dict[str, Any]
    state: str
    done: int
    total: int | None
    created: float
    started: float | None
    finished: float | None
    attempts: int
    error: dict[str, Any] | None
    result_bytes: int | None

    @classmethod
    def _of(cls, row: tuple) -> JobRecord:
        values = dict(zip(_COLUMNS.split(", "), row, strict=True))
        values["spec"] = json.loads(values["spec"])
        values["error"] = json.loads(values["error"]) if values["error"] else None
        return cls(**values)

    def _row(self) -> tuple:
        encoded = {"spec": json.dumps(self.spec), "error": json.dumps(self.error) if self.error else None}
        return tuple(encoded.get(name, getattr(self, name)) for name in _COLUMNS.split(", "))


class JobStore:
    """The job database at ``<state_dir>/jobs.sqlite3`` and the job directories beside it."""

    def __init__(self, state_dir: Path, ttl: float) -> None:
        self.state_dir = Path(state_dir)
        self.ttl = ttl
        (self.state_dir / "jobs").mkdir(parents=True, exist_ok=True)
        self._thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="usd-xform-jobstore")
        self._db = sqlite3.connect(
            self.state_dir / "jobs.sqlite3", timeout=10.0, isolation_level=None, check_same_thread=False
        )
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.executescript(_SCHEMA)

    def directory(self, job_id: str) -> Path:
        """Where the job's upload, layer and answer are kept."""
        return self.state_dir / "jobs" / job_id

    async def close(self) -> None:
        await self._call(self._db.close)
        self._thread.shutdown(wait=True)

    async def _call(self, fn, *args: Any) -> Any:
        return await asyncio.get_running_loop().run_in_executor(self._thread, fn, *args)

    # -- the public, async side: each one transaction on the store's thread ----------

    async def add(self, record: JobRecord, limit: int) -> bool:
        """Insert ``record`` unless its owner already has ``limit`` unfinished jobs."""
        return await self._call(self._add, record, limit)

    async def get(self, job_id: str, owner: str | None = None) -> JobRecord | None:
        """The job (None when missing, expired, or not ``owner``'s when given)."""
        return await self._call(self._get, job_id, owner)

    async def list(self, owner: str, limit: int) -> list[JobRecord]:
        """``owner``'s jobs, newest first (expired ones left out)."""
        return await self._call(self._list, owner, limit)

    async def claim(self) -> JobRecord | None:
        """The oldest queued job, now ``running`` (started now, one more attempt)."""
        return await self._call(self._claim)

    async def progress(self, job_id: str, done: int, total: int | None) -> None:
        await self._call(self._execute, "UPDATE jobs SET done = ?, total = ? WHERE id = ? AND state = 'running'",
                         (done, total, job_id))

    async def finish(self, job_id: str, state: str, error: dict | None = None, result_bytes: int | None = None) -> bool:
        """End a running job as ``succeeded`` or ``failed``; False when it was no longer running."""
        return await self._call(
            self._execute,
            "UPDATE jobs SET state = ?, error = ?, result_bytes = ?, finished = ? WHERE id = ? AND state = 'running'",
            (state, json.dumps(error) if error else None, result_bytes, time.time(), job_id),
        )

    async def requeue(self, job_id: str) -> bool:
        """Put a running job back in the queue (the service is stopping)."""
        return await self._call(self._execute, "UPDATE jobs SET state = 'queued' WHERE id = ? AND state = 'running'", (job_id,))

    async def cancel(self, job_id: str) -> bool:
        """Mark a queued or running job ``cancelled``; False when it had already ended."""
        return await self._call(
            self._execute,
            "UPDATE jobs SET state = 'cancelled', finished = ? WHERE id = ? AND state IN ('queued', 'running')",
            (time.time(), job_id),
        )

    async def remove(self, job_id: str) -> None:
        """Delete the job's record and its directory."""
        await self._call(self._remove, [job_id])

    async def recover(self) -> int:
        """Requeue the jobs an earlier run left ``running`` (fail those started
        :data:`MAX_ATTEMPTS` times); returns how many were requeued."""
        return await self._call(self._recover)

    async def sweep(self) -> int:
        """Remove the jobs that finished more than ``ttl`` seconds ago; returns how many."""
        return await self._call(self._sweep)

    # -- the store's thread -------------------------------------------------------

    def _execute(self, sql: str, args: tuple) -> bool:
        return self._db.execute(sql, args).rowcount > 0

    def _alive(self) -> tuple[str, float]:
        return "(finished IS NULL OR finished >= ?)", time.time() - self.ttl

    def _add(self, record: JobRecord, limit: int) -> bool:
        with self._db:
            self._db.execute("BEGIN IMMEDIATE")
            (unfinished,) = self._db.execute(
                "SELECT COUNT(*) FROM jobs WHERE owner = ? AND state IN ('queued', 'running')", (record.owner,)
            ).fetchone()
            if unfinished >= limit:
                return False
            values = record._row()
            self._db.execute(f"INSERT INTO jobs ({_COLUMNS}) VALUES ({', '.join('?' * len(values))})", values)
        return True

    def _get(self, job_id: str, owner: str | None) -> JobRecord | None:
        alive, since = self._alive()
        sql, args = f"SELECT {_COLUMNS} FROM jobs WHERE id = ? AND {alive}", [job_id, since]
        if owner is not None:
            sql, args = sql + " AND owner = ?", [*args, owner]
        row = self._db.execute(sql, args).fetchone()
        return JobRecord._of(row) if row else None

    def _list(self, owner: str, limit: int) -> list[JobRecord]:
        alive, since = self._alive()
        rows = self._db.execute(
            f"SELECT {_COLUMNS} FROM jobs WHERE owner = ? AND {alive} ORDER BY created DESC, rowid DESC LIMIT ?",
            (owner, since, limit),
        ).fetchall()
        return [JobRecord._of(row) for row in rows]

    def _claim(self) -> JobRecord | None:
        with self._db:
            self._db.execute("BEGIN IMMEDIATE")
            row = self._db.execute(
                "SELECT id FROM jobs WHERE state = 'queued' ORDER BY created, rowid LIMIT 1"
            ).fetchone()
            if row is None:
                return None
            self._db.execute(
                "UPDATE jobs SET state = 'running', started = ?, attempts = attempts + 1, done = 0 WHERE id = ?",
                (time.time(), row[0]),
            )
            return JobRecord._of(self._db.execute(f"SELECT {_COLUMNS} FROM jobs WHERE id = ?", row).fetchone())

    def _recover(self) -> int:
        error = json.dumps({
            "status": 500,
            "error": "JobInterrupted",
            "detail": f"the service stopped while the job ran, {MAX_ATTEMPTS} times; it is not run again",
        })
        with self._db:
            self._db.execute("BEGIN IMMEDIATE")
            self._db.execute(
                "UPDATE jobs SET state = 'failed', error = ?, finished = ? WHERE state = 'running' AND attempts >= ?",
                (error, time.time(), MAX_ATTEMPTS),
            )
            return self._db.execute("UPDATE jobs SET state = 'queued' WHERE state = 'running'").rowcount

    def _sweep(self) -> int:
        expired = [row[0] for row in self._db.execute(
            "SELECT id FROM jobs WHERE finished IS NOT NULL AND finished < ?", (time.time() - self.ttl,)
        )]
        self._remove(expired)
        return len(expired)

    def _remove(self, job_ids: list[str]) -> None:
        with self._db:
            self._db.executemany("DELETE FROM jobs WHERE id = ?", [(job_id,) for job_id in job_ids])
        for job_id in job_ids:
            shutil.rmtree(self.directory(job_id), ignore_errors=True)
