"""Latency of the bridge over real HTTP on 127.0.0.1 (uvicorn, one worker).

    python -m benchmarks.speed [--requests 1000] [--clients 8] [--streams 100] [--busy-poll-s 1]
                               [--configs default,busy_poll,no_idle_spin,no_idle_spin_busy_poll]

Up to four server configurations, one after the other (about 1.7 min each): ``default`` (idle
spinners for 1 s after activity, ``VPLUS_BRIDGE_IDLE_SPIN_S``; they keep the client's CPU awake
as well); ``busy_poll`` (and ``VPLUS_BRIDGE_BUSY_POLL_S``; ``--busy-poll-s 0`` skips the two
that use it); ``no_idle_spin`` (``VPLUS_BRIDGE_IDLE_SPIN_S=0``, the CPUs sleep when idle);
``no_idle_spin_busy_poll`` (busy polling alone). For each:

- POST /v1/plans with a 2 s window at 1 kHz (2000 samples, JSON): median and p99 latency, at
  the client (httpx) and inside the server (its ``Server-Timing`` header); the same window as
  ``f64le-base64`` data; the JSON POST again from a minimal HTTP/1.1 client (one keep-alive
  socket, as wrk sends it), which leaves out the client library's own time;
- throughput with 8 concurrent clients (each its own connection);
- WS /v1/streams at the sensor's pace (a 300-sample backlog, then a 20-sample chunk every
  20 ms): latency from sending the triggering chunk to receiving the plan message (an asyncio
  client), and the server's own processing latency (``latency_ms``);
- the share of CPU time the host took from this VM meanwhile (``steal_fraction``, Linux).
Writes benchmarks/results/speed.json and speed.png (the fraction of requests slower than each
latency, per configuration; ``--no-plot`` skips it). Targets: POST p99 <= 10 ms; stream p99 <= 5 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import gc
import json
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from websockets.asyncio.client import connect

from benchmarks.planning_latency import steel_window
from vplus_bridge.demo.services import running

RESULTS = Path(__file__).parent / "results"
STREAM_CHUNK = 20  # samples per chunk: 20 ms at 1 kHz, sent at that pace
STREAM_BACKLOG = 300  # samples in a stream's first chunk (not paced)
CONFIGURATIONS = ("default", "busy_poll", "no_idle_spin", "no_idle_spin_busy_poll")
POST_TARGET_MS = 10.0  # the p99 targets
STREAM_TARGET_MS = 5.0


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


def _post_series(c: httpx.Client, payload: bytes, n: int, label: str) -> dict[str, Any]:
    """``n`` POSTs: stats at the client and inside the server, and the client's times (``raw``, ms)."""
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
    return {"client": _stats(ms), "server": _stats(server), "raw": ms}


def _stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms)
    return {
        "median_ms": float(np.median(a)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a.max()),
        "n": int(a.size),
    }


def _raw_post_series(port: int, payload: bytes, n: int, label: str) -> dict[str, dict[str, float]]:
    """The same POSTs from a minimal HTTP/1.1 client (one keep-alive socket, no client library),
    as wrk would send them: what is left is the service and the loopback."""
    request = (
        f"POST /v1/plans HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(payload)}\r\n\r\n"
    ).encode() + payload
    ms, server = [], []
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        for i in range(n + 20):
            t0 = time.perf_counter()
            sock.sendall(request)
            status, headers = _read_response(sock)
            if i >= 20:
                ms.append((time.perf_counter() - t0) * 1e3)
                server.append(float(headers["server-timing"].split("dur=")[1]))
            assert status == 201, status
            if i % 50 == 0:
                print(f"\r{label} {i}/{n}", end="", file=sys.stderr)
    print(file=sys.stderr)
    return {"client": _stats(ms), "server": _stats(server)}


def _read_response(sock: socket.socket) -> tuple[int, dict[str, str]]:
    buf = b""
    while b"\r\n\r\n" not in buf:
        chunk = sock.recv(65536)
        if not chunk:
            raise ConnectionError("the server closed the connection")
        buf += chunk
    head, _, rest = buf.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    headers = {k.strip().lower(): v.strip() for k, _, v in (line.partition(":") for line in lines[1:])}
    length = int(headers["content-length"])
    while len(rest) < length:
        chunk = sock.recv(65536)
        if not chunk:
            raise ConnectionError("the server closed the connection")
        rest += chunk
    return int(lines[0].split()[1]), headers


