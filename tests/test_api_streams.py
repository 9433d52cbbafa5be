"""WS /v1/streams: the plan arrives as soon as the estimate is reliable."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from api_support import body, steel_window
from fastapi.testclient import TestClient
from scipy.signal import butter
from starlette.websockets import WebSocketDisconnect

from vplus_bridge.app import create_app
from vplus_bridge.core.extrema import estimate_extrema
from vplus_bridge.settings import Settings

T, W = steel_window(seconds=2.0)
CHUNK = 50  # samples (50 ms at 1 kHz)
# The seed locates extrema on a low-passed signal (JR3 filter 4); here a 4th-order 4 Hz
# Butterworth from the release on, declared to the service so that it compensates it.
LP_B, LP_A = butter(4, 4.0, fs=1000.0)
_, W_LP = steel_window(seconds=2.0, lowpass=(LP_B, LP_A))
LOWPASS = {"kind": "iir", "b": LP_B.tolist(), "a": LP_A.tolist(), "sample_rate_hz": 1000.0}


def _header(**extra) -> dict:
    b = body(T, W, **extra)
    b["wrench"] = {"t0_s": float(T[0]), "sample_rate_hz": 1000.0}
    return b


def _run(ws, binary: bool, wrench: np.ndarray = W) -> tuple[list[dict], dict, int]:
    ws.send_text(json.dumps(_header_for(ws)))
    assert ws.receive_json() == {"type": "ready"}
    progress = []
    for sent, i in enumerate(range(0, T.size, CHUNK), start=1):
        t, w = T[i : i + CHUNK], wrench[i : i + CHUNK]
        if binary:
            ws.send_bytes(np.column_stack([t, w]).astype("<f8").tobytes())
        else:
            ws.send_text(json.dumps({"samples": w.tolist()}))
        msg = ws.receive_json()
        if msg["type"] == "plan":
            return progress, msg, sent
        assert msg["type"] == "progress", msg
        progress.append(msg)
    raise AssertionError("no plan")


_HEADERS: dict[int, dict] = {}


def _header_for(ws) -> dict:
    return _HEADERS[id(ws)]


@pytest.mark.parametrize("binary", [False, True])
def test_extrema_stream_triggers_on_the_third_extremum(client: TestClient, binary: bool) -> None:
    with client.websocket_connect("/v1/streams") as ws:
        _HEADERS[id(ws)] = _header(estimator="extrema", profile="cosine", sensor_filter=LOWPASS)
        progress, plan, sent = _run(ws, binary, W_LP)
    assert progress and all("status" in p for p in progress)
    full = estimate_extrema(T, W_LP[:, 4])  # the same signal, whole window, batch
    last_sent = T[min(sent * CHUNK, T.size) - 1]
    assert full.extrema_times_s[2] < plan["trigger_time_s"] <= last_sent
    assert last_sent - plan["trigger_time_s"] < CHUNK / 1000.0 + 1e-9  # in the chunk that confirmed it
    assert plan["latency_ms"] > 0
    assert plan["motion"]["start_s"] >= last_sent
    for key in ("id", "estimate", "motion", "vplus", "joint_setpoints", "warnings"):
        assert key in plan
    stored = client.get(f"/v1/plans/{plan['id']}")
    assert stored.status_code == 200
    # the plan message is the stored POST body plus the stream's own three fields
    assert {
        k: v for k, v in plan.items() if k not in ("type", "trigger_time_s", "latency_ms")
    } == stored.json()


def test_fit_stream_waits_for_a_reliable_fit(client: TestClient) -> None:
    with client.websocket_connect("/v1/streams") as ws:
        _HEADERS[id(ws)] = _header()
        _, plan, _ = _run(ws, False)
    period = 1 / 1.6866
    assert plan["trigger_time_s"] - T[0] >= period  # at least one period
    assert plan["estimate"]["frequency_hz"] == pytest.approx(1.6866, rel=0.01)
    assert plan["estimate"]["method"] == "fit"


def _expect_error(ws, field: str) -> dict:
    msg = ws.receive_json()
    assert msg["type"] == "error" and field in msg["field"], msg
    with pytest.raises(WebSocketDisconnect):
        ws.receive_json()
    return msg


def test_bad_chunks_get_a_clear_error(client: TestClient) -> None:
    with client.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps(_header()))
        ws.receive_json()
        bad = W[:CHUNK].tolist()
        bad[3][2] = None
        ws.send_text(json.dumps({"t_s": T[:CHUNK].tolist(), "samples": bad}))
        _expect_error(ws, "chunk")
    with client.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps(_header()))
        ws.receive_json()
        ws.send_text(json.dumps({"t_s": T[:CHUNK].tolist(), "samples": W[:CHUNK].tolist()}))
        ws.receive_json()
        ws.send_text(json.dumps({"t_s": T[:CHUNK].tolist(), "samples": W[:CHUNK].tolist()}))  # time goes back
        assert "increase" in _expect_error(ws, "chunk.t_s")["reason"]
    with client.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps(_header()))
        ws.receive_json()
        ws.send_bytes(b"\x00" * 10)
        _expect_error(ws, "chunk")
    with client.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps({"workpiece": {"length_m": -1}}))
        _expect_error(ws, "request")
    with client.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps(_header(program_name="MOVE")))
        _expect_error(ws, "program_name")
    # numbers as strings or booleans are refused, as POST refuses them
    for bad_value, field in (("0.25", "chunk.samples"), (True, "chunk.samples"), ("t", "chunk.t_s")):
        rows, times = W[:CHUNK].tolist(), T[:CHUNK].tolist()
        if field == "chunk.t_s":
            times[2] = bad_value
        else:
            rows[2][1] = bad_value
        with client.websocket_connect("/v1/streams") as ws:
            ws.send_text(json.dumps(_header()))
            ws.receive_json()
            ws.send_text(json.dumps({"t_s": times, "samples": rows}))
            assert "not strings or booleans" in _expect_error(ws, field)["reason"]
    # an integer beyond float range is bad data, not a server fault
    for field in ("chunk.samples", "chunk.t_s"):
        rows, times = W[:CHUNK].tolist(), T[:CHUNK].tolist()
        if field == "chunk.t_s":
            times[2] = 10**400
        else:
            rows[2][1] = 10**400
        with client.websocket_connect("/v1/streams") as ws:
            ws.send_text(json.dumps(_header()))
            ws.receive_json()
            ws.send_text(json.dumps({"t_s": times, "samples": rows}))
            assert "finite" in _expect_error(ws, field)["reason"]
    # a geometry the core refuses is refused before any chunk (no "ready")
    tilted = {"beam_axis": [0, 0, 1], "deflection_axis": [0.6, 0, 0.8], "clamp_point_m": [0, 0, 0]}
    with client.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps(_header() | {"geometry": tilted}))
        assert "perpendicular" in _expect_error(ws, "geometry")["reason"]


def test_idle_stream_is_closed(tmp_path: Path) -> None:
    s = Settings(database_path=tmp_path / "p.sqlite3", stream_timeout_s=0.3)
    with TestClient(create_app(s)) as c, c.websocket_connect("/v1/streams") as ws:
        ws.send_text(json.dumps(_header()))
        ws.receive_json()
        assert "nothing received" in _expect_error(ws, "stream")["reason"]


def test_stream_needs_the_token(tmp_path: Path) -> None:
    s = Settings(database_path=tmp_path / "p.sqlite3", api_token="tok")
    with TestClient(create_app(s)) as c:
        with pytest.raises(WebSocketDisconnect) as err, c.websocket_connect("/v1/streams") as ws:
            ws.receive_json()
        assert err.value.code == 1008
        with c.websocket_connect("/v1/streams", headers={"Authorization": "Bearer tok"}) as ws:
            ws.send_text(json.dumps(_header()))
            assert ws.receive_json() == {"type": "ready"}
