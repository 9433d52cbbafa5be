"""The console script: serve (with its bind guard) over real HTTP."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import httpx
from api_support import body, steel_window
from servers import running

from vplus_bridge.cli import check_bind


def test_bind_guard() -> None:
    assert check_bind("127.0.0.1", False, False) is None
    assert check_bind("::1", False, False) is None
    assert check_bind("localhost", False, False) is None
    assert "refusing" in (check_bind("0.0.0.0", False, False) or "")
    assert check_bind("0.0.0.0", True, False) is None
    assert check_bind("0.0.0.0", False, True) is None


def test_serve_refuses_an_open_bind_without_token(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "vplus_bridge.cli", "serve", "--host", "0.0.0.0", "--port", "1"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env={"PATH": "", "VPLUS_BRIDGE_DATABASE_PATH": str(tmp_path / "x.sqlite3")},
    )
    assert r.returncode == 2
    assert "refusing to listen on 0.0.0.0 without an API token" in r.stderr


def test_serve_over_http_and_restart(tmp_path: Path) -> None:
    env = {"VPLUS_BRIDGE_DATABASE_PATH": str(tmp_path / "plans.sqlite3"), "VPLUS_BRIDGE_API_TOKEN": "t0k"}
    auth = {"Authorization": "Bearer t0k"}
    t, w = steel_window(seconds=1.0)
    with running(["vplus_bridge.cli", "serve"], env, tmp_path) as url:
        assert httpx.post(url + "/v1/plans", json=body(t, w), timeout=30).status_code == 401
        r = httpx.post(url + "/v1/plans", json=body(t, w), headers=auth, timeout=30)
        assert r.status_code == 201, r.text
        plan_id = r.json()["id"]
    with running(["vplus_bridge.cli", "serve"], env, tmp_path) as url:  # a restart loses nothing
        r = httpx.get(f"{url}/v1/plans/{plan_id}", headers=auth, timeout=30)
        assert r.status_code == 200 and r.json()["id"] == plan_id