def _concurrent(url: str, payload: bytes, clients: int, per_client: int) -> dict[str, float | int]:
    headers = {"content-type": "application/json"}
    errors: list[str] = []

    def client() -> None:
        with httpx.Client(base_url=url, timeout=60) as c:
            for _ in range(per_client):
                r = c.post("/v1/plans", content=payload, headers=headers)
                if r.status_code != 201:
                    errors.append(r.text[:200])

    threads = [threading.Thread(target=client) for _ in range(clients)]
    t0 = time.perf_counter()
    for th in threads:
        th.start()
    for th in threads:
        th.join(timeout=600)
    elapsed = time.perf_counter() - t0
    total = clients * per_client
    return {
        "clients": clients,
        "requests": total,
        "seconds": elapsed,
        "plans_per_s": total / elapsed,
        "errors": len(errors),
    }


def _streams(port: int, t: np.ndarray, w: np.ndarray, n: int, label: str) -> dict[str, Any]:
    """``n`` streams from an asyncio client (one thread: the sync client hands every frame from
    its reader thread to the caller, a second wake-up that is the client's, not the service's)."""
    return asyncio.run(_streams_async(port, t, w, n, label))


async def _streams_async(port: int, t: np.ndarray, w: np.ndarray, n: int, label: str) -> dict[str, Any]:
    header = _body(t, w)
    header["wrench"] = {"t0_s": float(t[0]), "sample_rate_hz": 1000.0}
    client_ms, server_ms = [], []
    for k in range(n):
        async with connect(f"ws://127.0.0.1:{port}/v1/streams", max_size=2**24) as ws:
            await ws.send(json.dumps(header))
            assert json.loads(await ws.recv())["type"] == "ready"
            # what the sensor gave before the stream opened, in one chunk; then live chunks
            await ws.send(_rows(t[:STREAM_BACKLOG], w[:STREAM_BACKLOG]))
            assert json.loads(await ws.recv())["type"] == "progress"
            for i in range(STREAM_BACKLOG, t.size, STREAM_CHUNK):
                data = _rows(t[i : i + STREAM_CHUNK], w[i : i + STREAM_CHUNK])
                t_send = time.perf_counter()
                await ws.send(data)
                reply = await ws.recv()
                elapsed_ms = (time.perf_counter() - t_send) * 1e3
                msg = json.loads(reply)
                if msg["type"] == "plan":
                    client_ms.append(elapsed_ms)
                    server_ms.append(float(msg["latency_ms"]))
                    break
                assert msg["type"] == "progress", msg
                # the sensor's pace: a chunk every STREAM_CHUNK samples at 1 kHz
                await asyncio.sleep(max(0.0, STREAM_CHUNK / 1000.0 - (time.perf_counter() - t_send)))
        print(f"\r{label} {k + 1}/{n}", end="", file=sys.stderr)
    print(file=sys.stderr)
    return {
        "chunk_samples": STREAM_CHUNK,
        "client": _stats(client_ms),
        "server": _stats(server_ms),
        "raw": {"client": client_ms, "server": server_ms},
    }


def _cpu_ticks() -> tuple[int, int] | None:
    """(steal, total) CPU ticks of the machine so far (Linux ``/proc/stat``), or None."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
    except OSError:
        return None
    ticks = [int(x) for x in fields[:8]]  # user nice system idle iowait irq softirq steal
    return ticks[7], sum(ticks)


def _steal_fraction(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
    """The share of the CPUs' time the host took from this VM between two readings."""
    if before is None or after is None or after[1] == before[1]:
        return None
    return (after[0] - before[0]) / (after[1] - before[1])


def _rows(t: np.ndarray, w: np.ndarray) -> bytes:
    """A binary chunk: little-endian float64 rows ``t, fx, fy, fz, mx, my, mz``."""
    return np.column_stack([t, w]).astype("<f8").tobytes()


