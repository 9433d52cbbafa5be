"""The plan store: atomic writes, WAL checkpoints off the request path, a clean close."""

from __future__ import annotations

import sqlite3
import threading
import time
from pathlib import Path

import pytest

from vplus_bridge.storage import MAX_WAL_BYTES, PlanStore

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
    with PlanStore(
        path, checkpoint_interval_s=0.05, checkpoint_quiet_s=0.05, checkpoint_min_wal_bytes=0
    ) as store:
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


def test_sparse_writes_wait_for_a_fuller_log_or_an_idle_store(tmp_path: Path) -> None:
    """Gaps longer than the quiet time checkpoint only once the log holds the minimum; a store
    idle for checkpoint_idle_s is checkpointed whatever the log's size."""
    path = tmp_path / "p.sqlite3"
    with PlanStore(
        path,
        checkpoint_interval_s=0.01,
        checkpoint_quiet_s=0.02,
        checkpoint_min_wal_bytes=2**30,  # never reached here
        checkpoint_idle_s=1.5,
    ) as store:
        for i in range(10):
            _put(store, i)
            size = path.stat().st_size
            end = time.monotonic() + 0.1  # five quiet times, the thread looks ten times
            while time.monotonic() < end:
                assert path.stat().st_size == size  # no checkpoint: the log is under the minimum
                time.sleep(0.01)
        assert path.stat().st_size < 10 * PROGRAM_BYTES
        deadline = time.monotonic() + 1.5 + CHECKPOINT_WAIT_S
        while path.stat().st_size < 10 * PROGRAM_BYTES and time.monotonic() < deadline:
            time.sleep(0.02)  # polling a condition with a deadline
        assert path.stat().st_size >= 10 * PROGRAM_BYTES  # the idle checkpoint came


def test_checkpoint_policy(tmp_path: Path) -> None:
    """When the background thread checkpoints, by time since the last write and log size."""
    with PlanStore(
        tmp_path / "p.sqlite3", checkpoint_quiet_s=0.25, checkpoint_min_wal_bytes=1000, checkpoint_idle_s=30.0
    ) as store:
        due = store._due
        assert not due(0.1, 10**6)  # writes keep coming
        assert due(0.1, MAX_WAL_BYTES)  # ... unless the log is full
        assert not due(1.0, 999)  # a gap, but a small log
        assert due(1.0, 1000)  # a gap and the minimum
        assert due(30.0, 1)  # idle: whatever the size


def test_after_a_checkpoint_the_log_counts_from_zero(tmp_path: Path) -> None:
    """The log file keeps its size after a checkpoint; what is written since counts, not it."""
    path = tmp_path / "p.sqlite3"
    wal = tmp_path / "p.sqlite3-wal"
    with PlanStore(
        path,
        checkpoint_interval_s=0.01,
        checkpoint_quiet_s=0.02,
        checkpoint_min_wal_bytes=8 * PROGRAM_BYTES,
        checkpoint_idle_s=3600.0,
    ) as store:
        for i in range(10):  # over the minimum: the first gap checkpoints
            _put(store, i)
        deadline = time.monotonic() + CHECKPOINT_WAIT_S
        while path.stat().st_size < 10 * PROGRAM_BYTES and time.monotonic() < deadline:
            time.sleep(0.02)  # polling a condition with a deadline
        assert path.stat().st_size >= 10 * PROGRAM_BYTES
        assert wal.stat().st_size >= 8 * PROGRAM_BYTES  # the file did not shrink
        size = path.stat().st_size
        _put(store, 10)  # one plan: under the minimum again
        end = time.monotonic() + 0.2  # ten quiet times
        while time.monotonic() < end:
            assert path.stat().st_size == size  # no checkpoint for it
            time.sleep(0.01)
