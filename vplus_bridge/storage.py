"""Plan storage: SQLite in WAL mode behind one connection and a lock.

A plan is written in one transaction (request, response and program text together), so a
crash or a failed request never leaves half a plan behind.

Checkpoints (copying the write-ahead log back into the database file, with an fsync) run in a
background thread on their own connection, not in whichever request happens to fill the log
(SQLite's automatic checkpoint put 5-12 ms on one write in about 150 here), and in the gaps
between writes: once no plan was written for ``CHECKPOINT_QUIET_S`` and the log holds at least
``MIN_QUIET_WAL_BYTES``; after ``CHECKPOINT_IDLE_S`` without a write, whatever its size; and
when the log passes ``MAX_WAL_BYTES`` under a load without gaps.

Why not in every gap: a checkpoint makes the writer's next transaction start cold (it reads
its pages again), which doubled a sparse write here (0.54 ms -> 1.1 ms median, one plan every
0.6 s as a stream makes them). With the minimum, one write in about 300 pays that.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

SCHEMA = """
CREATE TABLE IF NOT EXISTS plans (
    id TEXT PRIMARY KEY,
    created_at TEXT NOT NULL,
    program_name TEXT NOT NULL,
    request TEXT NOT NULL,
    response TEXT NOT NULL,
    program TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS plans_created ON plans(created_at);
CREATE TABLE IF NOT EXISTS cells (
    id TEXT PRIMARY KEY,
    config TEXT NOT NULL,
    updated_at TEXT NOT NULL
);
"""


#: The checkpoint thread looks at the log this often (s) ...
CHECKPOINT_INTERVAL_S = 0.25
#: ... and checkpoints it once this long (s) has passed without a write and it holds at
#: least ``MIN_QUIET_WAL_BYTES`` (about 300 plans) ...
CHECKPOINT_QUIET_S = 0.25
MIN_QUIET_WAL_BYTES = 4 * 2**20
#: ... or once this long (s) has passed without a write, whatever its size ...
CHECKPOINT_IDLE_S = 30.0
#: ... or when it is this large, gaps or not (about 4000 plans).
MAX_WAL_BYTES = 64 * 2**20


class PlanStore:
    """Thread-safe store of plans on one SQLite connection (WAL), serialised by a lock.

    A context manager: :meth:`close` stops the checkpoint thread, checkpoints the log and
    closes the connection.
    """

    def __init__(
        self,
        path: Path | str,
        checkpoint_interval_s: float = CHECKPOINT_INTERVAL_S,
        checkpoint_quiet_s: float = CHECKPOINT_QUIET_S,
        checkpoint_min_wal_bytes: int = MIN_QUIET_WAL_BYTES,
        checkpoint_idle_s: float = CHECKPOINT_IDLE_S,
    ) -> None:
        self.path = str(path)
        self._lock = threading.Lock()
        self._con = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
        self._con.execute("PRAGMA journal_mode=WAL")
        self._con.execute("PRAGMA busy_timeout=30000")
        self._con.execute("PRAGMA synchronous=NORMAL")
        self._con.execute("PRAGMA wal_autocheckpoint=0")  # the checkpoint thread does it
        self._con.executescript(SCHEMA)
        self._interval_s = checkpoint_interval_s
        self._quiet_s = checkpoint_quiet_s
        self._min_wal_bytes = checkpoint_min_wal_bytes
        self._idle_s = checkpoint_idle_s
        self._last_write_s = 0.0
        self._logged_bytes = 0  # payload written since the last checkpoint (the log's file keeps its size)
        self._written = threading.Event()
        self._stop = threading.Event()
        self._checkpointer: threading.Thread | None = None
        self._closed = False

    def _checkpoint_loop(self, stop: threading.Event) -> None:
        con = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
        try:
            while not stop.wait(self._interval_s):
                if not self._written.is_set():
                    continue
                with self._lock:
                    due = self._due(time.monotonic() - self._last_write_s, self._logged_bytes)
                    if due:
                        self._written.clear()
                        self._logged_bytes = 0
                if due:
                    con.execute("PRAGMA wal_checkpoint(PASSIVE)")
        finally:
            con.close()

    def _due(self, since_write_s: float, logged_bytes: int) -> bool:
        """Is a checkpoint due, ``since_write_s`` after the last write, ``logged_bytes`` since
        the last checkpoint? (Not the log file's size: after a checkpoint SQLite writes the log
        from its start again, and the file keeps the size it had.)"""
        if since_write_s >= self._idle_s or logged_bytes >= MAX_WAL_BYTES:
            return True
        return since_write_s >= self._quiet_s and logged_bytes >= self._min_wal_bytes

    def _after_write(self, nbytes: int) -> None:
        """Called with the lock held after a commit of about ``nbytes`` of payload."""
        self._logged_bytes += nbytes
        self._last_write_s = time.monotonic()
        self._written.set()
        if self._checkpointer is None:
            self._checkpointer = threading.Thread(
                target=self._checkpoint_loop, args=(self._stop,), name="plan-store-checkpoint", daemon=True
            )
            self._checkpointer.start()

    def checkpoint(self) -> None:
        """Stop the checkpoint thread and checkpoint the whole log now (the app's shutdown).

        The store stays usable: the next write starts the thread again.
        """
        with self._lock:
            thread, self._checkpointer = self._checkpointer, None
            stop, self._stop = self._stop, threading.Event()
        stop.set()
        if thread is not None:
            thread.join(timeout=30.0)
        with self._lock:
            if not self._closed:
                self._con.execute("PRAGMA wal_checkpoint(TRUNCATE)")

    def close(self) -> None:
        """Checkpoint and close the connection (idempotent)."""
        self.checkpoint()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._con.close()

    def __enter__(self) -> PlanStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def _tx(self, nbytes: int) -> Iterator[sqlite3.Connection]:
        with self._lock:
            self._con.execute("BEGIN IMMEDIATE")
            try:
                yield self._con
                self._con.execute("COMMIT")
            except BaseException:
                self._con.execute("ROLLBACK")
                raise
            self._after_write(nbytes)

    def _one(self, sql: str, args: tuple[Any, ...]) -> Any:
        with self._lock:
            return self._con.execute(sql, args).fetchone()

    def put(
        self,
        plan_id: str,
        created_at: str,
        program_name: str,
        request: dict[str, Any],
        response: dict[str, Any] | str,
        program: str,
    ) -> None:
        """Store a plan atomically: all of it or nothing (``response`` as a dict or JSON text)."""
        response_text = response if isinstance(response, str) else json.dumps(response)
        request_text = json.dumps(request)
        with self._tx(len(request_text) + len(response_text) + len(program)) as con:
            con.execute(
                "INSERT INTO plans (id, created_at, program_name, request, response, program) VALUES (?, ?, ?, ?, ?, ?)",
                (plan_id, created_at, program_name, request_text, response_text, program),
            )

    def get(self, plan_id: str) -> dict[str, Any] | None:
        row = self._one("SELECT response FROM plans WHERE id = ?", (plan_id,))
        return None if row is None else dict(json.loads(row[0]))

    def program(self, plan_id: str) -> tuple[str, str] | None:
        row = self._one("SELECT program_name, program FROM plans WHERE id = ?", (plan_id,))
        return None if row is None else (str(row[0]), str(row[1]))

    def list_plans(self, limit: int, offset: int) -> tuple[int, list[dict[str, Any]]]:
        with self._lock:
            total = int(self._con.execute("SELECT COUNT(*) FROM plans").fetchone()[0])
            rows = self._con.execute(
                "SELECT id, created_at, program_name FROM plans ORDER BY created_at DESC, id LIMIT ? OFFSET ?",
                (limit, offset),
            ).fetchall()
        return total, [{"id": r[0], "created_at": r[1], "program_name": r[2]} for r in rows]

    def put_cell(self, cell_id: str, config: dict[str, Any], updated_at: str) -> bool:
        """Create or replace a cell; True when it is new."""
        config_text = json.dumps(config)
        with self._tx(len(config_text)) as con:
            existed = con.execute("SELECT 1 FROM cells WHERE id = ?", (cell_id,)).fetchone() is not None
            con.execute(
                "INSERT OR REPLACE INTO cells (id, config, updated_at) VALUES (?, ?, ?)",
                (cell_id, config_text, updated_at),
            )
        return not existed

    def get_cell(self, cell_id: str) -> dict[str, Any] | None:
        row = self._one("SELECT config FROM cells WHERE id = ?", (cell_id,))
        return None if row is None else dict(json.loads(row[0]))

    def list_cells(self) -> list[dict[str, Any]]:
        with self._lock:
            rows = self._con.execute("SELECT id, config FROM cells ORDER BY id").fetchall()
        return [{"id": r[0], **json.loads(r[1])} for r in rows]

    def delete_cell(self, cell_id: str) -> bool:
        with self._tx(0) as con:
            return con.execute("DELETE FROM cells WHERE id = ?", (cell_id,)).rowcount > 0
