"""Plan storage: SQLite in WAL mode behind one connection and a lock.

A plan is written in one transaction (request, response and program text together), so a
crash or a failed request never leaves half a plan behind.
"""

from __future__ import annotations

import json
import sqlite3
import threading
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


class PlanStore:
    """Thread-safe store of plans on one SQLite connection (WAL), serialised by a lock."""

    def __init__(self, path: Path | str) -> None:
        self.path = str(path)
        self._lock = threading.Lock()
        self._con = sqlite3.connect(self.path, timeout=30.0, isolation_level=None, check_same_thread=False)
        self._con.execute("PRAGMA journal_mode=WAL")
        self._con.execute("PRAGMA busy_timeout=30000")
        self._con.execute("PRAGMA synchronous=NORMAL")
        self._con.executescript(SCHEMA)

    def close(self) -> None:
        with self._lock:
            self._con.close()

    def __enter__(self) -> PlanStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            self._con.execute("BEGIN IMMEDIATE")
            try:
                yield self._con
                self._con.execute("COMMIT")
            except BaseException:
                self._con.execute("ROLLBACK")
                raise

    def _one(self, sql: str, args: tuple[Any, ...]) -> Any:
        with self._lock:
            return self._con.execute(sql, args).fetchone()

    def put(
        self,
        plan_id: str,
        created_at: str,
        program_name: str,
        request: dict[str, Any],
        response: dict[str, Any],
        program: str,
    ) -> None:
        """Store a plan atomically: all of it or nothing."""
        with self._tx() as con:
            con.execute(
                "INSERT INTO plans (id, created_at, program_name, request, response, program) VALUES (?, ?, ?, ?, ?, ?)",
                (plan_id, created_at, program_name, json.dumps(request), json.dumps(response), program),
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
        with self._tx() as con:
            existed = con.execute("SELECT 1 FROM cells WHERE id = ?", (cell_id,)).fetchone() is not None
            con.execute(
                "INSERT OR REPLACE INTO cells (id, config, updated_at) VALUES (?, ?, ?)",
                (cell_id, json.dumps(config), updated_at),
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
        with self._tx() as con:
            return con.execute("DELETE FROM cells WHERE id = ?", (cell_id,)).rowcount > 0
