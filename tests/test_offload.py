"""Short planning work runs on the event loop, long work in the thread pool; both give the plan."""

from __future__ import annotations

import asyncio
import threading

import pytest
from api_support import body, steel_window
from fastapi.testclient import TestClient

from vplus_bridge.api import offload
from vplus_bridge.app import create_app
from vplus_bridge.settings import Settings


def _thread() -> int:
    return threading.get_ident()


@pytest.mark.parametrize(("samples", "inline"), [(2000, True), (offload.INLINE_MAX_SAMPLES + 1, False)])
def test_run_sized_picks_the_loop_or_the_pool(samples: int, inline: bool) -> None:
    async def main() -> tuple[int, int]:
        return threading.get_ident(), await offload.run_sized(samples, None, _thread)

    loop_thread, ran_in = asyncio.run(main())
    assert (ran_in == loop_thread) is inline


def test_a_window_over_the_inline_limit_is_planned_in_the_pool(tmp_path, monkeypatch) -> None:
    seen: list[int] = []
    original = offload.run_in_threadpool

    async def spy(fn, *args, **kwargs):  # type: ignore[no-untyped-def]
        seen.append(1)
        return await original(fn, *args, **kwargs)

    monkeypatch.setattr(offload, "INLINE_MAX_SAMPLES", 100)
    monkeypatch.setattr(offload, "run_in_threadpool", spy)
    t, w = steel_window()
    with TestClient(create_app(Settings(database_path=tmp_path / "p.sqlite3"))) as c:
        r = c.post("/v1/plans", json=body(t, w))
        assert r.status_code == 201, r.text
        assert c.get(f"/v1/plans/{r.json()['id']}").status_code == 200
    assert seen  # the plan went through the pool
