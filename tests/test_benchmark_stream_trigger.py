"""Smoke version of benchmarks/stream_trigger.py: a few repeats of the triggering chunk's work.

The figures are the benchmark's; here: the chunk it times is the one on which the streaming
endpoint really sends its plan, and every step is timed in every condition.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient

from benchmarks.planning_latency import steel_window
from benchmarks.speed import STREAM_BACKLOG, STREAM_CHUNK, _body
from benchmarks.stream_trigger import STEPS, main
from vplus_bridge.app import create_app
from vplus_bridge.settings import Settings

REPEATS = 5


def _endpoint_trigger_samples(tmp_path: Path) -> int:
    """Samples sent when the endpoint answers with its plan, chunked as the benchmarks chunk."""
    t, w = steel_window()
    header = _body(t, w)
    header["wrench"] = {"t0_s": float(t[0]), "sample_rate_hz": 1000.0}
    edges = [0, *range(STREAM_BACKLOG, t.size, STREAM_CHUNK), t.size]
    app = create_app(Settings(database_path=tmp_path / "p.sqlite3"))
    with TestClient(app) as c, c.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps(header))
        assert ws.receive_json()["type"] == "ready"
        for a, b in itertools.pairwise(edges):
            ws.send_bytes(np.column_stack([t[a:b], w[a:b]]).astype("<f8").tobytes())
            if ws.receive_json()["type"] == "plan":
                return b
    raise AssertionError("the stream never triggered")


def test_stream_trigger_benchmark_smoke(tmp_path: Path) -> None:
    out_file = tmp_path / "trigger.json"
    out = main(["--repeats", str(REPEATS), "--gap-s", "0.001", "--out", str(out_file)])
    assert json.loads(out_file.read_text()) == out
    assert out["trigger_samples"] == _endpoint_trigger_samples(tmp_path)
    for condition in ("warm", "after_sleep", "after_spin"):
        steps = out[condition]
        assert isinstance(steps, dict) and set(steps) == set(STEPS)
        assert all(steps[k]["n"] == REPEATS and steps[k]["median_ms"] > 0 for k in STEPS)
        # each step is part of the total, repeat by repeat
        assert all(steps[k]["median_ms"] <= steps["total"]["p99_ms"] for k in STEPS)
