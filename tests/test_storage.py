"""The plan store: atomic writes, WAL checkpoints off the request path, a clean close."""

from __future__ import annotations

import sqlite3
import threading
import time
from pathlib import Path

import pytest

from vplus_bridge.storage import PlanStore

CHECKPOINT_WAIT_S = 10.0  # bounded wait for the background checkpoint
PROGRAM_BYTES = 16_000  # one stored plan's program text here


def _put(store: PlanStore, i: int) -> None:
    store.put(
        f"id{i}",
        f"2026-12-13T00:{i // 60:02d}:{i % 60:02d}Z",
        "damp1",
        {"i": i},
        {"id": f"id{i}"},
        "x" * PROGRAM_BYTES,
    )


def test_writers_never_checkpoint_and_close_does(tmp_path: Path) -> None:
    """6 MB of plans (1500 pages, past SQLite's automatic 1000) stay in the log until close."""
    path = tmp_path / "p.sqlite3"
    store = PlanStore(path, checkpoint_interval_s=3600.0, checkpoint_quiet_s=3600.0)
    for i in range(400):
        _put(store, i)
    wal = tmp_path / "p.sqlite3-wal"
    assert wal.stat().st_size > 400 * PROGRAM_BYTES
    assert path.stat().st_size < 100_000  # nothing copied back by the writes themselves
    store.close()
    store.close()  # idempotent
    assert path.stat().st_size > 400 * PROGRAM_BYTES
    assert not wal.exists() or wal.stat().st_size == 0
    with PlanStore(path) as again:
        assert again.list_plans(500, 0)[0] == 400
        assert again.get("id7") == {"id": "id7"}


def test_the_background_thread_checkpoints(tmp_path: Path) -> None:
    path = tmp_path / "p.sqlite3"
    with PlanStore(path, checkpoint_interval_s=0.05, checkpoint_quiet_s=0.05) as store:
        for i in range(40):
            _put(store, i)
        thread = store._checkpointer
        assert thread is not None and thread.is_alive()
        deadline = time.monotonic() + CHECKPOINT_WAIT_S
        while path.stat().st_size < 40 * PROGRAM_BYTES and time.monotonic() < deadline:
            time.sleep(0.02)  # polling a condition with a deadline
        assert path.stat().st_size >= 40 * PROGRAM_BYTES
    assert not thread.is_alive()


def test_concurrent_writers_lose_nothing(tmp_path: Path) -> None:
    with PlanStore(tmp_path / "p.sqlite3", checkpoint_interval_s=0.01) as store:

        def writer(k: int) -> None:
            for j in range(10):
                _put(store, 10 * k + j)

        threads = [threading.Thread(target=writer, args=(k,)) for k in range(6)]
        for th in threads:
            th.start()
        for th in threads:
            th.join(timeout=60)
        assert store.list_plans(100, 0)[0] == 60


def test_a_closed_store_refuses_work(tmp_path: Path) -> None:
    store = PlanStore(tmp_path / "p.sqlite3")
    store.close()
    with pytest.raises(sqlite3.ProgrammingError):
        store.get("x")


def test_the_store_outlives_a_shutdown_checkpoint(tmp_path: Path) -> None:
    """The app's lifespan checkpoints at shutdown; a rerun lifespan writes again."""
    with PlanStore(tmp_path / "p.sqlite3", checkpoint_interval_s=0.05) as store:
        _put(store, 1)
        store.checkpoint()
        assert store._checkpointer is None
        _put(store, 2)
        assert store._checkpointer is not None and store._checkpointer.is_alive()
        assert store.list_plans(10, 0)[0] == 2


def test_no_checkpoint_while_writes_keep_coming(tmp_path: Path) -> None:
    """Writes with gaps shorter than the quiet time (here: an hour) are never checkpointed."""
    path = tmp_path / "p.sqlite3"
    with PlanStore(path, checkpoint_interval_s=0.01, checkpoint_quiet_s=3600.0) as store:
        for i in range(60):
            _put(store, i)
        deadline = time.monotonic() + 0.2  # the thread looks 20 times meanwhile
        while time.monotonic() < deadline:
            assert path.stat().st_size < 100_000
            time.sleep(0.01)
