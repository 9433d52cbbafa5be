"""Latency of the bridge over real HTTP on 127.0.0.1 (uvicorn, one worker).

    python -m benchmarks.speed [--requests 1000] [--clients 8] [--streams 100]

- POST /v1/plans with a 2 s window at 1 kHz (2000 samples, JSON): median and p99 latency, at
  the client and inside the server (its ``Server-Timing`` header); the same window as
  ``f64le-base64`` data for comparison;
- throughput with 8 concurrent clients (each its own connection);
- WS /v1/streams: latency from sending the triggering chunk to receiving the plan message
  (client side), and the server's own processing latency (``latency_ms``).
Writes benchmarks/results/speed.json. Targets: POST p99 <= 10 ms; stream p99 <= 5 ms.
"""

from __future__ import annotations

import argparse
import base64
import gc
import json
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
from websockets.sync.client import connect

from benchmarks.planning_latency import steel_window
from vplus_bridge.demo.services import running

RESULTS = Path(__file__).parent / "results"


def _body(t: np.ndarray, w: np.ndarray) -> dict:
    return {
        "workpiece": {"length_m": 0.53, "mass_kg": 0.035},
        "wrench": {"t0_s": float(t[0]), "sample_rate_hz": 1000.0, "samples": w.tolist()},
        "geometry": {"beam_axis": [0, 0, 1], "deflection_axis": [1, 0, 0], "clamp_point_m": [0, 0, 0]},
        "sensor_filter": {"kind": "delay", "delay_s": 0.128},
    }


def _body_base64(t: np.ndarray, w: np.ndarray) -> dict:
    body = _body(t, w)
    body["wrench"] = {
        "t0_s": float(t[0]),
        "sample_rate_hz": 1000.0,
        "encoding": "f64le-base64",
        "data": base64.b64encode(np.ascontiguousarray(w, dtype="<f8").tobytes()).decode(),
    }
    return body


def _server_ms(r: httpx.Response) -> float:
    return float(r.headers["server-timing"].split("dur=")[1])


def _post_series(c: httpx.Client, payload: bytes, n: int, label: str) -> dict[str, dict[str, float]]:
    headers = {"content-type": "application/json"}
    for _ in range(20):
        assert c.post("/v1/plans", content=payload, headers=headers).status_code == 201
    ms, server = [], []
    for i in range(n):
        t0 = time.perf_counter()
        r = c.post("/v1/plans", content=payload, headers=headers)
        ms.append((time.perf_counter() - t0) * 1e3)
        assert r.status_code == 201
        server.append(_server_ms(r))
        if i % 50 == 0:
            print(f"\r{label} {i}/{n}", end="", file=sys.stderr)
    print(file=sys.stderr)
    return {"client": _stats(ms), "server": _stats(server)}


def _stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms)
    return {
        "median_ms": float(np.median(a)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a.max()),
        "n": int(a.size),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--requests", type=int, default=1000)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--per-client", type=int, default=40)
    ap.add_argument("--streams", type=int, default=100)
    args = ap.parse_args()
    t, w = steel_window()
    payload = json.dumps(_body(t, w)).encode()
    tmp = tempfile.mkdtemp(prefix="vplus-bench-")
    env = {"VPLUS_BRIDGE_DATABASE_PATH": str(Path(tmp) / "bench.sqlite3")}
    out: dict[str, object] = {
        "window": "2 s at 1 kHz (2000 x 6 samples, JSON)",
        "server": "uvicorn, 1 worker",
    }
    # The harness's own full garbage collections (numpy, scipy, the emulator are loaded) would
    # stall it mid-request and show up in both its and the server's times: keep the loaded
    # modules out of them, as the service does.
    gc.freeze()
    with running("vplus_bridge.cli", env, Path(tmp)) as url:
        port = int(url.rsplit(":", 1)[1])
        headers = {"content-type": "application/json"}
        with httpx.Client(base_url=url, timeout=30) as c:
            post = _post_series(c, payload, args.requests, "POST")
            b64 = json.dumps(_body_base64(t, w)).encode()
            post_b64 = _post_series(c, b64, args.requests, "POST base64")
        out["post"] = {**post["client"], "server": post["server"]}
        out["post_base64"] = {**post_b64["client"], "server": post_b64["server"]}

        errors: list[str] = []

        def client() -> None:
            with httpx.Client(base_url=url, timeout=60) as c:
                for _ in range(args.per_client):
                    r = c.post("/v1/plans", content=payload, headers=headers)
                    if r.status_code != 201:
                        errors.append(r.text[:200])

        threads = [threading.Thread(target=client) for _ in range(args.clients)]
        t0 = time.perf_counter()
        for th in threads:
            th.start()
        for th in threads:
            th.join(timeout=600)
        elapsed = time.perf_counter() - t0
        total = args.clients * args.per_client
        out["concurrent"] = {
            "clients": args.clients,
            "requests": total,
            "seconds": elapsed,
            "plans_per_s": total / elapsed,
            "errors": len(errors),
        }

        header = _body(t, w)
        header["wrench"] = {"t0_s": float(t[0]), "sample_rate_hz": 1000.0}
        client_ms, server_ms = [], []
        for k in range(args.streams):
            with connect(f"ws://127.0.0.1:{port}/v1/streams", max_size=2**24) as ws:
                ws.send(json.dumps(header))
                assert json.loads(ws.recv())["type"] == "ready"
                for i in range(0, t.size, 20):
                    chunk = np.column_stack([t[i : i + 20], w[i : i + 20]]).astype("<f8").tobytes()
                    t_send = time.perf_counter()
                    ws.send(chunk)
                    msg = json.loads(ws.recv())
                    if msg["type"] == "plan":
                        client_ms.append((time.perf_counter() - t_send) * 1e3)
                        server_ms.append(float(msg["latency_ms"]))
                        break
                    assert msg["type"] == "progress", msg
            print(f"\rstream {k + 1}/{args.streams}", end="", file=sys.stderr)
        print(file=sys.stderr)
        out["stream"] = {"chunk_samples": 20, "client": _stats(client_ms), "server": _stats(server_ms)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "speed.json").write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
