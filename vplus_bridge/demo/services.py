"""Run the console-script servers as local processes on free 127.0.0.1 ports.

Used by the main job, the end-to-end tests and the speed benchmark: a process is started,
``/healthz`` is awaited with a bounded timeout, and the process is always stopped.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx

STARTUP_TIMEOUT_S = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_healthy(url: str, seconds: float, proc: subprocess.Popen[bytes] | None = None) -> None:
    """Wait until ``url/healthz`` answers 200; raise if ``proc`` exits or time runs out."""
    deadline = time.monotonic() + seconds
    while True:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"{url}: the server exited with {proc.returncode}")
        try:
            if httpx.get(url + "/healthz", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"{url}/healthz did not answer within {seconds:g} s")
        time.sleep(0.05)


def serve_command(module: str, port: int, log_level: str = "warning") -> list[str]:
    """``python -m <module> serve`` on 127.0.0.1:``port``."""
    return [
        sys.executable,
        "-m",
        module,
        "serve",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--log-level",
        log_level,
    ]


@contextmanager
def running(
    module: str, env: dict[str, str] | None = None, cwd: Path | None = None, log_level: str = "warning"
) -> Iterator[str]:
    """``python -m <module> serve`` on a free loopback port; yields its base URL."""
    port = free_port()
    proc = subprocess.Popen(
        serve_command(module, port, log_level), env={**os.environ, **(env or {})}, cwd=cwd
    )
    url = f"http://127.0.0.1:{port}"
    try:
        wait_healthy(url, STARTUP_TIMEOUT_S, proc)
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def cell_config(
    controller_url: str, length_m: float, mass_kg: float, model: str, profile: str
) -> dict[str, object]:
    """The cell of the emulator's default scenario (geometry, JR3 filter 4, flange-to-sensor)."""
    return {
        "controller_url": controller_url,
        "workpiece": {"length_m": length_m, "mass_kg": mass_kg, "grip_length_m": 0.03},
        "model": model,
        "profile": profile,
        "geometry": {"beam_axis": [0, 0, 1], "deflection_axis": [0, 1, 0], "clamp_point_m": [0, 0, 0.06]},
        "sensor_filter": {"kind": "jr3", "stage": 4},
        "robot": {"flange_to_sensor": {"xyz_m": [0, 0, 0.04], "rpy_deg": [0, 0, 0]}},
        "settle_s": 0.5,
    }