def _measure(
    url: str, args: argparse.Namespace, t: np.ndarray, w: np.ndarray, label: str
) -> tuple[dict[str, Any], dict[str, list[float]]]:
    """One server's figures, and the raw latencies (ms) the plot shows."""
    port = int(url.rsplit(":", 1)[1])
    payload = json.dumps(_body(t, w)).encode()
    out: dict[str, Any] = {}
    with httpx.Client(base_url=url, timeout=30) as c:
        post = _post_series(c, payload, args.requests, f"{label}: POST")
        b64 = json.dumps(_body_base64(t, w)).encode()
        post_b64 = _post_series(c, b64, args.requests, f"{label}: POST base64")
    minimal = _raw_post_series(port, payload, args.requests, f"{label}: POST, minimal client")
    out["post"] = {**post["client"], "server": post["server"]}
    out["post_base64"] = {**post_b64["client"], "server": post_b64["server"]}
    out["post_minimal_client"] = {**minimal["client"], "server": minimal["server"]}
    out["concurrent"] = _concurrent(url, payload, args.clients, args.per_client)
    stream = _streams(port, t, w, args.streams, f"{label}: stream")
    stream_ms = stream.pop("raw")
    out["stream"] = stream
    latencies = {
        "post": post["raw"],
        "stream_client": stream_ms["client"],
        "stream_server": stream_ms["server"],
    }
    return out, latencies


def plot_latency(raw: dict[str, dict[str, list[float]]], path: Path) -> None:
    """Fraction of requests slower than x (log scale), per configuration, with the targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (
        ("post", "POST /v1/plans, JSON, at the client", POST_TARGET_MS),
        ("stream_server", "stream: inside the service (latency_ms)", STREAM_TARGET_MS),
        ("stream_client", "stream: at the client", STREAM_TARGET_MS),
    )
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharey=True)
    for ax, (key, title, target) in zip(axes, panels, strict=True):
        for name, series in raw.items():
            ms = np.sort(np.asarray(series[key]))
            slower = 1.0 - np.arange(ms.size) / ms.size
            ax.step(ms, slower, where="post", label=name)
        ax.axvline(target, color="k", ls="--", lw=0.8)
        ax.axhline(0.01, color="grey", ls=":", lw=0.8)
        ax.set_yscale("log")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("latency (ms); dashed: target")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fraction slower (dotted: 1 %, the p99)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, object]:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--requests", type=int, default=1000)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--per-client", type=int, default=40)
    ap.add_argument("--streams", type=int, default=100)
    ap.add_argument(
        "--busy-poll-s", type=float, default=1.0, help="the second configuration's busy_poll_s (0: skip it)"
    )
    ap.add_argument(
        "--configs",
        default=",".join(CONFIGURATIONS),
        help=f"comma-separated server configurations, from {', '.join(CONFIGURATIONS)}",
    )
    ap.add_argument("--out", type=Path, default=RESULTS / "speed.json", help="the results file")
    ap.add_argument("--no-plot", action="store_true", help="no latency plot (beside --out, .png)")
    args = ap.parse_args(argv)
    names = [n for n in args.configs.split(",") if n]
    unknown = sorted(set(names) - set(CONFIGURATIONS))
    if unknown:
        ap.error(f"unknown configuration(s) {', '.join(unknown)}; known: {', '.join(CONFIGURATIONS)}")
    t, w = steel_window()
    tmp = tempfile.mkdtemp(prefix="vplus-bench-")
    out: dict[str, object] = {
        "window": "2 s at 1 kHz (2000 x 6 samples, JSON)",
        "server": "uvicorn, 1 worker",
    }
    busy = {"VPLUS_BRIDGE_BUSY_POLL_S": str(args.busy_poll_s)}
    no_spin = {"VPLUS_BRIDGE_IDLE_SPIN_S": "0"}
    envs: dict[str, dict[str, str]] = {
        "default": {},
        "busy_poll": busy,
        "no_idle_spin": no_spin,
        "no_idle_spin_busy_poll": {**no_spin, **busy},
    }
    configurations = {
        n: envs[n] for n in names if args.busy_poll_s > 0 or "VPLUS_BRIDGE_BUSY_POLL_S" not in envs[n]
    }
    # The harness's own full garbage collections (numpy, scipy, the emulator are loaded) would
    # stall it mid-request and show up in both its and the server's times: keep the loaded
    # modules out of them, as the service does.
    gc.freeze()
    raw: dict[str, dict[str, list[float]]] = {}
    for name, extra in configurations.items():
        env = {"VPLUS_BRIDGE_DATABASE_PATH": str(Path(tmp) / f"bench-{name}.sqlite3"), **extra}
        with running("vplus_bridge.cli", env, Path(tmp)) as url:
            before = _cpu_ticks()
            measured, raw[name] = _measure(url, args, t, w, name)
            out[name] = {"env": extra, "steal_fraction": _steal_fraction(before, _cpu_ticks()), **measured}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    if not args.no_plot:
        plot_latency(raw, args.out.with_suffix(".png"))
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
