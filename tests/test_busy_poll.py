"""Opt-in busy polling: the loop stays awake for busy_poll_s after the last activity, then sleeps."""

from __future__ import annotations

import asyncio
import json
import threading
from pathlib import Path

import numpy as np
import pytest
from api_support import body, steel_window
from fastapi.testclient import TestClient
from pydantic import ValidationError

from vplus_bridge.api.busypoll import BusyPoll
from vplus_bridge.api.offload import in_pool
from vplus_bridge.app import create_app
from vplus_bridge.cli import build_parser
from vplus_bridge.settings import Settings

PASSES = 5  # loop passes granted to the spinner between checks


async def _yield(n: int = PASSES) -> None:
    for _ in range(n):
        await asyncio.sleep(0)


def test_spinner_holds_until_hold_s_after_the_last_touch() -> None:
    now = [0.0]

    async def main() -> None:
        poll = BusyPoll(0.1, clock=lambda: now[0])
        poll.touch()
        await _yield()
        assert poll.spinning
        assert poll.passes >= PASSES - 1  # one pass per loop iteration: the loop never blocked
        now[0] = 0.09
        poll.touch()  # extends to 0.19
        now[0] = 0.15
        await _yield()
        assert poll.spinning
        now[0] = 0.19
        await _yield()
        assert not poll.spinning
        passes = poll.passes
        await _yield()
        assert poll.passes == passes  # asleep: no more passes
        poll.touch()  # activity again starts a new spinner
        await _yield()
        assert poll.spinning
        await poll.stop()
        assert not poll.spinning

    asyncio.run(main())


def test_spinner_pauses_while_a_worker_thread_runs() -> None:
    """While pool work runs, the spinner makes no passes (it would hold the GIL); then resumes."""

    async def main() -> None:
        poll = BusyPoll(60.0)
        poll.touch()
        await _yield()
        assert poll.passes > 0

        def work() -> int:
            start = poll.passes
            threading.Event().wait(0.05)  # 50 ms: an unpaused spinner makes thousands of passes
            return poll.passes - start

        assert await in_pool(poll, work) == 0
        resumed_from = poll.passes
        await _yield()
        assert poll.spinning and poll.passes > resumed_from
        await poll.stop()

    asyncio.run(main())


def test_off_by_default_and_never_negative() -> None:
    async def main() -> None:
        poll = BusyPoll(0.0)
        poll.touch()
        await _yield()
        assert not poll.spinning and poll.passes == 0

    asyncio.run(main())
    assert Settings().busy_poll_s == 0.0
    with pytest.raises(ValueError, match="hold_s"):
        BusyPoll(-1.0)
    with pytest.raises(ValidationError, match="busy_poll_s"):
        Settings(busy_poll_s=-0.5)


def test_settings_and_cli_carry_busy_poll_s(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VPLUS_BRIDGE_BUSY_POLL_S", "2.5")
    assert Settings().busy_poll_s == 2.5
    args = build_parser().parse_args(["serve", "--busy-poll-s", "0.5"])
    assert args.busy_poll_s == 0.5


def test_requests_and_streams_keep_the_loop_awake_and_shutdown_stops_it(tmp_path: Path) -> None:
    t, w = steel_window()
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3", busy_poll_s=60.0))
    poll: BusyPoll = app.state.busy_poll
    with TestClient(app) as c:
        assert not poll.spinning  # nothing has happened yet
        r = c.post("/v1/plans", json=body(t, w))
        assert r.status_code == 201, r.text
        assert poll.spinning  # held for 60 s after the request
        before = poll.passes
        assert c.get(f"/v1/plans/{r.json()['id']}").status_code == 200  # served while spinning
        header = body(t, w)
        header["wrench"] = {"t0_s": float(t[0]), "sample_rate_hz": 1000.0}
        with c.websocket_connect("/v1/streams") as ws:
            ws.send_text(json.dumps(header))
            assert ws.receive_json()["type"] == "ready"
            for i in range(0, t.size, 50):
                ws.send_bytes(np.column_stack([t[i : i + 50], w[i : i + 50]]).astype("<f8").tobytes())
                msg = ws.receive_json()
                if msg["type"] == "plan":
                    break
            assert msg["type"] == "plan"
        assert poll.passes > before
    assert not poll.spinning  # the lifespan's shutdown stopped it


def test_without_busy_poll_the_loop_is_left_alone(tmp_path: Path) -> None:
    t, w = steel_window()
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3"))
    with TestClient(app) as c:
        assert c.post("/v1/plans", json=body(t, w)).status_code == 201
        assert not app.state.busy_poll.spinning and app.state.busy_poll.passes == 0
