"""Smoke version of benchmarks/speed.py: a few requests and streams against each server.

The figures themselves are the benchmark's; here: the harness runs, every request succeeds,
and the times are consistent (the service's own time fits inside the client's).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks.speed import CONFIGURATIONS, main

REQUESTS, STREAMS = 5, 2


def test_speed_benchmark_smoke(tmp_path: Path) -> None:
    out_file = tmp_path / "speed.json"
    out = main(
        [
            "--requests", str(REQUESTS), "--clients", "2", "--per-client", "2",
            "--streams", str(STREAMS), "--busy-poll-s", "0.5", "--out", str(out_file),
        ]
    )  # fmt: skip
    assert json.loads(out_file.read_text()) == out
    assert out_file.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the latency plot
    assert list(out)[2:] == list(CONFIGURATIONS)
    for name in CONFIGURATIONS:
        run = out[name]
        assert isinstance(run, dict)
        for series in ("post", "post_base64", "post_minimal_client"):
            stats = run[series]
            assert stats["n"] == REQUESTS and stats["server"]["n"] == REQUESTS
            assert 0 < stats["server"]["median_ms"] <= stats["median_ms"]  # inside the client's time
            assert stats["median_ms"] <= stats["p99_ms"] <= stats["max_ms"]
        assert run["concurrent"]["errors"] == 0 and run["concurrent"]["requests"] == 4
        assert run["steal_fraction"] is None or 0.0 <= run["steal_fraction"] < 1.0
        stream = run["stream"]
        assert stream["client"]["n"] == STREAMS and stream["server"]["n"] == STREAMS
        assert 0 < stream["server"]["max_ms"] <= stream["client"]["max_ms"]
    assert out["busy_poll"]["env"] == {"VPLUS_BRIDGE_BUSY_POLL_S": "0.5"}
    assert out["no_idle_spin_busy_poll"]["env"] == {
        "VPLUS_BRIDGE_IDLE_SPIN_S": "0",
        "VPLUS_BRIDGE_BUSY_POLL_S": "0.5",
    }


def test_speed_benchmark_refuses_an_unknown_configuration() -> None:
    with pytest.raises(SystemExit):
        main(["--configs", "default,turbo", "--out", "/nonexistent/never-written.json"])
